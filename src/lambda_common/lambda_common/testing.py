"""In-process ROS test harness (used by the repository's root ``conftest.py``).

:class:`RosHarness` owns one isolated rclpy ``Context`` on the session's
coordinated domain id, spins the nodes added to it on a
``MultiThreadedExecutor`` in a background thread, and tears everything down:
nodes destroyed, executor shut down, context shut down, spin thread joined.
A node made in the harness context but never added (or left half-built by a
failing constructor) is released at close too and named in
:attr:`RosHarness.leaked` (the test fixtures fail on it, see
:mod:`lambda_common.rcl_leaks`).  ``ROS_AUTOMATIC_DISCOVERY_RANGE`` must be
``LOCALHOST``; the harness refuses to start otherwise.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable

__all__ = ["RosHarness", "require_localhost_discovery", "wait_for"]


def require_localhost_discovery() -> None:
    """Raise RuntimeError unless DDS discovery is confined to this host."""
    value = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
    if value != "LOCALHOST":
        raise RuntimeError(f"ROS_AUTOMATIC_DISCOVERY_RANGE is {value!r}; tests run only with LOCALHOST")


def wait_for(predicate: Callable[[], bool], timeout_s: float, period_s: float = 0.01) -> bool:
    """Poll ``predicate`` until it is true or ``timeout_s`` passes (wall time).

    Returns
    -------
    bool
        The predicate's last value.
    """
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(period_s)
    return bool(predicate())


def stir_heap(rng, keep: list) -> None:
    """Allocate and free arrays of random sizes, keeping some alive: a different heap for the next call.

    Between identical calls of a numerical routine, this exposes results that depend on the heap's
    state (SciPy's MINPACK ``lmder`` did: ``bench/minpack_heap_state.py``).

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the sizes.
    keep : list
        Arrays kept alive across calls (the caller owns it; trimmed past 200).
    """
    import numpy as np

    for _ in range(int(rng.integers(1, 20))):
        a = np.empty(int(rng.integers(1, 400)))
        if rng.random() < 0.5:
            keep.append(a)
    if len(keep) > 200:
        del keep[: int(rng.integers(1, 100))]


class RosHarness:
    """Isolated rclpy context + multi-threaded executor spinning in a thread.

    Parameters
    ----------
    domain_id : int
        ROS domain of the test session (from ``domain_coordinator``).
    num_threads : int, optional
        Executor threads (default: the executor's own choice).
    executor : {"multi", "single", "events"}
        ``multi`` (default): a ``MultiThreadedExecutor``; ``single``: a
        ``SingleThreadedExecutor``, an order of magnitude faster in rclpy for lock-step
        simulations with many callbacks per step (one thread, no callback-group contention);
        ``events``: rclpy's C++ ``EventsExecutor``, several times cheaper per message again (it
        cannot call subscription callbacks that take a message info).
    """

    def __init__(self, domain_id: int, num_threads: int | None = None, executor: str = "multi"):
        import rclpy
        from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        from lambda_common import rcl_leaks

        require_localhost_discovery()
        if executor not in ("multi", "single", "events"):
            raise ValueError(f"executor must be 'multi', 'single' or 'events', not {executor!r}")
        self._made_from = rcl_leaks.position()
        self.domain_id = int(domain_id)
        self.context = rclpy.Context()
        rclpy.init(
            context=self.context,
            domain_id=self.domain_id,
            signal_handler_options=SignalHandlerOptions.NO,
        )
        try:
            if executor == "multi":
                self.executor = MultiThreadedExecutor(num_threads=num_threads, context=self.context)
            elif executor == "single":
                self.executor = SingleThreadedExecutor(context=self.context)
            else:
                from rclpy.experimental import EventsExecutor

                self.executor = EventsExecutor(context=self.context)
        except BaseException:
            self.context.try_shutdown()
            raise
        self._nodes: list = []
        #: what made each node of the harness context left undestroyed, never added (see :meth:`close`)
        self.leaked: list[str] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="ros-harness-spin", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from lambda_common.runtime import spin_until_shutdown

        spin_until_shutdown(self.executor, self._stop, period_s=0.02)

    def add(self, node):
        """Add a node (created with ``context=harness.context``) and return it."""
        self._nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name: str, **kwargs):
        """Create, add and return a plain ``rclpy.node.Node`` in the harness context."""
        from rclpy.node import Node

        from lambda_common.node_lifetime import make

        return self.add(make(Node, name, context=self.context, **kwargs))

    def wait_for(self, predicate: Callable[[], bool], timeout_s: float = 5.0) -> bool:
        """Wait (wall time) until ``predicate()`` is true while the executor spins."""
        return wait_for(predicate, timeout_s)

    def close(self) -> None:
        """Stop spinning, destroy every node, the executor and the context.

        Every node is destroyed even if one's ``destroy_node`` raises (the first such error is
        raised at the end), and released (:func:`lambda_common.node_lifetime.release`: a lifecycle
        node's state machine too).  Nodes of the harness context that were never added and still
        hold an rcl node (also those dropped without ``destroy_node``, whose rcl node the leak
        check keeps) are released before the context shuts down and listed in :attr:`leaked`.
        """
        from lambda_common import rcl_leaks
        from lambda_common.node_lifetime import release

        self._stop.set()
        self._thread.join(timeout=5.0)
        error: BaseException | None = None
        for node in self._nodes:
            try:
                self.executor.remove_node(node)
            except Exception:
                pass
            try:
                node.destroy_node()
            except Exception as exc:
                error = error or exc
            finally:
                release(node)
        self._nodes.clear()
        self.leaked += rcl_leaks.release_left(self._made_from, self.context)
        self.executor.shutdown(timeout_sec=2.0)
        self.context.try_shutdown()
        if error is not None:
            raise error
