"""Playback schedule of recorded messages (pure: no rclpy, no sleeping).

The replay node asks :class:`Schedule` when each message is due on the wall
clock and which bag time ``/clock`` shows at a given wall instant; in lock-step
it plays :func:`lockstep_steps`, the recording cut into steps of bag time.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import TypeVar

__all__ = ["ClockPacer", "Schedule", "lockstep_steps", "parse_remap"]

M = TypeVar("M")


@dataclass(frozen=True)
class Schedule:
    """Map bag log time to wall time for one pass over a recording.

    Parameters
    ----------
    bag_start_ns : int
        Bag time at which playback starts (first message time + start offset) [ns].
    wall_start_s : float
        Monotonic wall time of the start of the pass [s].
    rate : float
        Playback rate factor (2.0: twice as fast as recorded), > 0.
    """

    bag_start_ns: int
    wall_start_s: float
    rate: float

    def __post_init__(self):
        if not self.rate > 0.0:
            raise ValueError(f"rate must be > 0, got {self.rate}")

    def due(self, bag_time_ns: int) -> float:
        """Wall time [s] at which a message logged at ``bag_time_ns`` is published."""
        return self.wall_start_s + (bag_time_ns - self.bag_start_ns) * 1e-9 / self.rate

    def bag_time(self, wall_s: float) -> int:
        """Bag time [ns] shown on ``/clock`` at wall time ``wall_s``."""
        return self.bag_start_ns + int(round((wall_s - self.wall_start_s) * self.rate * 1e9))


class ClockPacer:
    """When to publish ``/clock``: at most once per period of wall time, on a regular grid.

    ``/clock`` goes out at ``clock_rate_hz`` and at no other time, whatever the message rate; a
    late tick is not caught up (the next one is a full period later), so the ``n``-th tick is
    never before ``start_s + (n - 1) * period_s``: the rate never exceeds ``1 / period_s``.

    Parameters
    ----------
    period_s : float
        Wall time between ``/clock`` messages [s], > 0.
    start_s : float
        Monotonic wall time of the first tick [s].

    Examples
    --------
    >>> p = ClockPacer(0.01, 100.0)
    >>> p.due(100.0), p.tick(100.0), p.due(100.005), p.due(100.01)
    (True, None, False, True)
    """

    def __init__(self, period_s: float, start_s: float):
        if not period_s > 0.0:
            raise ValueError(f"period_s must be > 0, got {period_s}")
        self.period_s = float(period_s)
        self.start_s = float(start_s)
        self.next_s = float(start_s)

    def due(self, now_s: float) -> bool:
        """Return True if a ``/clock`` message is due at wall time ``now_s``."""
        return now_s >= self.next_s

    def tick(self, now_s: float) -> None:
        """Record that ``/clock`` was published at ``now_s``."""
        self.next_s += self.period_s
        if self.next_s <= now_s:  # late (a loaded machine): restart the grid, do not burst
            self.next_s = now_s + self.period_s


def lockstep_steps(messages: Iterable[M], start_ns: int, period_ns: int) -> Iterator[tuple[int, list[M]]]:
    """Cut a recording into lock-step steps of bag time.

    Step ``k`` has the time ``t_k = start_ns + k * period_ns`` and the messages logged in
    ``(t_{k-1}, t_k]`` (step 0: those at ``start_ns`` or before), so a message is never played
    in a step before its log time, and a bag recorded in lock-step (every message logged at its
    step's time) is played back step for step when ``period_ns`` is the recording's period.
    Steps without messages are yielded too (simulated time advances evenly); the last step is
    the first one at or after the last message.

    Parameters
    ----------
    messages : iterable
        The messages in log-time order, each with an integer ``timestamp_ns`` attribute.
    start_ns : int
        Time of step 0 [ns].
    period_ns : int
        Bag time between steps [ns], > 0.

    Yields
    ------
    (int, list)
        The step's time [ns] and its messages in log-time order.

    Raises
    ------
    ValueError
        If ``period_ns`` is not positive or a message is older than the one before it.

    Examples
    --------
    >>> from types import SimpleNamespace as M
    >>> msgs = [M(timestamp_ns=t) for t in (0, 10, 10, 35)]
    >>> [(t, [m.timestamp_ns for m in ms]) for t, ms in lockstep_steps(msgs, 0, 10)]
    [(0, [0]), (10, [10, 10]), (20, []), (30, []), (40, [35])]
    """
    if not period_ns > 0:
        raise ValueError(f"period_ns must be > 0, got {period_ns}")
    t_k, batch, last = int(start_ns), [], None
    for m in messages:
        ts = int(m.timestamp_ns)
        if last is not None and ts < last:
            raise ValueError(f"message at {ts} ns comes after one at {last} ns: not in log-time order")
        last = ts
        while ts > t_k:
            yield t_k, batch
            t_k, batch = t_k + int(period_ns), []
        batch.append(m)
    yield t_k, batch  # the last message's step (step 0 alone for an empty recording)


def parse_remap(rules) -> dict[str, str]:
    """Parse remapping rules ``"/from:=/to"``.

    Parameters
    ----------
    rules : iterable of str
        Rules; empty strings are ignored.

    Returns
    -------
    dict of str to str

    Raises
    ------
    ValueError
        On a rule without ``:=`` or with a relative name.
    """
    out: dict[str, str] = {}
    for rule in rules:
        if not rule:
            continue
        src, sep, dst = rule.partition(":=")
        if not sep or not src.startswith("/") or not dst.startswith("/"):
            raise ValueError(f"remap rule {rule!r} is not '/from:=/to'")
        out[src] = dst
    return out
