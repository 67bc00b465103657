"""Rational, stable, minimum-phase fits of D-scale magnitudes (D-step of the D-K iteration).

SLICOT ``SB10YD`` (slycot) fits a SISO state-space system to frequency-response data with poles
and zeros constrained to the open left half-plane (``flag = 1``). A D scale is known only in
magnitude, so the magnitude is fitted; the order is chosen automatically as the smallest one whose
(optionally weighted) log-magnitude error is below a tolerance, up to a maximum order.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

__all__ = ["DScaleFit", "fit_dscale", "fit_magnitude", "log_fit_error"]


@dataclass
class DScaleFit:
    """A fitted D scale.

    Attributes
    ----------
    sys : control.StateSpace
        Stable, minimum-phase, biproper SISO system with ``|sys(jω)| ≈ magnitude``.
    order : int
        Its state dimension.
    error : float
        Weighted maximum of ``|ln|sys(jω)| − ln magnitude|`` over the grid.
    """

    sys: ct.StateSpace
    order: int
    error: float


def log_fit_error(sys, omega, magnitude, weight=None) -> float:
    """Weighted maximum absolute log-magnitude error of a fit.

    Parameters
    ----------
    sys : control.LTI
        Fitted SISO system.
    omega : array_like
        Frequencies [rad/s].
    magnitude : array_like
        Target magnitudes (positive).
    weight : array_like, optional
        Non-negative weights per frequency (default 1).

    Returns
    -------
    float
    """
    omega = np.asarray(omega, dtype=float)
    fit = np.abs(np.asarray(sys(1j * omega)).reshape(-1))
    err = np.abs(np.log(np.maximum(fit, 1e-300)) - np.log(np.asarray(magnitude, dtype=float)))
    if weight is not None:
        err = err * np.asarray(weight, dtype=float)
    return float(np.max(err))


def fit_magnitude(omega, magnitude, order: int) -> ct.StateSpace:
    """Fit a stable, minimum-phase SISO system of given order to magnitude data.

    Parameters
    ----------
    omega : array_like
        Increasing, non-negative frequencies [rad/s] (at least ``order + 1`` of them).
    magnitude : array_like
        Positive magnitudes at ``omega``.
    order : int
        Desired order (0 gives the constant ``sqrt(max · min)``, the best constant in log-Chebyshev
        sense). SB10YD may return a lower order.

    Returns
    -------
    control.StateSpace
    """
    from slycot import sb10yd

    omega = np.asarray(omega, dtype=float)
    mag = np.asarray(magnitude, dtype=float)
    if np.any(mag <= 0) or not np.all(np.isfinite(mag)):
        raise ValueError("D-scale magnitudes must be positive and finite")
    if order <= 0:
        return ct.ss([], [], [], [[float(np.sqrt(mag.max() * mag.min()))]])
    if order > omega.size - 1:
        raise ValueError("fit order must be below the number of frequency points")
    n, A, B, C, D = sb10yd(0, 1, omega.size, mag, np.zeros_like(mag), omega, int(order), 0.0)
    sys = ct.ss(A, B, C, D)
    if abs(float(np.asarray(D).ravel()[0])) < 1e-12 * mag.max():
        raise ValueError("D-scale fit is strictly proper (not invertible)")
    return sys


def fit_dscale(omega, magnitude, *, max_order: int = 5, tol: float = 0.05, weight=None) -> DScaleFit:
    """Fit a D scale with automatic order selection.

    The smallest order in ``0 … max_order`` whose weighted log-magnitude error (see
    :func:`log_fit_error`) is at most ``tol`` is chosen; if none is, the order with the smallest
    error. Fits that come back unstable, non-minimum-phase or strictly proper are skipped.

    Parameters
    ----------
    omega : array_like
        Frequencies [rad/s] (increasing).
    magnitude : array_like
        Pointwise optimal D-scale magnitudes.
    max_order : int
        Highest order tried.
    tol : float
        Acceptable weighted log error (0.05 ≈ 5 %).
    weight : array_like, optional
        Importance of each frequency, e.g. ``μ(ω)/max μ``.

    Returns
    -------
    DScaleFit
    """
    omega = np.asarray(omega, dtype=float)
    mag = np.asarray(magnitude, dtype=float)
    best = None
    for order in range(0, max_order + 1):
        try:
            sys = fit_magnitude(omega, mag, order)
        except Exception:
            continue
        if sys.nstates and (np.max(sys.poles().real) >= 0 or np.max(np.real(sys.zeros()), initial=-1) >= 0):
            continue
        err = log_fit_error(sys, omega, mag, weight)
        if best is None or err < best.error - 1e-12:
            best = DScaleFit(sys, sys.nstates, err)
        if err <= tol:
            break
    if best is None:
        raise RuntimeError("no D-scale fit succeeded")
    return best
