"""A never-decreasing seconds clock from a simulated-time source, for the gateway core (no ROS).

With ``use_sim_time`` the gateway's ages, stale timeouts, EM watchdog and transmit schedule run on
simulated time.  ROS time is 0 until the first ``/clock`` message and can jump back (a simulator
restarted, a bag looped): :class:`MonotonicClock` turns such a source into a clock that never
decreases.  A backward jump is absorbed -- the clock holds its last value and continues from there
with the source's increments -- so ages never become negative and a command received before the
jump cannot look fresh for the length of the jump.  A forward jump (the first ``/clock`` after
time 0, a skipped span) is passed through: every age grows by it, which makes inputs stale and the
EM command not fresh (fail safe).

Examples
--------
>>> t = [5.0]
>>> clock = MonotonicClock(lambda: t[0])
>>> clock()
5.0
>>> t[0] = 1.0          # the source restarts
>>> clock()
5.0
>>> t[0] = 1.5
>>> clock()
5.5
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable

__all__ = ["MonotonicClock"]


class MonotonicClock:
    """Seconds from ``source`` that never decrease (backward jumps absorbed).

    Parameters
    ----------
    source : callable
        ``source() -> float``: the time [s], e.g. the node's ROS clock in simulated time.

    Attributes
    ----------
    jumps_back : int
        Backward jumps of the source absorbed so far.
    """

    def __init__(self, source: Callable[[], float]):
        self._source = source
        self._lock = threading.Lock()
        self._offset = 0.0
        self._last: float | None = None
        self.jumps_back = 0

    def __call__(self) -> float:
        """Return the current time [s] (thread-safe)."""
        t = float(self._source())
        with self._lock:
            if not math.isfinite(t):
                return 0.0 if self._last is None else self._last
            v = t + self._offset
            if self._last is not None and v < self._last:
                self._offset += self._last - v
                v = self._last
                self.jumps_back += 1
            self._last = v
            return v
