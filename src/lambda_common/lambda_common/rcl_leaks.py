"""The test suite's leak check: no rclpy node, context or DDS participant outlives the test that made it.

A node nobody destroyed is freed by Python's cyclic garbage collector at an arbitrary moment, on
whatever thread allocates then; its ``rcl_node_fini`` (and Fast DDS' ``destroy_participant`` for
the last node of a context) can deadlock against an executor or another participant that is busy
(see :mod:`lambda_common.node_lifetime`).  :func:`track` (called once by the repository's
``conftest.py``) records every ``rclpy.node.Node`` and every ``rclpy.Context.init`` from then on,
with the code that made it; after each test :func:`check_since` releases what the test left --
at that known moment, on the main thread -- and names it, so that the test fails.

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

__all__ = ["Mark", "check_since", "dds_participants", "left_in", "mark", "position", "release_all", "track"]

_lock = threading.Lock()
_nodes: list[tuple[int, weakref.ref, str]] = []  # (sequence number, node, what made it)
_contexts: list[tuple[int, weakref.ref, str]] = []
_seq = [0]
_baseline: list = [None]  # DDS participants before the first node since the last mark (None: no node since)
_installed = [False]
_SKIP = (os.sep + "rclpy" + os.sep, __file__, os.path.join("lambda_common", "node_lifetime.py"))


def _site(depth: int = 3) -> str:
    """``file:line`` of the first frames outside rclpy (innermost first), relative to the working directory."""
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
            _nodes.append((_seq[0], weakref.ref(self), f"{type(self).__name__} {node_name!r} made at {_site()}"))
        node_init(self, node_name, *args, **kwargs)

    @functools.wraps(context_init)
    def tracked_context_init(self, *args, **kwargs):
        with _lock:
            _seq[0] += 1
            _contexts.append((_seq[0], weakref.ref(self), f"a context initialised at {_site()}"))
        return context_init(self, *args, **kwargs)

    Node.__init__ = tracked_node_init
    Context.init = tracked_context_init
    _installed[0] = True


class Mark(int):
    """A point in the sequence of nodes and contexts made (see :func:`mark`)."""


def mark() -> Mark:
    """Start a test: nodes and contexts made from now on are checked by :func:`check_since`."""
    with _lock:
        _baseline[0] = None
        _nodes[:] = [r for r in _nodes if r[1]() is not None]
        _contexts[:] = [r for r in _contexts if r[1]() is not None]
        return Mark(_seq[0])


def position() -> Mark:
    """Return the current point in the sequence without starting a test (a harness' nodes come after it)."""
    with _lock:
        return Mark(_seq[0])


def left_in(since: Mark, context=None) -> list[tuple[object, str]]:
    """Nodes made after ``since`` (in ``context``, if given) that still hold an rcl node, with what made them."""
    from lambda_common.node_lifetime import is_released

    with _lock:
        records = [(ref(), what) for seq, ref, what in _nodes if seq > since]
    return [
        (node, what)
        for node, what in records
        if node is not None and (context is None or node.__dict__.get("_context") is context) and not is_released(node)
    ]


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

    Nodes still holding an rcl node are released (:func:`lambda_common.node_lifetime.release`),
    contexts still initialised are shut down, then the DDS participants made since are counted: one
    still alive means something else holds an rcl node; ``gc.collect()`` is run then (at this
    known moment rather than later) and its effect reported.
    """
    from lambda_common.node_lifetime import release

    problems = []
    for node, what in left_in(since):
        release(node)
        problems.append(f"node never destroyed (released by the leak check): {what}")
    with _lock:
        contexts = [(ref(), what) for seq, ref, what in _contexts if seq > since]
        before = _baseline[0]
    for ctx, what in contexts:
        if ctx is not None and ctx.ok():
            ctx.try_shutdown()
            problems.append(f"context never shut down (shut down by the leak check): {what}")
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
    out = []
    from lambda_common.node_lifetime import release

    for node, what in left_in(Mark(0)):
        release(node)
        out.append(what)
    return out
