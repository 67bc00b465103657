"""Controller post-processing: order reduction and discretisation, each with a μ re-check.

Reduction: balanced truncation (python-control ``balred``, SLICOT AB09NDs with DC matching by
default, stable/unstable split for unstable controllers); the lowest order whose closed loop is
stable and whose peak robust-performance μ stays within ``mu_tol`` of the full-order controller's
is kept.

Discretisation: Tustin at the controller node's period, with and without pre-warping at the μ
peak frequency; the variant whose sampled loop has the lower peak μ is kept. The sampled loop is
the zero-order-hold discretisation of the generalized plant closed with the discrete controller
(the exogenous and uncertainty channels are held as well, which is the usual discretised-plant
approximation of the sampled-data loop), analysed up to the Nyquist frequency.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from .hinf import closed_loop, is_stable
from .mu import mu_frequency

__all__ = [
    "ReductionResult",
    "SampledResult",
    "discretize_controller",
    "reduce_controller",
    "sampled_loop_check",
]


@dataclass
class ReductionResult:
    """Result of :func:`reduce_controller`.

    Attributes
    ----------
    K : control.StateSpace
        Reduced controller.
    order : int
        Its order.
    mu_peak : float
        Peak RP μ (upper bound) with the reduced controller.
    mu_peak_full : float
        Peak RP μ with the full controller.
    tried : list of tuple
        ``(order, μ peak or inf)`` of every candidate.
    """

    K: ct.StateSpace
    order: int
    mu_peak: float
    mu_peak_full: float
    tried: list


def _peak(P, K, nmeas, ncon, structure, omega):
    N = closed_loop(P, K, nmeas, ncon)
    if not is_stable(N):
        return np.inf
    return mu_frequency(N, structure, omega, lower=False, refine=True).peak_upper


def reduce_controller(
    P, K, nmeas: int, ncon: int, structure, omega, *, mu_tol: float = 0.02, method: str = "matchdc"
) -> ReductionResult:
    """Lowest-order balanced truncation of ``K`` that keeps the robust-performance μ.

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant (continuous).
    K : control.StateSpace
        Full-order controller.
    nmeas, ncon : int
        Measurements and control inputs.
    structure : sequence
        RP block structure of ``F_l(P, K)``.
    omega : array_like
        Frequency grid [rad/s].
    mu_tol : float
        Accepted relative increase of the peak μ.
    method : {'matchdc', 'truncate'}
        ``balred`` method.

    Returns
    -------
    ReductionResult
    """
    K = ct.minreal(ct.ss(K), verbose=False)
    full = _peak(P, K, nmeas, ncon, structure, omega)
    tried = []
    for order in range(1, K.nstates):
        try:
            Kr = ct.balred(K, order, method=method)
        except Exception:
            tried.append((order, np.inf))
            continue
        pk = _peak(P, Kr, nmeas, ncon, structure, omega)
        tried.append((order, pk))
        if pk <= full * (1.0 + mu_tol):
            return ReductionResult(ct.ss(Kr), Kr.nstates, pk, full, tried)
    return ReductionResult(K, K.nstates, full, full, tried)


def discretize_controller(K, dt: float, *, prewarp_frequency: float | None = None) -> ct.StateSpace:
    """Tustin discretisation of a controller, optionally pre-warped.

    Parameters
    ----------
    K : control.StateSpace
        Continuous controller.
    dt : float
        Sample time [s].
    prewarp_frequency : float, optional
        Frequency [rad/s] matched exactly (must be below the Nyquist frequency).

    Returns
    -------
    control.StateSpace
    """
    if prewarp_frequency is not None and not (0 < prewarp_frequency < np.pi / dt):
        raise ValueError("pre-warp frequency must lie between 0 and the Nyquist frequency")
    return ct.ss(ct.sample_system(ct.ss(K), dt, method="tustin", prewarp_frequency=prewarp_frequency))


@dataclass
class SampledResult:
    """Result of :func:`sampled_loop_check`.

    Attributes
    ----------
    K_d : control.StateSpace
        Discrete controller chosen.
    prewarp_frequency : float or None
        Pre-warp frequency used [rad/s].
    stable : bool
        Sampled loop stable.
    mu_peak : float
        Peak RP μ of the sampled loop (upper bound, up to the Nyquist frequency).
    mu_peak_continuous : float
        Peak RP μ of the continuous loop.
    ok : bool
        Stable and ``mu_peak ≤ (1 + tol) · mu_peak_continuous``.
    """

    K_d: ct.StateSpace
    prewarp_frequency: float | None
    stable: bool
    mu_peak: float
    mu_peak_continuous: float
    ok: bool


def sampled_loop_check(P, K, nmeas: int, ncon: int, structure, omega, dt: float, *, tol: float = 0.05) -> SampledResult:
    """Discretise ``K`` (Tustin, with/without pre-warping) and check the sampled loop's μ.

    Parameters
    ----------
    P : control.StateSpace
        Continuous generalized plant.
    K : control.StateSpace
        Continuous controller.
    nmeas, ncon : int
        Measurements and control inputs.
    structure : sequence
        RP block structure.
    omega : array_like
        Frequency grid [rad/s] (points above the Nyquist frequency are dropped).
    dt : float
        Sample time [s].
    tol : float
        Accepted relative increase of the peak μ.

    Returns
    -------
    SampledResult
    """
    omega = np.asarray(omega, dtype=float)
    cont = mu_frequency(closed_loop(P, K, nmeas, ncon), structure, omega, lower=False)
    nyq = np.pi / dt
    om_d = omega[omega < 0.95 * nyq]
    Pd = ct.ss(ct.sample_system(ct.ss(P), dt, method="zoh"))
    candidates = [None]
    if 0 < cont.omega_peak < 0.5 * nyq:
        candidates.append(cont.omega_peak)
    best = None
    for wp in candidates:
        Kd = discretize_controller(K, dt, prewarp_frequency=wp)
        Nd = closed_loop(Pd, Kd, nmeas, ncon)
        stable = is_stable(Nd)
        pk = mu_frequency(Nd, structure, om_d, lower=False).peak_upper if stable else np.inf
        res = SampledResult(Kd, wp, stable, pk, cont.peak_upper, bool(stable and pk <= cont.peak_upper * (1 + tol)))
        if best is None or pk < best.mu_peak:
            best = res
    return best
