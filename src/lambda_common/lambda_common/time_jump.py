"""Backward jumps of a node's clock: the one place that registers rclpy's jump callback.

With ``use_sim_time`` the node clock follows ``/clock``; it goes back when its source restarts (the
plant simulator started again, a bag replayed a second time or in a loop).  Nodes whose state
depends on time (the virtual sensor's estimator, the controller, the water-brake bridge's profile,
the recorder's bag) reset or split on such a jump; switching ROS time on or off changes the time
base as well.  :func:`watch_backward_jumps` registers the callback with the graph's threshold and
hands the node a ready-made description of the event; the callback never raises into rclpy (an
exception there would stop the spin).
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.clock import ClockChange, JumpHandle, JumpThreshold
from rclpy.duration import Duration

from lambda_common.diagnostics import OK, WARN

__all__ = ["CLOCK_JUMP_BACK_S", "TIME_WARN_S", "TimeEventReport", "watch_backward_jumps"]

#: A step back of the node clock by more than this [s] is a new time base: one period of the graph
#: (10 ms); ``/clock`` from one source never steps back, so any real step back is a restart.
CLOCK_JUMP_BACK_S = 0.01
#: How long [s of node time] a node's ``time`` diagnostic stays WARN after a jump.
TIME_WARN_S = 5.0


def watch_backward_jumps(
    node,
    on_jump: Callable[[float | None, float, str], None],
    *,
    pre_callback: Callable[[], None] | None = None,
    threshold_s: float = CLOCK_JUMP_BACK_S,
    now: Callable[[], float] | None = None,
) -> JumpHandle:
    """Call ``on_jump`` when the node clock jumps back or ROS time is switched on or off.

    Parameters
    ----------
    node : rclpy.node.Node
        The node whose clock is watched (its logger reports a failing handler).
    on_jump : callable
        ``on_jump(before_s, now_s, text)``: the time before the jump (None for a ROS-time switch),
        the time after it [s, ``now``] and a description ("simulated time went back from 5.070 s to
        0.000 s", "ROS time activated: time base changed (now 0.000 s)") for diagnostics.
    pre_callback : callable, optional
        Called before the clock changes (e.g. to read a profile clock on the old base).
    threshold_s : float
        Smallest backward step that counts [s].
    now : callable, optional
        Time [s] after the jump; default the node clock.

    Returns
    -------
    rclpy.clock.JumpHandle
        Keep it: the callback is unregistered when the handle is collected.
    """
    now = now or (lambda: node.get_clock().now().nanoseconds * 1e-9)

    def _post(jump) -> None:
        try:
            t = now()
            if jump.clock_change in (ClockChange.ROS_TIME_ACTIVATED, ClockChange.ROS_TIME_DEACTIVATED):
                what = "activated" if jump.clock_change == ClockChange.ROS_TIME_ACTIVATED else "deactivated"
                on_jump(None, t, f"ROS time {what}: time base changed (now {t:.3f} s)")
            else:
                before = t - jump.delta.nanoseconds * 1e-9
                on_jump(before, t, f"simulated time went back from {before:.3f} s to {t:.3f} s")
        except Exception as exc:  # never let a jump callback raise into rclpy's clock
            node.get_logger().error(f"time jump handling failed: {exc}")

    def _pre() -> None:
        try:
            pre_callback()
        except Exception as exc:
            node.get_logger().error(f"time jump handling failed: {exc}")

    threshold = JumpThreshold(
        min_forward=None, min_backward=Duration(nanoseconds=-round(threshold_s * 1e9)), on_clock_change=True
    )
    return node.get_clock().create_jump_callback(
        threshold, pre_callback=_pre if pre_callback is not None else None, post_callback=_post
    )


class TimeEventReport:
    """A node's ``time`` diagnostic: WARN for :data:`TIME_WARN_S` after each time event, then OK.

    Parameters
    ----------
    node : rclpy.node.Node
        The node (its logger repeats every event as a warning).
    diagnostics : lambda_common.diagnostics.DiagnosticsPublisher
        The node's diagnostics.
    now : callable
        The node's time [s] against which :data:`TIME_WARN_S` is counted.
    """

    def __init__(self, node, diagnostics, now: Callable[[], float]):
        self._node, self._diagnostics, self._now = node, diagnostics, now
        self._event: tuple[float, str] | None = None  # (time, message) of the last event

    def event(self, message: str, **values) -> None:
        """WARN ``message`` at once (also a second event at the same level) and log it."""
        self._event = (self._now(), message)
        self._diagnostics.set("time", WARN, message, **values)
        self._diagnostics.publish()
        self._node.get_logger().warning(message)

    def tick(self, **values) -> None:
        """Back to OK :data:`TIME_WARN_S` after the last event (the event stays in the message)."""
        event = self._event
        if event is not None and self._now() - event[0] >= TIME_WARN_S:
            self._event = None
            self._diagnostics.set("time", OK, f"no time jump for {TIME_WARN_S:g} s; last: {event[1]}", **values)
