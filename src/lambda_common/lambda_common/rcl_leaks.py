"""The test suite's leak check: no rclpy node, context or DDS participant outlives the test that made it.

A node nobody destroyed is finalised whenever its last reference goes -- by Python's cyclic
garbage collector at an arbitrary moment, on whatever thread allocates then; its
``rcl_node_fini`` (and Fast DDS' ``destroy_participant`` for the last node of a context) can
deadlock against an executor or another participant that is busy (see
:mod:`lambda_common.node_lifetime`).  :func:`track` (called once by the repository's
``conftest.py``) records every ``rclpy.node.Node`` and every ``rclpy.Context.init`` from then on,
with the code that made it, and keeps each one's C++ handle: a node dropped without
``destroy_node`` keeps its rcl node until the check.  After each test :func:`check_since` releases
what the test left -- at that known moment, on the main thread -- and names it, so that the test
fails.

Cost: a weak reference and a short stack walk per node or context made; one scan of
``/proc/self/task`` before the first node of a test and one after it (about 1 ms each), nothing
for a test that makes no node.  No ``gc.collect()`` per test (0.1 to 2.5 s in this suite's heap).
"""

from __future__ import annotations

import functools
import gc
import os
import sys
import threading
import weakref

__all__ = ["Mark", "check_since", "dds_participants", "mark", "position", "release_all", "release_left", "track"]

_SKIP = ("site-packages", __file__, os.path.join("lambda_common", "node_lifetime.py"))  # rclpy, pytest


class _Made:
    """One node or context made: sequence number, weak reference, its handle (kept), what made it."""

    __slots__ = ("seq", "ref", "context", "handle", "what", "is_context")

    def __init__(self, seq: int, obj, what: str, is_context: bool = False):
        self.seq, self.ref, self.what, self.is_context = seq, weakref.ref(obj), what, is_context
        self.context = None  # a node's context (weak)
        self.handle = None  # the rclpy C++ handle, kept: a dropped node's rcl node waits for the check

    def gone(self) -> bool:
        """Whether the object is freed and its handle destroyed or shut down (nothing left to check)."""
        from lambda_common.node_lifetime import _alive

        if self.ref() is not None:
            return False
        if self.handle is None or not _alive(self.handle):
            return True
        if self.is_context:  # shut down is enough (rcl_context_fini when the handle goes, now)
            with self.handle:
                return not self.handle.ok()
        return False


_lock = threading.Lock()
_nodes: list[_Made] = []
_contexts: list[_Made] = []
_seq = [0]
_baseline: list = [None]  # DDS participants before the first node since the last mark (None: no node since)
_installed = [False]


def _site(depth: int = 3) -> str:
    """``file:line`` of the first frames outside libraries (innermost first), relative to the working directory."""
    out = []
    frame = sys._getframe(2)
    while frame is not None and len(out) < depth:
        name = frame.f_code.co_filename
        if not any(s in name for s in _SKIP):
            path = os.path.realpath(name)
            rel = os.path.relpath(path)
            out.append(f"{rel if not rel.startswith('..') else path}:{frame.f_lineno}")
        frame = frame.f_back
    return " <- ".join(out)


def track() -> None:
    """Record every rclpy node and context made from now on (idempotent)."""
    if _installed[0]:
        return
    from rclpy.context import Context
    from rclpy.node import Node

    node_init, context_init = Node.__init__, Context.init

    @functools.wraps(node_init)
    def tracked_node_init(self, node_name, *args, **kwargs):
        with _lock:
            if _baseline[0] is None:
                _baseline[0] = dds_participants()
            _seq[0] += 1
            rec = _Made(_seq[0], self, f"{type(self).__name__} {node_name!r} made at {_site()}")
            _nodes.append(rec)
        try:
            node_init(self, node_name, *args, **kwargs)
        finally:  # also a half-built node's
            rec.handle = self.__dict__.get("_Node__node")
            ctx = self.__dict__.get("_context")
            rec.context = None if ctx is None else weakref.ref(ctx)

    @functools.wraps(context_init)
    def tracked_context_init(self, *args, **kwargs):
        with _lock:
            _seq[0] += 1
            rec = _Made(_seq[0], self, f"a context initialised at {_site()}", is_context=True)
            _contexts.append(rec)
        try:
            return context_init(self, *args, **kwargs)
        finally:
            rec.handle = self.handle

    Node.__init__ = tracked_node_init
    Context.init = tracked_context_init
    _installed[0] = True


class Mark(int):
    """A point in the sequence of nodes and contexts made (see :func:`mark`)."""


def mark() -> Mark:
    """Start a test: nodes and contexts made from now on are checked by :func:`check_since`."""
    with _lock:
        _baseline[0] = None
        _nodes[:] = [r for r in _nodes if not r.gone()]
        _contexts[:] = [r for r in _contexts if not r.gone()]
        return Mark(_seq[0])


def position() -> Mark:
    """Return the current point in the sequence without starting a test (a harness' nodes come after it)."""
    with _lock:
        return Mark(_seq[0])


def release_left(since: Mark, context=None) -> list[str]:
    """Release the nodes made after ``since`` (in ``context``, if given) that still hold an rcl node.

    A node still referenced is released (:func:`lambda_common.node_lifetime.release`); a node
    already freed without ``destroy_node`` has its kept handle destroyed.  Returns what made
    each, one line per node.
    """
    from lambda_common.node_lifetime import _alive, is_released, release

    with _lock:
        records = [r for r in _nodes if r.seq > since]
    out = []
    for rec in records:
        ctx = None if rec.context is None else rec.context()
        if context is not None and ctx is not context and rec.context is not None:
            continue
        node = rec.ref()
        if node is not None:
            if not is_released(node):
                release(node)
                out.append(f"node never destroyed: {rec.what}")
        elif rec.handle is not None and _alive(rec.handle):
            rec.handle.destroy_when_not_in_use()
            out.append(f"node dropped without destroy_node (its rcl node kept until now): {rec.what}")
    return out


def dds_participants() -> frozenset[int] | None:
    """Thread ids of this process' Fast DDS participants (one ``dds.ev.N`` thread each); None without ``/proc``."""
    out = set()
    try:
        tasks = os.listdir("/proc/self/task")
    except OSError:
        return None
    for tid in tasks:
        try:
            with open(f"/proc/self/task/{tid}/comm") as f:
                if f.read().startswith("dds.ev."):
                    out.add(int(tid))
        except OSError:  # the thread ended meanwhile
            pass
    return frozenset(out)


def check_since(since: Mark) -> list[str]:
    """Release what was made after ``since`` and is still alive; return one line per leak (empty: none).

    Nodes still holding an rcl node are released (:func:`release_left`), contexts still
    initialised are shut down, then the DDS participants made since are counted: one still alive
    means something else holds an rcl node; ``gc.collect()`` is run then (at this known moment
    rather than later) and its effect reported.
    """
    from lambda_common.node_lifetime import _alive

    problems = [f"{p} (released by the leak check)" for p in release_left(since)]
    with _lock:
        contexts = [r for r in _contexts if r.seq > since]
        before = _baseline[0]
    for rec in contexts:
        ctx = rec.ref()
        if ctx is not None and ctx.ok():
            ctx.try_shutdown()
            problems.append(f"context never shut down (shut down by the leak check): {rec.what}")
        elif ctx is None and rec.handle is not None and _alive(rec.handle):
            with rec.handle:
                running = rec.handle.ok()
            if running:
                rec.handle.shutdown()
                problems.append(f"context dropped without shutdown (shut down by the leak check): {rec.what}")
    now = dds_participants()
    if before is not None and now is not None and now - before:
        left = len(now - before)
        gc.collect()
        after = dds_participants() or frozenset()
        fate = "freed by gc.collect() now" if not after - before else "still alive after gc.collect()"
        problems.append(f"{left} DDS participant(s) made by this test outlived it ({fate}): an rcl node not destroyed")
    return problems


def release_all() -> list[str]:
    """Release every tracked node still holding an rcl node (the end of a session); return what they were."""
    return release_left(Mark(0))
