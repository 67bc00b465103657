"""Process runtime for lambda-testbed nodes: start, spin, stop promptly and safely.

Every executable's ``main`` calls :func:`run_node`.  It initialises rclpy without rclpy's own
signal handlers and installs its own for SIGINT and SIGTERM; ``--ros-args`` (``-p``,
``--params-file``, remapping) is passed to rclpy untouched.

What ends the process, and how:

- **SIGINT/SIGTERM while the node is being built** (importing SciPy and building tables takes
  seconds on a loaded machine): the construction is abandoned at once; exit status 0.
- **SIGINT/SIGTERM while spinning**: the spin loop ends within one ``spin_once`` (50 ms plus the
  callback in progress), ``on_shutdown(node)`` runs (e.g. the controller publishes the safe
  command 0 V), the node is destroyed, the context shut down; exit status 0.  Signals during
  this teardown are ignored (no default handler turns it into an exit by SIGTERM).
- **A failing request** (a service callback raising, e.g. a malformed parameter message that
  rclpy's parameter service cannot convert): refused with an empty response, logged, counted in
  the ``runtime`` diagnostic; the node keeps running (:func:`guard_services`).
- **An unexpected exception from any other callback**: logged with its traceback, reported in
  the ``runtime`` diagnostic, ``on_error(node, exc)`` called (e.g. publish 0 V); the node keeps
  spinning.  If exceptions keep coming (``max_errors`` within ``error_window_s``),
  ``on_shutdown`` runs and the process ends with status 1.
- **A failing shutdown hook** (e.g. a bag that cannot be finalised on a full disk): logged;
  exit status 1.

Run as an executable (``args`` None), the process then ends with ``os._exit`` after the atexit
handlers ran and stdout, stderr and C stdio were flushed: the interpreter's own finalisation
(freeing every module's objects) is skipped -- on a loaded machine it took 1.3 to 3.3 s after the
node was already gone, long enough for ``ros2 launch`` to escalate a Ctrl-C to SIGTERM.
"""

from __future__ import annotations

import collections
import inspect
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Sequence

__all__ = ["apply_sched_policy", "guard_services", "run_node", "single_threaded_executor", "spin_until_shutdown"]

_WARN, _ERROR = 1, 2  # diagnostic_msgs levels (lambda_common.diagnostics)


#: ``LAMBDA_TESTBED_EXECUTOR=events``: single-threaded nodes spin on rclpy's C++ EventsExecutor
#: (a fraction of the Python executor's cost per message; set by the experiment runner).
EXECUTOR_ENV = "LAMBDA_TESTBED_EXECUTOR"


#: ``LAMBDA_TESTBED_SCHED=batch``: the node process runs under Linux's ``SCHED_BATCH`` policy (set
#: by the experiment runner for lock-step runs of separate processes, see :func:`apply_sched_policy`).
SCHED_ENV = "LAMBDA_TESTBED_SCHED"


def apply_sched_policy() -> str | None:
    """Put this thread, and the threads it starts afterwards, under ``SCHED_BATCH`` if asked to.

    With ``LAMBDA_TESTBED_SCHED=batch`` (:data:`SCHED_ENV`).  A lock-step run is throughput work:
    the barrier orders everything, and no result depends on wall-clock latency.  Under the default
    policy every publication wakes each reader's DDS thread and the scheduler preempts the
    publisher for it (tens of thousands of involuntary context switches per second across the
    graph's processes).  Under ``SCHED_BATCH`` a woken reader waits until the publisher blocks or
    its time slice ends.  Measured here: the separate-process main job used ~20 % less CPU and ran
    ~35 % faster.  Call it before ``rclpy.init``, so the DDS threads inherit the policy.  Never used
    in real time on the test bed, where wake-up latency matters.

    Returns
    -------
    str or None
        None if not asked; ``"batch"`` if set; otherwise why not (no such policy on this OS, or
        refused).  Not having the policy changes speed only, never results.
    """
    if os.environ.get(SCHED_ENV) != "batch":
        return None
    if not hasattr(os, "sched_setscheduler") or not hasattr(os, "SCHED_BATCH"):
        return "SCHED_BATCH is not available on this OS"
    try:
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
    except OSError as exc:
        return f"SCHED_BATCH refused: {exc}"
    return "batch"


def single_threaded_executor():
    """Return the single-threaded executor class: ``SingleThreadedExecutor``, or the EventsExecutor.

    The EventsExecutor when ``LAMBDA_TESTBED_EXECUTOR=events`` and rclpy has it; note that it
    cannot call subscription callbacks that take a message info.
    """
    from rclpy.executors import SingleThreadedExecutor

    if os.environ.get(EXECUTOR_ENV) == "events":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor
        except ImportError:
            pass
    return SingleThreadedExecutor


class _Interrupted(BaseException):
    """Raised by the signal handler while the node is still being built."""


def spin_until_shutdown(
    executor,
    stop: threading.Event,
    period_s: float = 0.05,
    on_exception: Callable[[BaseException], bool] | None = None,
    after_event: Callable[[], None] | None = None,
    work_left: Callable[[], int] | None = None,
) -> None:
    """Spin ``executor`` until ``stop`` is set or its context shuts down.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        Executor with the node(s) added.
    stop : threading.Event
        Set by a signal handler or another thread to end the loop.
    period_s : float
        Longest wait of one ``spin_once`` [s]; bounds the reaction time to ``stop``.
    on_exception : callable, optional
        ``on_exception(exc) -> keep_spinning`` for an exception raised by a callback; without
        it the exception propagates.
    after_event : callable, optional
        Called after every ``spin_once`` (e.g. :meth:`lambda_common.intra.Bus.drain`).
    work_left : callable, optional
        True while ``after_event`` left work: the next ``spin_once`` does not wait.
    """
    from rclpy.executors import ExternalShutdownException

    context = executor.context
    while not stop.is_set() and context.ok():
        try:
            executor.spin_once(timeout_sec=0.0 if work_left is not None and work_left() else period_s)
            if after_event is not None:
                after_event()
        except (ExternalShutdownException, KeyboardInterrupt):
            return
        except Exception as exc:
            if on_exception is None or not on_exception(exc):
                raise


def _report(node, level: int, message: str, **values) -> None:
    diagnostics = getattr(node, "diagnostics", None)
    if diagnostics is not None and hasattr(diagnostics, "set"):
        try:
            diagnostics.set("runtime", level, message, **values)
        except Exception:  # a diagnostic must never add a failure
            pass


def guard_services(node) -> int:
    """Make every service of ``node`` refuse a request that raises instead of ending the process.

    A request whose callback raises (rclpy's parameter service converting a malformed value, a
    lifecycle transition the state machine does not know, ...) gets the service type's empty
    response, an ERROR log line and a WARN ``runtime`` diagnostic; the node keeps running.

    Parameters
    ----------
    node : rclpy.node.Node
        A constructed node (lifecycle and parameter services included).

    Returns
    -------
    int
        Number of services guarded.
    """
    count = 0
    refused = collections.Counter()
    for srv in list(getattr(node, "services", [])):
        inner = srv.callback
        if getattr(inner, "_lambda_guarded", False):
            continue

        def refuse(exc, srv=srv):
            name = getattr(srv, "srv_name", "?")
            refused[name] += 1
            text = f"request to {name} refused: {type(exc).__name__}: {exc}"
            node.get_logger().error(text)
            _report(node, _WARN, text, refused=sum(refused.values()))
            return srv.srv_type.Response()

        if inspect.iscoroutinefunction(inner):

            async def guarded(request, response, inner=inner, refuse=refuse):
                try:
                    return await inner(request, response)
                except Exception as exc:
                    return refuse(exc)
        else:

            def guarded(request, response, inner=inner, refuse=refuse):
                try:
                    return inner(request, response)
                except Exception as exc:
                    return refuse(exc)

        guarded._lambda_guarded = True
        srv.callback = guarded
        count += 1
    return count


def _fast_exit(status: int) -> None:
    """Run the atexit handlers, flush Python and C stdio, end the process without interpreter finalisation."""
    import atexit
    import logging

    try:
        atexit._run_exitfuncs()
    except Exception:
        pass
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:
            pass
    try:
        logging.shutdown()
    except Exception:
        pass
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)  # rcutils writes the log lines with C stdio
    except Exception:
        pass
    os._exit(status)


def run_node(
    make_node: Callable[..., object],
    args: Sequence[str] | None = None,
    multithreaded: bool = False,
    on_shutdown: Callable[[object], None] | None = None,
    on_error: Callable[[object, BaseException], None] | None = None,
    exit_process: bool | None = None,
    max_errors: int = 20,
    error_window_s: float = 2.0,
) -> int:
    """Create a node, spin it until SIGINT/SIGTERM, and tear everything down.

    Parameters
    ----------
    make_node : callable
        ``make_node(context=...)`` returns the node (an ``rclpy.node.Node`` or
        ``rclpy.lifecycle.LifecycleNode``); it is called after ``rclpy.init``.
    args : sequence of str, optional
        Command line, ``sys.argv`` by default (``--ros-args`` is honoured).
    multithreaded : bool
        Spin on a ``MultiThreadedExecutor`` instead of a single-threaded one.
    on_shutdown : callable, optional
        Called with the node before it is destroyed (e.g. to publish a safe command), also when
        the process ends because of repeated callback exceptions; an exception in it is logged
        and makes the exit status 1.
    on_error : callable, optional
        ``on_error(node, exc)`` after a callback raised (e.g. publish the safe command).
    exit_process : bool, optional
        End the process with ``os._exit`` after the teardown (default: when ``args`` is None,
        i.e. for an executable's ``main``).
    max_errors, error_window_s : int, float
        This many callback exceptions within this many seconds end the process (status 1).

    Returns
    -------
    int
        Exit status (only returned when ``exit_process`` is false): 0 on a signal or an external
        shutdown, 1 if the node could not be created, callbacks kept failing or the shutdown hook
        failed (the reason is printed or logged).
    """
    import rclpy
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    if exit_process is None:
        exit_process = args is None
    argv = list(sys.argv if args is None else args)
    stop = threading.Event()
    starting = [True]

    def _handler(signum, _frame):
        stop.set()
        if starting[0]:
            starting[0] = False
            raise _Interrupted(signum)

    previous = {s: signal.signal(s, _handler) for s in (signal.SIGINT, signal.SIGTERM)}
    sched = apply_sched_policy()
    if sched not in (None, "batch"):
        print(f"note: {sched}; the node runs under the default policy", file=sys.stderr)
    context = None
    node = None
    executor = None
    status = 0
    try:
        try:
            context = rclpy.Context()
            rclpy.init(args=argv, context=context, signal_handler_options=SignalHandlerOptions.NO)
            node = make_node(context=context)
            starting[0] = False
        except _Interrupted as sig:
            starting[0] = False
            print(f"stopped by signal {sig.args[0]} while starting", file=sys.stderr)
            return status
        except Exception as exc:  # configuration errors: say why, exit non-zero, no traceback
            starting[0] = False
            print(f"error: cannot start node: {exc}", file=sys.stderr)
            status = 1
            return status
        guard_services(node)
        errors: collections.deque = collections.deque()

        def _on_exception(exc: BaseException) -> bool:
            now = time.monotonic()
            errors.append(now)
            while errors and errors[0] < now - error_window_s:
                errors.popleft()
            text = "".join(traceback.format_exception(exc)).rstrip()
            node.get_logger().error(f"callback failed: {text}")
            _report(node, _ERROR, f"callback failed: {type(exc).__name__}: {exc}", recent_errors=len(errors))
            if on_error is not None:
                try:
                    on_error(node, exc)
                except Exception as hook_exc:
                    node.get_logger().error(f"error hook failed: {hook_exc}")
            if len(errors) >= max_errors:
                node.get_logger().error(
                    f"{len(errors)} callback failures within {error_window_s:g} s: stopping the node"
                )
                return False
            return True

        executor = (MultiThreadedExecutor if multithreaded else single_threaded_executor())(context=context)
        executor.add_node(node)
        try:
            spin_until_shutdown(executor, stop, on_exception=_on_exception)
        except Exception:
            status = 1
        if on_shutdown is not None:
            try:
                on_shutdown(node)
            except Exception as exc:  # the stop goes on, but the exit status says it failed
                node.get_logger().error(f"shutdown hook failed: {exc}")
                status = 1
    except _Interrupted:  # a signal in the few instructions between construction and spin
        pass
    finally:
        starting[0] = False
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            try:
                node.destroy_node()
            except Exception as exc:
                print(f"error: destroying the node failed: {exc}", file=sys.stderr)
                status = 1
        if context is not None:
            try:
                context.try_shutdown()
            except Exception:  # interrupted before rclpy.init completed
                pass
        if exit_process:
            _fast_exit(status)
        for s, h in previous.items():
            signal.signal(s, h)
    return status
