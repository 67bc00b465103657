"""Preprocessing of identification data (thesis Sec. 3.7.2).

Offsets are handled in one of the thesis' three ways: deviations from known
equilibrium values (3.29-3.30, :func:`remove_equilibrium`), deviations from the
sample means (3.31-3.32, :func:`remove_means`, the thesis' choice) or an offset
term estimated with the model (3.33-3.34, ``tfest(..., offset=True)`` and
:func:`offset_alpha`).  Drifts are removed by :func:`detrend`, disturbances outside
the band of interest by :func:`bandlimit`, bursts are flagged by
:func:`flag_outliers`, and several recorded time series are brought onto one time
base by :func:`resample`.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy import signal

__all__ = [
    "bandlimit",
    "detrend",
    "flag_outliers",
    "offset_alpha",
    "remove_equilibrium",
    "remove_means",
    "replace_outliers",
    "resample",
]


def remove_equilibrium(x_m, x_bar: float) -> np.ndarray:
    """Deviation from an equilibrium value, Eqs. (3.29)-(3.30).

    Parameters
    ----------
    x_m : array_like
        Measured samples (``y_m`` or ``u_m``).
    x_bar : float
        Equilibrium value (``y_bar`` or ``u_bar``), e.g. the steady state before the experiment.

    Returns
    -------
    ndarray
        ``x_m - x_bar``.
    """
    return np.asarray(x_m, dtype=float) - float(x_bar)


def remove_means(*series) -> tuple[np.ndarray, ...]:
    """Subtract the sample mean of each series, Eqs. (3.31)-(3.32).

    Parameters
    ----------
    *series : array_like
        One or more signals (typically ``u_m``, ``y_m``).

    Returns
    -------
    tuple of ndarray
        The zero-mean signals, in the order given.
    """
    return tuple(np.asarray(x, dtype=float) - np.mean(x) for x in series)


def offset_alpha(num, den, y_bar: float, u_bar: float) -> float:
    """Offset term of the dynamic equation, Eq. (3.34), for a continuous-time model.

    For ``A(s) y = B(s) u + alpha`` the static relation is ``A(0) y_bar = B(0) u_bar + alpha``,
    the continuous-time counterpart of ``A(1)``, ``B(1)`` in (3.34).

    Parameters
    ----------
    num, den : array_like
        ``B(s)`` and ``A(s)``, coefficients in descending powers of ``s``.
    y_bar, u_bar : float
        Output and input levels of a steady state.

    Returns
    -------
    float
        ``alpha = A(0) y_bar - B(0) u_bar``.
    """
    return float(np.asarray(den, dtype=float)[-1] * y_bar - np.asarray(num, dtype=float)[-1] * u_bar)


def detrend(x, kind: str = "linear") -> np.ndarray:
    """Remove a linear trend (drift) or the mean from a signal.

    Parameters
    ----------
    x : array_like
        Samples (assumed equally spaced).
    kind : {'linear', 'constant'}, optional
        Least-squares straight line or mean.

    Returns
    -------
    ndarray
        Detrended samples.
    """
    return signal.detrend(np.asarray(x, dtype=float), type=kind)


def bandlimit(x, dt: float, f_high_hz: float | None = None, f_low_hz: float | None = None, order: int = 4):
    """Zero-phase Butterworth band-limiting (forward-backward filtering).

    Parameters
    ----------
    x : array_like
        Equally spaced samples.
    dt : float
        Sample period [s].
    f_high_hz : float, optional
        Upper edge [Hz] (low-pass); None for none.
    f_low_hz : float, optional
        Lower edge [Hz] (high-pass); None for none.
    order : int, optional
        Butterworth order of each edge.

    Returns
    -------
    ndarray
        Filtered samples (no phase shift, so the input-output timing is kept when both
        signals are filtered alike).
    """
    x = np.asarray(x, dtype=float)
    fs = 1.0 / dt
    if f_high_hz is not None and not 0 < f_high_hz < fs / 2:
        raise ValueError(f"f_high_hz must lie in (0, {fs / 2}) Hz, got {f_high_hz}")
    if f_low_hz is not None and not 0 < f_low_hz < fs / 2:
        raise ValueError(f"f_low_hz must lie in (0, {fs / 2}) Hz, got {f_low_hz}")
    if f_high_hz is not None and f_low_hz is not None:
        sos = signal.butter(order, [f_low_hz, f_high_hz], btype="bandpass", fs=fs, output="sos")
    elif f_high_hz is not None:
        sos = signal.butter(order, f_high_hz, btype="lowpass", fs=fs, output="sos")
    elif f_low_hz is not None:
        sos = signal.butter(order, f_low_hz, btype="highpass", fs=fs, output="sos")
    else:
        return x.copy()
    return signal.sosfiltfilt(sos, x)


def flag_outliers(x, threshold: float = 6.0, window: int = 11) -> np.ndarray:
    """Flag bursts and outliers by a robust (median/MAD) test.

    A sample is an outlier when it differs from the running median of ``window`` samples
    by more than ``threshold`` robust standard deviations (1.4826 times the median
    absolute deviation of those differences).

    Parameters
    ----------
    x : array_like
        Samples.
    threshold : float, optional
        Limit in robust standard deviations.
    window : int, optional
        Odd length of the running median.

    Returns
    -------
    ndarray of bool
        True where a sample is flagged.
    """
    x = np.asarray(x, dtype=float)
    window = int(window) | 1
    med = signal.medfilt(x, window) if len(x) >= window else np.full_like(x, np.median(x))
    d = x - med
    mad = 1.4826 * np.median(np.abs(d - np.median(d)))
    if mad == 0.0:
        scale = np.std(d)
        if scale == 0.0:
            return np.zeros(len(x), dtype=bool)
        mad = scale
    return (np.abs(d) > threshold * mad) | ~np.isfinite(x)


def replace_outliers(x, mask) -> np.ndarray:
    """Replace flagged samples by linear interpolation between their unflagged neighbours.

    Parameters
    ----------
    x : array_like
        Samples.
    mask : array_like of bool
        Samples to replace (e.g. from :func:`flag_outliers`).

    Returns
    -------
    ndarray
        Repaired copy.
    """
    x = np.asarray(x, dtype=float).copy()
    mask = np.asarray(mask, dtype=bool)
    if mask.all():
        raise ValueError("every sample is flagged; nothing to interpolate from")
    idx = np.arange(len(x))
    x[mask] = np.interp(idx[mask], idx[~mask], x[~mask])
    return x


def resample(
    series: Mapping[str, tuple],
    dt: float,
    *,
    hold: set[str] | frozenset[str] = frozenset(),
    t_start: float | None = None,
    t_end: float | None = None,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Bring several time series onto one equally spaced time base.

    Parameters
    ----------
    series : mapping of str to (t, x)
        Named series with their own (increasing) sample times [s].
    dt : float
        Sample period of the common time base [s].
    hold : set of str, optional
        Names resampled by zero-order hold (last value, right for commands that are
        piecewise constant, such as the PRBS); the others are interpolated linearly.
    t_start, t_end : float, optional
        Limits of the time base; default the interval covered by all series.

    Returns
    -------
    t : ndarray
        Common time base.
    data : dict of str to ndarray
        The resampled series.
    """
    if not series:
        raise ValueError("no series to resample")
    if not dt > 0:
        raise ValueError(f"dt must be positive, got {dt}")
    clean = {}
    for name, (t, x) in series.items():
        t = np.asarray(t, dtype=float)
        x = np.asarray(x, dtype=float)
        if t.shape != x.shape or t.ndim != 1 or len(t) < 2:
            raise ValueError(f"series {name!r}: need at least two samples with matching times")
        order = np.argsort(t, kind="stable")
        clean[name] = (t[order], x[order])
    lo = max(t[0] for t, _ in clean.values()) if t_start is None else float(t_start)
    hi = min(t[-1] for t, _ in clean.values()) if t_end is None else float(t_end)
    if hi <= lo:
        raise ValueError("the series do not overlap in time")
    n = int(np.floor((hi - lo) / dt + 1e-9)) + 1
    tb = lo + dt * np.arange(n)
    out = {}
    for name, (t, x) in clean.items():
        if name in hold:
            i = np.clip(np.searchsorted(t, tb + 1e-9 * dt, side="right") - 1, 0, len(t) - 1)
            out[name] = x[i]
        else:
            out[name] = np.interp(tb, t, x)
    return tb, out
