"""Comparison of two time series: one time base, plateau steady-state errors, max deviation, RMS.

Pure numpy.  The error is always ``b - a`` (e.g. simulated twin minus test
bed), interpolated onto one uniform time grid over the overlap of both.

Plateaus are intervals where a reference signal (e.g. the water-brake torque
set-point of Exp. I: 300 -> 400 -> 300 -> 500 -> 300 N*m) stays within a
tolerance for at least a minimum duration; the steady-state error of a plateau
is the mean error over its last ``settle_fraction`` (transients excluded).

Examples
--------
>>> import numpy as np
>>> from lambda_experiments.compare import compare_signals
>>> t = np.linspace(0.0, 10.0, 1001)
>>> r = compare_signals(t, np.sin(t), t, np.sin(t) + 0.1)
>>> round(r.rms, 6), round(r.max_deviation, 6)
(0.1, 0.1)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

__all__ = [
    "Plateau",
    "PlateauError",
    "SignalComparison",
    "common_grid",
    "resample",
    "find_plateaus",
    "steady_state_errors",
    "compare_signals",
]


@dataclass(frozen=True)
class Plateau:
    """An interval where the reference is constant.

    Parameters
    ----------
    t_start, t_end : float
        Interval [s] on the comparison's time base.
    value : float
        Reference value (median over the interval).
    """

    t_start: float
    t_end: float
    value: float


@dataclass(frozen=True)
class PlateauError:
    """Steady-state comparison over the settled part of one plateau.

    Parameters
    ----------
    plateau : Plateau
        The plateau.
    t_from : float
        Start of the averaging window [s] (end of the plateau minus ``settle_fraction`` of it).
    mean_a, mean_b : float
        Means of the two signals over the window.
    error : float
        ``mean_b - mean_a``.
    samples : int
        Grid points in the window.
    """

    plateau: Plateau
    t_from: float
    mean_a: float
    mean_b: float
    error: float
    samples: int


@dataclass
class SignalComparison:
    """Result of :func:`compare_signals`.

    Parameters
    ----------
    t : numpy.ndarray
        Common time grid [s].
    a, b : numpy.ndarray
        Both signals on the grid.
    error : numpy.ndarray
        ``b - a`` on the grid.
    rms : float
        Root mean square of the error.
    max_deviation : float
        Largest absolute error.
    t_max_deviation : float
        Where it occurs [s].
    mean_error : float
        Mean of the error (bias).
    steady_state : list of PlateauError
        Per-plateau steady-state errors (empty without a reference).
    """

    t: np.ndarray
    a: np.ndarray
    b: np.ndarray
    error: np.ndarray
    rms: float
    max_deviation: float
    t_max_deviation: float
    mean_error: float
    steady_state: list = field(default_factory=list)

    @property
    def max_steady_state_error(self) -> float:
        """Largest absolute steady-state error over the plateaus (nan without plateaus)."""
        return max((abs(p.error) for p in self.steady_state), default=float("nan"))

    def summary(self) -> dict:
        """Scalars and plateaus as a JSON-ready dict."""
        return {
            "samples": int(self.t.size),
            "t_start": float(self.t[0]),
            "t_end": float(self.t[-1]),
            "dt": float(self.t[1] - self.t[0]) if self.t.size > 1 else 0.0,
            "rms": self.rms,
            "max_deviation": self.max_deviation,
            "t_max_deviation": self.t_max_deviation,
            "mean_error": self.mean_error,
            "max_steady_state_error": None if not self.steady_state else self.max_steady_state_error,
            "steady_state": [
                {**asdict(p.plateau), **{k: v for k, v in asdict(p).items() if k != "plateau"}}
                for p in self.steady_state
            ],
        }


def _spacing(t: np.ndarray) -> float:
    d = np.diff(t)
    d = d[d > 0]
    return float(np.median(d)) if d.size else 0.0


def common_grid(t_a: np.ndarray, t_b: np.ndarray, dt: float | None = None) -> np.ndarray:
    """Uniform time grid over the overlap of two sample time vectors.

    Parameters
    ----------
    t_a, t_b : array_like
        Sample times [s], sorted.
    dt : float, optional
        Grid step [s]; default: the median sample spacing of the coarser signal.

    Returns
    -------
    numpy.ndarray

    Raises
    ------
    ValueError
        If the signals do not overlap in time or have fewer than two samples.
    """
    t_a, t_b = np.asarray(t_a, float), np.asarray(t_b, float)
    if t_a.size < 2 or t_b.size < 2:
        raise ValueError("each signal needs at least two samples")
    lo, hi = max(t_a[0], t_b[0]), min(t_a[-1], t_b[-1])
    if not hi > lo:
        raise ValueError(
            f"the signals do not overlap in time (a: {t_a[0]:.3f}..{t_a[-1]:.3f} s, "
            f"b: {t_b[0]:.3f}..{t_b[-1]:.3f} s)"
        )
    step = dt if dt else max(_spacing(t_a), _spacing(t_b))
    if not step > 0:
        raise ValueError("cannot derive a time step; give dt")
    n = int(np.floor((hi - lo) / step + 1e-9)) + 1
    return lo + step * np.arange(n)


def resample(t: np.ndarray, y: np.ndarray, grid: np.ndarray, method: str = "linear") -> np.ndarray:
    """Values of a sampled signal on a grid.

    Parameters
    ----------
    t, y : array_like
        Samples (times sorted) [s].
    grid : array_like
        Target times [s].
    method : {"linear", "hold"}
        Linear interpolation, or zero-order hold (last sample at or before; for
        set-points and commands published on change).

    Returns
    -------
    numpy.ndarray
    """
    t, y, grid = np.asarray(t, float), np.asarray(y, float), np.asarray(grid, float)
    if method == "linear":
        return np.interp(grid, t, y)
    if method == "hold":
        idx = np.searchsorted(t, grid, side="right") - 1
        return y[np.clip(idx, 0, y.size - 1)]
    raise ValueError(f"method must be 'linear' or 'hold', not {method!r}")


def find_plateaus(t: np.ndarray, ref: np.ndarray, tol: float, min_duration_s: float) -> list[Plateau]:
    """Intervals where a reference stays within ``tol`` of its value at the interval start.

    Parameters
    ----------
    t, ref : array_like
        Reference on a (uniform) grid [s].
    tol : float
        Allowed deviation within a plateau (reference unit).
    min_duration_s : float
        Shortest plateau kept [s].

    Returns
    -------
    list of Plateau
    """
    t, ref = np.asarray(t, float), np.asarray(ref, float)
    out: list[Plateau] = []
    start = 0
    for i in range(1, t.size + 1):
        if i == t.size or abs(ref[i] - ref[start]) > tol:
            if t[i - 1] - t[start] >= min_duration_s:
                out.append(Plateau(float(t[start]), float(t[i - 1]), float(np.median(ref[start:i]))))
            start = i
    return out


def steady_state_errors(
    t: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    plateaus: Sequence[Plateau],
    settle_fraction: float = 0.5,
    guard_s: float | None = None,
) -> list[PlateauError]:
    """Mean ``b - a`` over the settled last part of every plateau.

    Parameters
    ----------
    t, a, b : array_like
        Both signals on one grid [s].
    plateaus : sequence of Plateau
        From :func:`find_plateaus`.
    settle_fraction : float
        Fraction (0, 1] of each plateau, at its end, that is averaged.
    guard_s : float, optional
        Points this close to the plateau's end are left out (they may interpolate
        across the next step); default: one grid step [s].

    Returns
    -------
    list of PlateauError
    """
    if not 0.0 < settle_fraction <= 1.0:
        raise ValueError("settle_fraction must be in (0, 1]")
    t, a, b = np.asarray(t, float), np.asarray(a, float), np.asarray(b, float)
    guard = (float(t[1] - t[0]) if t.size > 1 else 0.0) if guard_s is None else guard_s
    out = []
    for p in plateaus:
        t_from = p.t_end - settle_fraction * (p.t_end - p.t_start)
        m = (t >= t_from) & (t < p.t_end - guard)
        if not m.any():
            continue
        ma, mb = float(a[m].mean()), float(b[m].mean())
        out.append(PlateauError(p, float(t_from), ma, mb, mb - ma, int(m.sum())))
    return out


def compare_signals(
    t_a,
    y_a,
    t_b,
    y_b,
    *,
    dt: float | None = None,
    method: str = "linear",
    plateaus: Sequence[Plateau] = (),
    settle_fraction: float = 0.5,
) -> SignalComparison:
    """Compare two sampled signals on one time base.

    Parameters
    ----------
    t_a, y_a : array_like
        Signal a (e.g. the test-bed run) [s], [unit].
    t_b, y_b : array_like
        Signal b (e.g. its simulated twin), same unit.
    dt : float, optional
        Grid step [s] (default: the coarser median spacing).
    method : {"linear", "hold"}
        Resampling of both signals.
    plateaus : sequence of Plateau
        Reference plateaus for steady-state errors.
    settle_fraction : float
        See :func:`steady_state_errors`.

    Returns
    -------
    SignalComparison
    """
    grid = common_grid(t_a, t_b, dt)
    a = resample(t_a, y_a, grid, method)
    b = resample(t_b, y_b, grid, method)
    err = b - a
    k = int(np.argmax(np.abs(err)))
    return SignalComparison(
        t=grid,
        a=a,
        b=b,
        error=err,
        rms=float(np.sqrt(np.mean(err**2))),
        max_deviation=float(abs(err[k])),
        t_max_deviation=float(grid[k]),
        mean_error=float(err.mean()),
        steady_state=steady_state_errors(grid, a, b, plateaus, settle_fraction) if plateaus else [],
    )
