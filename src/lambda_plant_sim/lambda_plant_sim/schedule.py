"""Tick schedule of the plant simulator's wall timer (no ROS).

How many simulation periods a timer tick advances, and the timing figures the node reports:

real time (``accelerated=False``)
    Simulated time is locked to the wall clock on the schedule ``t0 + k * period``: a late tick
    advances every period due since the previous tick (the extra ones are counted as *missed*).
accelerated (``accelerated=True``)
    Every tick advances exactly one period -- the graph sees every simulated period (``/clock``
    and all topics) -- and when the machine cannot keep up the simulation simply runs slower
    than requested.  A tick that comes more than half a wall period after its slot on the
    schedule is counted *late*; the schedule restarts from it (no debt is carried).  The
    achieved rate factor is simulated time over wall time.

Examples
--------
>>> s = TickSchedule(wall_period_s=0.001, sim_period_s=0.01, accelerated=True)
>>> [s.tick(t) for t in (0.0, 0.001, 0.005, 0.006)]
[1, 1, 1, 1]
>>> s.late_ticks, round(s.achieved_rate_factor(), 3)
(1, 5.714)
"""

from __future__ import annotations

import math

__all__ = ["TickSchedule"]


class TickSchedule:
    """Periods to advance per wall-timer tick, late/missed counts and the achieved rate.

    Parameters
    ----------
    wall_period_s : float
        Nominal wall-clock interval of the timer [s].
    sim_period_s : float
        Simulated time of one period [s] (``1 / publish_rate_hz``).
    accelerated : bool
        False: real time with catch-up; True: one period per tick (see the module docstring).
    """

    def __init__(self, wall_period_s: float, sim_period_s: float, accelerated: bool):
        if not (wall_period_s > 0.0 and sim_period_s > 0.0):
            raise ValueError(f"periods must be > 0: wall {wall_period_s!r}, sim {sim_period_s!r}")
        self.wall_period_s = float(wall_period_s)
        self.sim_period_s = float(sim_period_s)
        self.accelerated = bool(accelerated)
        self.ticks = 0  # timer ticks seen
        self.periods_advanced = 0  # simulation periods advanced by them
        self.missed = 0  # real time: periods advanced without a tick of their own
        self.late_ticks = 0  # accelerated: ticks more than half a period behind their slot
        self.intervals: list[float] = []  # wall intervals between ticks [s]
        self._t_first: float | None = None
        self._t_last: float | None = None
        self._t0 = 0.0
        self._k_done = 0
        self._window: tuple[float, int] | None = None  # (wall time, periods) at the window start

    def tick(self, now: float) -> int:
        """Register a timer tick at wall time ``now`` [s] and return the periods to advance (>= 1)."""
        p = self.wall_period_s
        if self._t_last is None:  # the first tick defines the schedule
            self._t_first = now
            self._t0 = now - p
            self._k_done = 0
            self._window = (now - p, 0)  # the first period counts from one wall period before
        else:
            self.intervals.append(now - self._t_last)
            if len(self.intervals) > 200000:
                del self.intervals[:100000]
        self._t_last = now
        self.ticks += 1
        if self.accelerated:
            slot = self._t0 + (self._k_done + 1) * p
            if now - slot > 0.5 * p:
                self.late_ticks += 1
                self._t0 = now - (self._k_done + 1) * p  # restart the schedule from this tick
            self._k_done += 1
            n = 1
        else:
            k_now = int(math.floor((now - self._t0) / p + 0.5))
            n = max(k_now - self._k_done, 1)
            self.missed += n - 1
            self._k_done += n
            self._t0 = min(self._t0, now - self._k_done * p)  # follow the earliest ticks
        self.periods_advanced += n
        return n

    def achieved_rate_factor(self, now: float | None = None) -> float:
        """Return simulated time over wall time since the first tick (NaN before the first).

        Parameters
        ----------
        now : float, optional
            Wall time [s]; the last tick by default.
        """
        if self._t_first is None:
            return math.nan
        now = self._t_last if now is None else now
        # the first tick's period counts from one wall period before it
        wall = now - self._t_first + self.wall_period_s
        return self.periods_advanced * self.sim_period_s / wall if wall > 0 else math.nan

    def window_rate_factor(self, now: float | None = None) -> float:
        """Achieved rate factor since the previous call (or the first tick), then restart the window."""
        if self._window is None:
            return math.nan
        now = self._t_last if now is None else now
        t_w, k_w = self._window
        self._window = (now, self.periods_advanced)
        wall = now - t_w
        if wall <= 0:
            return math.nan
        return (self.periods_advanced - k_w) * self.sim_period_s / wall
