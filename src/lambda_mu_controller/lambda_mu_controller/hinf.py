"""H∞ synthesis K-step with closed-loop verification (SLICOT SB10AD via slycot).

``control.hinfsyn`` drives γ to its optimum; near the optimum the controller can be badly
conditioned or even leave the closed loop unstable while reporting γ < 1. :func:`hinf_synthesis`
therefore computes the closed-loop poles of ``F_l(P, K)`` after every synthesis and, where the
near-optimal controller is not stabilising or badly conditioned, re-synthesises at a slightly
larger γ with ``job = 4`` (controller for a given γ, no γ iteration).

Conventions: ``P`` has inputs ``[w, u]`` and outputs ``[z, y]`` with the last ``ncon`` inputs and
``nmeas`` outputs being the control input and the measurement; the controller closes the loop by
``u = K y`` (positive feedback, Skogestad's lower LFT), as in python-control.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control as ct
import numpy as np

__all__ = ["HinfError", "HinfResult", "closed_loop", "hinf_synthesis", "is_stable"]


class HinfError(RuntimeError):
    """H∞ synthesis failed (no admissible, stabilising controller found)."""


@dataclass
class HinfResult:
    """Result of :func:`hinf_synthesis`.

    Attributes
    ----------
    K : control.StateSpace
        Controller (``u = K y``).
    gamma : float
        Achieved closed-loop H∞ norm ``‖F_l(P, K)‖∞``.
    gamma_opt : float
        SB10AD's estimate of the optimal γ.
    gamma_synth : float
        γ at which the returned controller was computed.
    closed_loop : control.StateSpace
        ``F_l(P, K)``.
    rcond : ndarray
        SB10AD's reciprocal condition numbers of the returned synthesis.
    attempts : list of tuple
        ``(γ, outcome)`` of every synthesis tried.
    """

    K: ct.StateSpace
    gamma: float
    gamma_opt: float
    gamma_synth: float
    closed_loop: ct.StateSpace
    rcond: np.ndarray
    attempts: list = field(default_factory=list)


def closed_loop(P, K, nmeas: int, ncon: int) -> ct.StateSpace:
    """Lower LFT ``F_l(P, K) = P11 + P12 K (I − P22 K)⁻¹ P21``.

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant.
    K : control.StateSpace
        Controller.
    nmeas, ncon : int
        Number of measurements (controller inputs) and control inputs.

    Returns
    -------
    control.StateSpace
    """
    return ct.ss(P).lft(ct.ss(K), ny=nmeas, nu=ncon)


def is_stable(sys, margin: float = 1e-8) -> bool:
    """Whether every pole lies left of ``−margin`` (continuous) or inside ``1 − margin`` (discrete).

    Parameters
    ----------
    sys : control.LTI
        System.
    margin : float
        Stability margin.

    Returns
    -------
    bool
    """
    p = ct.ss(sys).poles()
    if p.size == 0:
        return True
    if ct.ss(sys).isdtime(strict=True):
        return bool(np.max(np.abs(p)) < 1.0 - margin)
    return bool(np.max(p.real) < -margin)


def _sb10ad(P, nmeas, ncon, gamma, job, gtol):
    from slycot import sb10ad

    n, m, np_ = P.nstates, P.ninputs, P.noutputs
    out = sb10ad(n, m, np_, ncon, nmeas, gamma, P.A, P.B, P.C, P.D, job=job, gtol=gtol)
    g, Ak, Bk, Ck, Dk = out[:5]
    return float(g), ct.ss(Ak, Bk, Ck, Dk), np.asarray(out[9])


def hinf_synthesis(
    P,
    nmeas: int,
    ncon: int,
    *,
    gamma_max: float = 1e6,
    gtol: float = 1e-4,
    backoff=(1.01, 1.02, 1.05, 1.1, 1.2, 1.5, 2.0, 4.0),
    rcond_min: float = 1e-10,
    stability_margin: float = 1e-8,
) -> HinfResult:
    """γ-optimal H∞ controller that is verified to stabilise the closed loop.

    Parameters
    ----------
    P : control.StateSpace
        Continuous-time generalized plant, inputs ``[w, u]``, outputs ``[z, y]``.
    nmeas, ncon : int
        Number of measurements and control inputs.
    gamma_max : float
        Start of SB10AD's γ search (must be admissible).
    gtol : float
        Tolerance of the γ search.
    backoff : sequence of float
        Factors on the optimal γ tried in turn with ``job = 4`` when the near-optimal controller
        does not stabilise the closed loop or is badly conditioned.
    rcond_min : float
        Smallest acceptable reciprocal condition number of SB10AD's transformations and Riccati
        equations.
    stability_margin : float
        Closed-loop poles must lie left of ``−stability_margin``.

    Returns
    -------
    HinfResult

    Raises
    ------
    HinfError
        If no stabilising controller is found.
    """
    P = ct.ss(P)
    attempts = []
    try:
        g_opt, K, rcond = _sb10ad(P, nmeas, ncon, gamma_max, 1, gtol)
    except Exception as exc:
        raise HinfError(f"SB10AD γ-iteration failed: {exc}") from exc

    def accept(K, rcond, g):
        cl = closed_loop(P, K, nmeas, ncon)
        ok_stab = is_stable(cl, stability_margin)
        ok_cond = bool(np.min(rcond) >= rcond_min) and bool(np.all(np.isfinite(K.A)))
        attempts.append((g, "ok" if ok_stab and ok_cond else ("unstable" if not ok_stab else "ill-conditioned")))
        return cl if ok_stab and ok_cond else None

    cl = accept(K, rcond, g_opt)
    g_synth = g_opt
    if cl is None:
        for f in backoff:
            g_try = g_opt * f
            try:
                _g, K, rcond = _sb10ad(P, nmeas, ncon, g_try, 4, gtol)
            except Exception:
                attempts.append((g_try, "failed"))
                continue
            cl = accept(K, rcond, g_try)
            if cl is not None:
                g_synth = g_try
                break
    if cl is None:
        raise HinfError(f"no stabilising H∞ controller found (attempts: {attempts})")
    gamma = float(ct.norm(cl, "inf"))
    return HinfResult(K, gamma, g_opt, g_synth, cl, rcond, attempts)
