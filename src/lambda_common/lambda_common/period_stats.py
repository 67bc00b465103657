"""Period statistics of a periodic callback: achieved rate, missed periods, worst lateness.

A node that runs a control or estimation loop on a timer records the time of every tick (on the
clock its timer runs on: simulated time under ``use_sim_time``, else steady wall time) and reports
the window's figures in its diagnostics, so that a loop that falls behind on a loaded machine says
so instead of silently running at 80 % of its rate.

Definitions over a sliding window of ``window_s`` (ticks ``t_0 < t_1 < ... < t_n``, nominal period
``P``):

- interval ``d_k = t_k - t_{k-1}``; lateness ``d_k - P`` (its maximum is the worst lateness);
- missed periods ``max(0, round(d_k / P) - 1)`` (a tick that came two periods after the last one
  missed one period);
- achieved rate ``n / (t_n - t_0)``; miss fraction ``missed / (missed + n)``.

Levels: OK, WARN when the miss fraction reaches ``warn_miss_fraction`` or the worst lateness
reaches ``warn_lateness_periods`` periods, ERROR when the miss fraction reaches
``error_miss_fraction``. Before ``min_ticks`` intervals the level is OK with "collecting".

Examples
--------
>>> s = PeriodStats(0.01, window_s=1.0)
>>> for k in range(101):
...     _ = s.tick(k * 0.01 + (0.01 if k >= 50 else 0.0))   # one period lost at k = 50
>>> r = s.summary()
>>> r.missed, round(r.worst_lateness_s, 6), r.level_name
(1, 0.01, 'OK')
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

__all__ = ["PeriodStats", "PeriodSummary"]

_OK, _WARN, _ERROR = 0, 1, 2  # diagnostic_msgs levels (lambda_common.diagnostics)


@dataclass(frozen=True)
class PeriodSummary:
    """Figures of the current window (see the module docstring for definitions)."""

    period_s: float
    ticks: int
    rate_hz: float
    missed: int
    miss_fraction: float
    worst_lateness_s: float
    mean_interval_s: float
    level: int
    message: str
    total_ticks: int
    total_missed: int

    @property
    def level_name(self) -> str:
        """``OK``, ``WARN`` or ``ERROR``."""
        return ("OK", "WARN", "ERROR")[self.level]

    def values(self) -> dict[str, str]:
        """Key/value pairs for a DiagnosticStatus."""
        return {
            "period_s": f"{self.period_s:g}",
            "expected_rate_hz": f"{1.0 / self.period_s:.6g}",
            "achieved_rate_hz": f"{self.rate_hz:.6g}",
            "missed_periods": str(self.missed),
            "miss_fraction": f"{self.miss_fraction:.4f}",
            "worst_lateness_s": f"{self.worst_lateness_s:.6f}",
            "ticks_in_window": str(self.ticks),
            "total_ticks": str(self.total_ticks),
            "total_missed_periods": str(self.total_missed),
        }


class PeriodStats:
    """Sliding-window statistics of a periodic callback (pure: no ROS).

    Parameters
    ----------
    period_s : float
        Nominal period [s] (> 0).
    window_s : float
        Length of the sliding window [s].
    warn_miss_fraction, error_miss_fraction : float
        Miss fractions at which the level becomes WARN / ERROR.
    warn_lateness_periods : float
        Worst lateness (in periods) at which the level becomes WARN.
    min_ticks : int
        Intervals needed before a level other than OK is given.
    """

    def __init__(
        self,
        period_s: float,
        *,
        window_s: float = 5.0,
        warn_miss_fraction: float = 0.02,
        error_miss_fraction: float = 0.2,
        warn_lateness_periods: float = 5.0,
        min_ticks: int = 10,
    ):
        if not (math.isfinite(period_s) and period_s > 0):
            raise ValueError(f"period_s must be a finite number > 0, got {period_s!r}")
        if not (math.isfinite(window_s) and window_s >= period_s):
            raise ValueError(f"window_s must be >= period_s, got {window_s!r}")
        if not 0 < warn_miss_fraction <= error_miss_fraction <= 1:
            raise ValueError("need 0 < warn_miss_fraction <= error_miss_fraction <= 1")
        self.period_s = float(period_s)
        self.window_s = float(window_s)
        self.warn_miss_fraction = float(warn_miss_fraction)
        self.error_miss_fraction = float(error_miss_fraction)
        self.warn_lateness_periods = float(warn_lateness_periods)
        self.min_ticks = int(min_ticks)
        # (t, interval, missed) per tick after the first; the first tick of the window is _t_first
        self._ticks: deque[tuple[float, float, int]] = deque()
        self._missed_in_window = 0  # sum of the window's missed counts (kept, not summed per call)
        # ticks of decreasing interval: [0] is the window's longest
        self._longest: deque[tuple[float, float, int]] = deque()
        self._last: float | None = None
        self.total_ticks = 0
        self.total_missed = 0

    def reset(self) -> None:
        """Forget every tick (after a clock jump, on activation)."""
        self._ticks.clear()
        self._longest.clear()
        self._missed_in_window = 0
        self._last = None

    def tick(self, t_s: float) -> int:
        """Record a tick at time ``t_s`` [s]; return the periods missed before it.

        A tick at or before the previous one (the clock went back) restarts the window.
        """
        t = float(t_s)
        self.total_ticks += 1
        if self._last is None or not math.isfinite(t) or t <= self._last:
            self.reset()
            self._last = t if math.isfinite(t) else None
            return 0
        d = t - self._last
        missed = max(0, round(d / self.period_s) - 1)
        self._last = t
        entry = (t, d, missed)
        self._ticks.append(entry)
        self._missed_in_window += missed
        longest = self._longest
        while longest and longest[-1][1] <= d:
            longest.pop()
        longest.append(entry)
        self.total_missed += missed
        ticks = self._ticks
        while ticks and ticks[0][0] - ticks[0][1] < t - self.window_s - 1e-12:
            gone = ticks.popleft()
            self._missed_in_window -= gone[2]
            if longest[0] is gone:
                longest.popleft()
        return missed

    def summary(self) -> PeriodSummary:
        """Return the figures of the current window and their level."""
        n = len(self._ticks)
        P = self.period_s
        if n == 0:
            return PeriodSummary(P, 0, 0.0, 0, 0.0, 0.0, 0.0, _OK, "collecting", self.total_ticks, self.total_missed)
        span = self._ticks[-1][0] - (self._ticks[0][0] - self._ticks[0][1])
        missed = self._missed_in_window
        worst = self._longest[0][1] - P
        rate = n / span if span > 0 else 0.0
        frac = missed / (missed + n)
        level, msg = _OK, f"{rate:.1f} Hz of {1 / P:.1f} Hz"
        if n < self.min_ticks:
            msg = f"collecting ({n} periods)"
        elif frac >= self.error_miss_fraction:
            level, msg = _ERROR, f"missing periods: {missed} of {missed + n} ({100 * frac:.0f} %), {msg}"
        elif frac >= self.warn_miss_fraction:
            level, msg = _WARN, f"missing periods: {missed} of {missed + n} ({100 * frac:.1f} %), {msg}"
        elif worst >= self.warn_lateness_periods * P:
            level, msg = _WARN, f"late period: {worst * 1e3:.1f} ms behind, {msg}"
        return PeriodSummary(
            P, n, rate, missed, frac, max(worst, 0.0), span / n, level, msg, self.total_ticks, self.total_missed
        )
