"""Rational, stable, minimum-phase fits of D-scale magnitudes (D-step of the D-K iteration).

A D scale is known only in magnitude (the μ upper bound depends on ``|d(jω)|`` alone), so the
magnitude is fitted. Two fitters:

* :func:`fit_log_magnitude` (default): weighted least squares on ``ln|d(jω)|`` over a product of
  second-order (and one first-order) sections ``(s² + a₁s + a₀)/(s² + b₁s + b₀)`` with all
  coefficients ``exp(θ)`` > 0, so every fit is stable, minimum phase and biproper by
  construction; Levenberg–Marquardt (:mod:`.levmar`, deterministic) with the analytic Jacobian,
  started from log-spaced corners and from the fit one order lower.
* :func:`fit_magnitude`: SLICOT ``SB10YD`` (slycot), poles and zeros constrained to the open left
  half-plane (``flag = 1``).

:func:`fit_dscale` chooses the order automatically: the smallest whose weighted log-magnitude
error is within a tolerance, else the best available (reported). The D-K iteration additionally
judges fits by the μ bound they give (:mod:`.dkiteration`).
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.optimize

from .decisions import earliest_within
from .levmar import levenberg_marquardt

__all__ = [
    "DScaleFit",
    "dscale_fits",
    "fit_dscale",
    "fit_log_magnitude",
    "fit_magnitude",
    "log_fit_error",
    "logmag",
    "logmag_jacobian",
    "raise_order",
    "theta_bounds",
    "theta_to_mats",
    "theta_to_ss",
]


#: a later start of the log-magnitude fit must lower the cost by more than this (relative) to be
#: preferred (costs move by ~1e-10 relative under round-off of the data)
START_MARGIN = 1e-6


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
    theta : ndarray or None
        Section parameters (:func:`logmag`) for fits by :func:`fit_log_magnitude`.
    """

    sys: ct.StateSpace
    order: int
    error: float
    theta: np.ndarray | None = None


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


# ----------------------------------------------------------------------------------------------
# section parametrisation
# ----------------------------------------------------------------------------------------------


def _n_params(order: int) -> int:
    return 1 + 4 * (order // 2) + 2 * (order % 2)


def logmag(theta, omega, order: int) -> np.ndarray:
    """``ln|d(jω)|`` of the section model of ``order``.

    ``d(s) = e^{θ₀} Π_i (s² + e^{θ} s + e^{θ}) / (s² + e^{θ} s + e^{θ}) · (s + e^{θ}) / (s + e^{θ})``
    with ``order // 2`` second-order sections (parameters ``a₀, a₁, b₀, b₁``) and, for odd
    orders, one first-order section (``a, b``).

    Parameters
    ----------
    theta : array_like
        ``1 + 4·(order // 2) + 2·(order % 2)`` parameters (logarithms of the coefficients).
    omega : array_like
        Frequencies [rad/s].
    order : int
        Model order.

    Returns
    -------
    ndarray
    """
    theta = np.asarray(theta, dtype=float)
    w = np.asarray(omega, dtype=float)
    w2 = w * w
    out = np.full(w.shape, theta[0])
    k = 1
    for _ in range(order // 2):
        a0, a1, b0, b1 = np.exp(theta[k : k + 4])
        out += 0.5 * np.log((a0 - w2) ** 2 + (a1 * w) ** 2) - 0.5 * np.log((b0 - w2) ** 2 + (b1 * w) ** 2)
        k += 4
    if order % 2:
        a, b = np.exp(theta[k : k + 2])
        out += 0.5 * np.log(a * a + w2) - 0.5 * np.log(b * b + w2)
    return out


def logmag_jacobian(theta, omega, order: int) -> np.ndarray:
    """Jacobian ``∂ ln|d(jω)| / ∂θ`` of :func:`logmag`, shape ``(len(omega), len(theta))``."""
    theta = np.asarray(theta, dtype=float)
    w = np.asarray(omega, dtype=float)
    w2 = w * w
    J = np.zeros((w.size, theta.size))
    J[:, 0] = 1.0
    k = 1
    for _ in range(order // 2):
        a0, a1, b0, b1 = np.exp(theta[k : k + 4])
        qa = (a0 - w2) ** 2 + (a1 * w) ** 2
        qb = (b0 - w2) ** 2 + (b1 * w) ** 2
        J[:, k] = a0 * (a0 - w2) / qa
        J[:, k + 1] = (a1 * w) ** 2 / qa
        J[:, k + 2] = -b0 * (b0 - w2) / qb
        J[:, k + 3] = -((b1 * w) ** 2) / qb
        k += 4
    if order % 2:
        a, b = np.exp(theta[k : k + 2])
        J[:, k] = a * a / (a * a + w2)
        J[:, k + 1] = -b * b / (b * b + w2)
    return J


def theta_to_mats(theta, order: int):
    """Return ``(A, B, C, D)`` of the section model (see :func:`logmag`): the sections in series."""
    theta = np.asarray(theta, dtype=float)
    secs = []
    k = 1
    for _ in range(order // 2):
        a0, a1, b0, b1 = np.exp(theta[k : k + 4])
        # (s² + a1 s + a0)/(s² + b1 s + b0) = 1 + ((a1 − b1) s + (a0 − b0))/(s² + b1 s + b0)
        secs.append((np.array([[0.0, 1.0], [-b0, -b1]]), np.array([[0.0], [1.0]]), np.array([[a0 - b0, a1 - b1]])))
        k += 4
    if order % 2:
        a, b = np.exp(theta[k : k + 2])
        secs.append((np.array([[-b]]), np.array([[1.0]]), np.array([[a - b]])))
    n = sum(s[0].shape[0] for s in secs)
    A = np.zeros((n, n))
    B = np.zeros((n, 1))
    C = np.zeros((1, n))
    # series u → sec_1 → sec_2 → … with unit feedthroughs: the input of a section is the output of
    # the ones before it, u + Σ C_i x_i; the gain e^{θ₀} at the output
    o = 0
    for As, Bs, Cs in secs:
        m = As.shape[0]
        A[o : o + m, o : o + m] = As
        B[o : o + m] = Bs
        A[o : o + m, :o] = Bs @ C[:, :o]
        C[:, o : o + m] = Cs
        o += m
    g = float(np.exp(theta[0]))
    return A, B, g * C, np.array([[g]])


def theta_to_ss(theta, order: int) -> ct.StateSpace:
    """State-space realisation of the section model (see :func:`logmag`)."""
    return ct.ss(*theta_to_mats(theta, order))


def _initial_theta(omega, order: int) -> np.ndarray:
    w = np.asarray(omega, dtype=float)
    w = w[w > 0]
    lo, hi = (np.log10(w[0]), np.log10(w[-1])) if w.size else (-3.0, 3.0)
    corners = np.logspace(lo, hi, 2 * order + 2)[1:-1]
    th = [0.0]
    j = 0
    for _ in range(order // 2):
        wz, wp = corners[j], corners[j + 1]
        th += [2 * np.log(wz), np.log(1.4 * wz), 2 * np.log(wp), np.log(1.4 * wp)]
        j += 2
    if order % 2:
        th += [np.log(corners[j]), np.log(corners[j])]
    return np.asarray(th, dtype=float)


def raise_order(theta, order: int, omega) -> np.ndarray:
    """Parameters of ``order + 1`` whose magnitude equals ``theta``'s (a cancelling pair added)."""
    theta = np.asarray(theta, dtype=float)
    wc = float(np.sqrt(np.min(omega[omega > 0]) * np.max(omega))) if np.any(omega > 0) else 1.0
    if order % 2 == 0:  # add a first-order section with a = b
        return np.r_[theta, np.log(wc), np.log(wc)]
    # odd → even: the first-order (s + a)/(s + b) becomes the quadratic (s + a)(s + c)/((s + b)(s + c))
    k = 1 + 4 * (order // 2)
    a, b = np.exp(theta[k : k + 2])
    c = wc
    return np.r_[theta[:k], np.log(a * c), np.log(a + c), np.log(b * c), np.log(b + c)]


def theta_bounds(omega, order: int, margin: float = 10.0):
    """Box of the section parameters: corner frequencies within ``[ω_min/margin, ω_max·margin]``.

    Keeps fitted poles and zeros where the data are (a D scale with a corner far outside the grid
    is unconstrained there, and the K-step sees every frequency).

    Parameters
    ----------
    omega : array_like
        Grid [rad/s].
    order : int
        Model order.
    margin : float
        Factor beyond the grid's ends.

    Returns
    -------
    lower, upper : ndarray
    """
    w = np.asarray(omega, dtype=float)
    w = w[w > 0]
    wlo = (w.min() if w.size else 1e-3) / margin
    whi = (w.max() if w.size else 1e3) * margin
    lo, hi = [-50.0], [50.0]
    for _ in range(order // 2):
        lo += [2 * np.log(wlo), np.log(0.02 * wlo), 2 * np.log(wlo), np.log(0.02 * wlo)]
        hi += [2 * np.log(whi), np.log(50.0 * whi), 2 * np.log(whi), np.log(50.0 * whi)]
    if order % 2:
        lo += [np.log(wlo), np.log(wlo)]
        hi += [np.log(whi), np.log(whi)]
    return np.asarray(lo), np.asarray(hi)


def _solve(fun, jac, t0, lo, hi, order: int) -> np.ndarray:
    """Solve one start of the log-magnitude fit.

    Levenberg–Marquardt (:func:`.levmar.levenberg_marquardt`: MINPACK's algorithm, deterministic),
    SciPy's bounded trust-region reflective method from the same start only if that leaves the box
    of :func:`theta_bounds`.  (SciPy's own ``method="lm"``, MINPACK ``lmder``, is not used: it
    returns different solutions for identical inputs depending on the heap,
    ``bench/minpack_heap_state.py``.)
    """
    with np.errstate(over="ignore", invalid="ignore"):
        res = levenberg_marquardt(fun, jac, t0, max_nfev=50 * (order + 1), xtol=1e-8)
        x = res.x
        if np.any(x < lo) or np.any(x > hi) or not np.all(np.isfinite(x)):
            x = scipy.optimize.least_squares(
                fun, t0, jac=jac, method="trf", bounds=(lo, hi), max_nfev=30 * (order + 1), xtol=1e-8
            ).x
    return x


def fit_log_magnitude(omega, magnitude, order: int, *, weight=None, theta0=None) -> DScaleFit:
    """Weighted least-squares fit of ``ln|d(jω)|`` by the section model of ``order``.

    Parameters
    ----------
    omega : array_like
        Frequencies [rad/s] (positive).
    magnitude : array_like
        Positive magnitudes at ``omega``.
    order : int
        Model order (0: the weighted geometric mean).
    weight : array_like, optional
        Non-negative weights per frequency (default 1).
    theta0 : array_like or sequence of array_like, optional
        Starting parameter vector(s) in addition to log-spaced corners.

    Returns
    -------
    DScaleFit
        ``error`` is the weighted maximum log error (:func:`log_fit_error`).
    """
    w = np.asarray(omega, dtype=float)
    y = np.log(np.asarray(magnitude, dtype=float))
    if np.any(~np.isfinite(y)):
        raise ValueError("D-scale magnitudes must be positive and finite")
    wt = np.ones_like(w) if weight is None else np.maximum(np.asarray(weight, dtype=float), 0.0)
    sw = np.sqrt(wt)
    if order == 0:
        lk = float(np.sum(wt * y) / max(np.sum(wt), 1e-300))
        th = np.array([lk])
    else:
        starts = [_initial_theta(w, order)]
        if theta0 is not None:
            arr = [np.asarray(t, float) for t in (theta0 if isinstance(theta0, list | tuple) else [theta0])]
            starts += [t for t in arr if t.size == _n_params(order)]
        lo, hi = theta_bounds(w, order)
        found = []

        def fun(t):
            return sw * (logmag(t, w, order) - y)

        def jac(t):
            return sw[:, None] * logmag_jacobian(t, w, order)

        for t0 in starts:
            t0 = np.clip(t0.copy(), lo + 1e-9, hi - 1e-9)
            t0[0] += float(np.sum(wt * (y - logmag(t0, w, order))) / max(np.sum(wt), 1e-300))
            t0[0] = float(np.clip(t0[0], lo[0] + 1e-9, hi[0] - 1e-9))
            th_c = _solve(fun, jac, t0, lo, hi, order)
            found.append((float(np.sum((sw * (logmag(th_c, w, order) - y)) ** 2)), th_c))
        # the earliest start whose cost is within START_MARGIN of the lowest: two starts often reach
        # the same magnitude (a pole-zero pair that cancels is free to sit anywhere), and a bare
        # ``cost < best`` would pick between them by round-off
        th = found[earliest_within([c for c, _ in found], START_MARGIN)[0]][1]
    err = float(np.max(np.abs(logmag(th, w, order) - y) * (wt if weight is not None else 1.0)))
    sys = theta_to_ss(th, order)
    return DScaleFit(sys, sys.nstates, err, th)


def fit_magnitude(omega, magnitude, order: int) -> ct.StateSpace:
    """Fit a stable, minimum-phase SISO system of given order to magnitude data (SLICOT SB10YD).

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


def fit_dscale(
    omega, magnitude, *, max_order: int = 5, tol: float = 0.05, weight=None, method: str = "log", theta0=None
) -> DScaleFit:
    """Fit a D scale with automatic order selection.

    The smallest order in ``0 … max_order`` whose weighted log-magnitude error (see
    :func:`log_fit_error`) is at most ``tol`` is chosen; if none is, the order with the smallest
    error (its error is in the result, so a poor fit is visible). With ``method='sb10yd'`` fits
    that come back unstable, non-minimum-phase or strictly proper are skipped.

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
    method : {'log', 'sb10yd'}
        :func:`fit_log_magnitude` or :func:`fit_magnitude`.
    theta0 : array_like, optional
        Warm start of the log fit (parameters of a previous fit of any order ≤ ``max_order``).

    Returns
    -------
    DScaleFit
    """
    fits = dscale_fits(omega, magnitude, max_order=max_order, weight=weight, method=method, theta0=theta0, tol=tol)
    best = None
    for f in fits:
        if best is None or f.error < best.error - 1e-12:
            best = f
        if f.error <= tol:
            return f
    if best is None:
        raise RuntimeError("no D-scale fit succeeded")
    return best


def dscale_fits(omega, magnitude, *, max_order=5, weight=None, method="log", theta0=None, tol=None) -> list:
    """Fits of every order ``0 … max_order`` (those that succeed), lowest order first.

    Each order's log fit also starts from the previous order's parameters with a cancelling
    pole–zero pair added, so the error does not increase with the order. With ``tol`` given,
    stops after the first fit within it.

    Parameters
    ----------
    omega, magnitude, max_order, weight, method, theta0
        As :func:`fit_dscale`.
    tol : float, optional
        Stop at the first order whose weighted error is at most ``tol``.

    Returns
    -------
    list of DScaleFit
    """
    omega = np.asarray(omega, dtype=float)
    mag = np.asarray(magnitude, dtype=float)
    out = []
    prev = None
    for order in range(0, max_order + 1):
        if method == "sb10yd":
            try:
                sys = fit_magnitude(omega, mag, order)
            except Exception:
                continue
            if sys.nstates and (np.max(sys.poles().real) >= 0 or np.max(np.real(sys.zeros()), initial=-1) >= 0):
                continue
            f = DScaleFit(sys, sys.nstates, log_fit_error(sys, omega, mag, weight))
        elif method == "log":
            starts = []
            if prev is not None and prev.theta is not None:
                starts.append(raise_order(prev.theta, order - 1, omega))
            if theta0 is not None and np.size(theta0) == _n_params(order):
                starts.append(np.asarray(theta0, float))
            f = fit_log_magnitude(omega, mag, order, weight=weight, theta0=starts or None)
        else:
            raise ValueError(f"method: value {method!r} not in ('log', 'sb10yd')")
        out.append(f)
        prev = f
        if tol is not None and f.error <= tol:
            break
    return out
