"""D-K iteration for μ-synthesis (thesis Sec. 6.2.4, Eq. 6.14).

1. K-step: H∞ synthesis of the D-scaled plant ``diag(D_l, I) P diag(D_r⁻¹, I)``
   (:func:`~lambda_mu_controller.hinf.hinf_synthesis`, closed loop verified every iteration);
2. μ-analysis of the unscaled ``N = F_l(P, K)`` on a frequency grid (optimal pointwise D scales);
3. D-step: each block's pointwise D magnitude is fitted by a stable, minimum-phase, biproper
   rational function of automatically chosen order (:func:`~lambda_mu_controller.dscale_fit.fit_dscale`);
   back to 1.

Stops after ``max_iter`` iterations, or when the peak μ has improved by less than ``rtol``
(relative) over two iterations; the best iterate (lowest peak μ upper bound) is returned.

D scales are scalar per block (``d_i I``). For repeated scalar blocks this is the scaling of a
full block of the same size (conservative, while the reported μ uses the true structure); real
blocks are treated as complex in the D-step (D-K, not mixed DGK iteration).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import control as ct
import numpy as np

from .dscale_fit import fit_dscale
from .hinf import closed_loop, hinf_synthesis, is_stable
from .mu import Block, block_structure, mu_frequency

__all__ = ["DKIteration", "DKResult", "dk_iteration", "scaled_plant"]


@dataclass
class DKIteration:
    """Record of one D-K iteration.

    Attributes
    ----------
    index : int
        1-based iteration number.
    gamma : float
        Achieved H∞ norm of the D-scaled closed loop.
    mu_peak : float
        Peak μ upper bound of the unscaled closed loop.
    d_orders : list of int
        Orders of the D scales used in this K-step (all 0 in the first iteration).
    k_order : int
        Controller order.
    time_s : float
        Wall time of the iteration [s].
    K : control.StateSpace
        Controller.
    mu : MuResult
        μ analysis of this iterate.
    """

    index: int
    gamma: float
    mu_peak: float
    d_orders: list
    k_order: int
    time_s: float
    K: ct.StateSpace
    mu: object


@dataclass
class DKResult:
    """Result of :func:`dk_iteration`.

    Attributes
    ----------
    K : control.StateSpace
        Best controller (lowest peak μ).
    mu_peak : float
        Its peak μ upper bound.
    gamma : float
        Its scaled H∞ norm.
    best : int
        Index (0-based) of the best iterate in ``iterations``.
    iterations : list of DKIteration
    d_scales : list of control.StateSpace
        D scales (per block) with which the best controller was synthesised.
    stop_reason : str
    """

    K: ct.StateSpace
    mu_peak: float
    gamma: float
    best: int
    iterations: list = field(default_factory=list)
    d_scales: list = field(default_factory=list)
    stop_reason: str = ""

    @property
    def mu(self):
        """μ analysis (MuResult) of the best iterate."""
        return self.iterations[self.best].mu


def _gain(D) -> ct.StateSpace:
    D = np.atleast_2d(np.asarray(D, dtype=float))
    return ct.ss(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D)


def _ss_inv(s):
    s = ct.ss(s)
    Di = np.linalg.inv(s.D)
    if s.nstates == 0:
        return _gain(Di)
    return ct.ss(s.A - s.B @ Di @ s.C, s.B @ Di, -Di @ s.C, Di)


def _diag(systems):
    out = systems[0]
    for s in systems[1:]:
        out = ct.append(out, s)
    return out


def scaled_plant(P, structure, d_scales, nmeas: int, ncon: int) -> ct.StateSpace:
    """D-scaled generalized plant ``diag(D_l, I_nmeas) P diag(D_r⁻¹, I_ncon)``.

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant, inputs ``[w, u]``, outputs ``[z, y]`` with ``(z, w)`` matching the
        block structure.
    structure : sequence
        Block structure of ``N = F_l(P, K)``.
    d_scales : sequence of control.LTI or float
        One SISO, stable, minimum-phase, biproper scale per block.
    nmeas, ncon : int
        Measurements and control inputs.

    Returns
    -------
    control.StateSpace
    """
    blocks = block_structure(structure)
    left, right = [], []
    for b, d in zip(blocks, d_scales, strict=True):
        d = ct.ss(d) if not np.isscalar(d) else _gain(d)
        di = _ss_inv(d)
        left += [d] * b.cols
        right += [di] * b.rows
    left.append(_gain(np.eye(nmeas)))
    right.append(_gain(np.eye(ncon)))
    Dl = _diag(left)
    Dr = _diag(right)
    return ct.ss(Dl * ct.ss(P) * Dr)


def _print_progress(it: DKIteration):
    print(
        f"D-K {it.index:2d}: gamma={it.gamma:9.4f}  mu_peak={it.mu_peak:8.4f}  "
        f"D orders={it.d_orders}  K order={it.k_order:3d}  time={it.time_s:6.2f} s",
        flush=True,
    )


def dk_iteration(
    P,
    nmeas: int,
    ncon: int,
    structure,
    omega,
    *,
    max_iter: int = 10,
    rtol: float = 0.01,
    max_d_order: int = 5,
    fit_tol: float = 0.05,
    refine: bool = True,
    progress=_print_progress,
    hinf_kw=None,
) -> DKResult:
    """μ-synthesis by D-K iteration.

    Parameters
    ----------
    P : control.StateSpace
        Continuous generalized plant, inputs ``[w, u]``, outputs ``[z, y]``; ``z``/``w`` are the
        inputs/outputs of the (augmented) block structure.
    nmeas, ncon : int
        Measurements and control inputs.
    structure : sequence
        Block structure of ``N = F_l(P, K)`` (uncertainty blocks plus the full performance block).
    omega : array_like
        Frequency grid [rad/s] of the μ analysis and D fits.
    max_iter : int
        Maximum number of iterations.
    rtol : float
        Stop when the best peak μ improved by less than ``rtol`` (relative) over two iterations.
    max_d_order : int
        Maximum order of each D-scale fit.
    fit_tol : float
        Weighted log-magnitude tolerance of the D fits (weights ``μ(ω)/max μ``).
    refine : bool
        Refine the grid around the μ peak in every analysis.
    progress : callable or None
        Called with each :class:`DKIteration` (default prints γ, peak μ, D orders, controller
        order and time).
    hinf_kw : dict, optional
        Options of :func:`~lambda_mu_controller.hinf.hinf_synthesis`.

    Returns
    -------
    DKResult
    """
    blocks = block_structure(structure)
    dstruct = tuple(Block(b.rows, b.cols, "full") for b in blocks)
    same = dstruct == blocks
    omega = np.sort(np.asarray(omega, dtype=float))
    P = ct.ss(P)
    hinf_kw = dict(hinf_kw or {})
    d_scales = [_gain(1.0) for _ in blocks]
    iterations: list[DKIteration] = []
    best = 0
    stop_reason = "max_iter"
    used_scales = [list(d_scales)]
    for k in range(1, max_iter + 1):
        t0 = time.perf_counter()
        Ps = scaled_plant(P, blocks, d_scales, nmeas, ncon)
        try:
            hres = hinf_synthesis(Ps, nmeas, ncon, **hinf_kw)
        except Exception as exc:
            if not iterations:
                raise
            stop_reason = f"K-step failed: {exc}"
            break
        K = hres.K
        N = closed_loop(P, K, nmeas, ncon)
        if not is_stable(N):
            stop_reason = "unscaled closed loop not stable"
            if not iterations:
                raise RuntimeError(stop_reason)
            break
        mres = mu_frequency(N, dstruct, omega, lower=False, refine=refine)
        mu_peak = mres.peak_upper
        if not same:
            mtrue = mu_frequency(N, blocks, mres.omega, lower=False, refine=False)
            mu_peak = mtrue.peak_upper
            mres_report = mtrue
        else:
            mres_report = mres
        it = DKIteration(k, hres.gamma, mu_peak, [d.nstates for d in d_scales], K.nstates, 0.0, K, mres_report)
        iterations.append(it)
        if mu_peak < iterations[best].mu_peak:
            best = len(iterations) - 1
        # D-step: pointwise scales normalised to the last block, fitted per block
        om = mres.omega
        dmat = np.array([[float(np.real(dk)) for dk in dlist] for dlist in mres.d])  # (nw, nblocks)
        dmat = dmat / dmat[:, -1:]
        weight = mres.upper / max(mres.peak_upper, 1e-300)
        new_scales = []
        try:
            for j in range(len(blocks) - 1):
                fit = fit_dscale(om, dmat[:, j], max_order=max_d_order, tol=fit_tol, weight=weight)
                new_scales.append(fit.sys)
        except Exception as exc:
            it.time_s = time.perf_counter() - t0
            if progress:
                progress(it)
            stop_reason = f"D fit failed: {exc}"
            break
        new_scales.append(_gain(1.0))
        d_scales = new_scales
        used_scales.append(list(d_scales))
        it.time_s = time.perf_counter() - t0
        if progress:
            progress(it)
        if k >= 3:
            ref = min(x.mu_peak for x in iterations[:-2])
            if iterations[best].mu_peak > ref * (1.0 - rtol):
                stop_reason = f"peak μ improved by less than {rtol:.1%} over two iterations"
                break
    b = iterations[best]
    return DKResult(b.K, b.mu_peak, b.gamma, best, iterations, used_scales[best], stop_reason)
