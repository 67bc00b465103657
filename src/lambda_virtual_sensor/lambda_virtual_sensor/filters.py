"""Causal scalar filters and delay lines for variable-step estimators (no ROS).

* :class:`LowPass` -- ``H_fi(s) = 1 / (tau s + 1)``, exact zero-order-hold update for any step.
* :class:`FilteredDerivative` -- ``H_df(s) = s / (tau s + 1)`` (= ``(x - H_fi x) / tau``), the
  realisable derivative of thesis Eqs. 2.70, 2.90 and 4.30; ``tau`` trades noise against delay.
* :class:`DelayLine` -- time-stamped transport delay with linear interpolation and a
  time-varying delay (Eqs. 2.85, 2.95-2.101).

All of them take the sample time ``t`` [s] and refuse steps that go back in time.

Examples
--------
>>> f = LowPass(tau=0.1)
>>> f.update(0.0, 1.0)
1.0
>>> round(f.update(0.1, 2.0), 4)   # one time constant after a step of +1
1.6321
"""

from __future__ import annotations

import bisect
import math

__all__ = ["LowPass", "FilteredDerivative", "DelayLine"]


class LowPass:
    """First-order low-pass ``1 / (tau s + 1)``, exact for inputs held over the step.

    Parameters
    ----------
    tau : float
        Time constant [s]; 0 passes the input through.
    ramp : bool
        Exact for inputs varying linearly between samples (first-order hold) instead of held
        (zero-order hold); no half-sample lag on ramps.
    """

    def __init__(self, tau: float, ramp: bool = False):
        if not (math.isfinite(tau) and tau >= 0.0):
            raise ValueError(f"tau: value {tau!r} must be finite and >= 0")
        self.tau = float(tau)
        self.ramp = bool(ramp)
        self.y: float | None = None
        self._t: float | None = None
        self._x: float | None = None

    def reset(self, value: float | None = None, t: float | None = None) -> None:
        """Forget the state (or set it to ``value`` at time ``t``)."""
        self.y = value
        self._t = t if value is not None else None
        self._x = value

    def update(self, t: float, x: float) -> float:
        """Filter sample ``x`` taken at ``t`` [s]; the first sample initialises the state."""
        if self.y is None or self._t is None:
            self.y, self._t, self._x = float(x), float(t), float(x)
            return self.y
        h = t - self._t
        if h < 0.0:
            raise ValueError(f"time went back: {t} < {self._t}")
        self._t = float(t)
        x_old, self._x = self._x, float(x)
        if self.tau <= 0.0:
            self.y = float(x)
        elif self.ramp and h > 0.0 and x_old is not None:
            e = math.exp(-h / self.tau)
            s = (x - x_old) / h  # y = x - s tau is the particular solution for a ramp
            self.y = x - s * self.tau + (self.y - (x_old - s * self.tau)) * e
        else:
            a = 1.0 - math.exp(-h / self.tau)
            self.y += a * (x - self.y)
        return self.y


class FilteredDerivative:
    """Realisable derivative ``s / (tau s + 1)``: ``(x - LowPass(tau) x) / tau``.

    Parameters
    ----------
    tau : float
        Filter time constant [s] (> 0).  The derivative of a ramp of slope ``r`` converges to
        ``r`` with time constant ``tau``; white noise of standard deviation ``sigma`` sampled at
        ``h`` comes out with roughly ``sigma / tau * sqrt(h / (2 tau))``.
    """

    def __init__(self, tau: float):
        if not (math.isfinite(tau) and tau > 0.0):
            raise ValueError(f"tau: value {tau!r} must be finite and > 0")
        self._lp = LowPass(tau, ramp=True)
        self.tau = float(tau)
        self.y = 0.0

    def reset(self, value: float | None = None, t: float | None = None) -> None:
        """Forget the state; the next sample starts with a zero derivative."""
        self._lp.reset(value, t)
        self.y = 0.0

    def update(self, t: float, x: float) -> float:
        """Return the filtered derivative after sample ``x`` at ``t`` [unit of x per s]."""
        xf = self._lp.update(t, x)
        self.y = (x - xf) / self.tau
        return self.y


class DelayLine:
    """Transport delay of a sampled signal, read at ``t - tau`` with linear interpolation.

    Parameters
    ----------
    max_delay : float
        Longest delay that will be asked for [s]; older samples are dropped.
    """

    def __init__(self, max_delay: float):
        if not (math.isfinite(max_delay) and max_delay > 0.0):
            raise ValueError(f"max_delay: value {max_delay!r} must be finite and > 0")
        self.max_delay = float(max_delay)
        self._t: list[float] = []
        self._v: list[float] = []

    def reset(self) -> None:
        """Drop every sample."""
        self._t.clear()
        self._v.clear()

    def __len__(self) -> int:
        return len(self._t)

    def push(self, t: float, value: float) -> None:
        """Append sample ``value`` at time ``t`` (non-decreasing)."""
        if self._t and t < self._t[-1]:
            raise ValueError(f"time went back: {t} < {self._t[-1]}")
        self._t.append(float(t))
        self._v.append(float(value))
        # keep one sample older than max_delay for the interpolation; trim in blocks
        if len(self._t) > 64 and self._t[32] < t - self.max_delay:
            k = bisect.bisect_left(self._t, t - self.max_delay) - 1
            if k > 0:
                del self._t[:k]
                del self._v[:k]

    def read(self, t: float, tau: float) -> float:
        """Value at ``t - tau`` (clamped to the oldest and newest samples); NaN if empty."""
        if not self._t:
            return math.nan
        tq = t - min(max(tau, 0.0), self.max_delay)
        ts = self._t
        if tq >= ts[-1]:
            return self._v[-1]
        if tq <= ts[0]:
            return self._v[0]
        k = bisect.bisect_right(ts, tq)
        t0, t1 = ts[k - 1], ts[k]
        v0, v1 = self._v[k - 1], self._v[k]
        if t1 <= t0:
            return v1
        return v0 + (v1 - v0) * (tq - t0) / (t1 - t0)
