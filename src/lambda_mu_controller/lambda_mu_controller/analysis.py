"""Closed-loop robustness analyses of the NΔ structure (thesis Sec. 6.2.2, 6.5).

``N = F_l(P, K)`` has inputs ``[w_Δ, w]`` and outputs ``[z_Δ, z]``; ``n_delta = (n_zΔ, n_wΔ)``
gives the size of the uncertainty channel (``N11`` is ``n_zΔ × n_wΔ``). The uncertainty ``Δ``
closes ``w_Δ = Δ z_Δ``; the perturbed closed loop is the upper LFT
``F_u(N, Δ) = N22 + N21 Δ (I − N11 Δ)⁻¹ N12`` (Eq. 6.2).

* nominal stability and performance: poles of ``N``, ``‖N22‖∞`` (Eq. 6.4);
* robust stability: μ bounds of ``N11`` (Eq. 6.12), stability margin ``1/peak μ`` and its
  critical frequency, and a destabilising rational ``Δ(s)`` verified by closing the loop;
* robust performance: μ of ``N`` with the augmented structure ``diag(Δ, Δ_P)`` (Eq. 6.13);
* performance degradation curve (Fig. 6.12): worst-case ``‖F_u(N, Δ)‖∞`` over ``‖Δ‖∞ ≤ β`` as a
  function of β, from skewed μ;
* sensitivity of the robust-performance margin to the size of each uncertainty block.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from .hinf import is_stable
from .mu import Block, MuResult, block_structure, frequency_response, mu_frequency, mu_lower, mu_upper

__all__ = [
    "NPResult",
    "RPResult",
    "RSResult",
    "block_sensitivity",
    "close_loop_with",
    "degradation_curve",
    "destabilizing_perturbation",
    "nominal_performance",
    "nominal_stability",
    "partition",
    "realize_complex_gain",
    "robust_performance",
    "robust_stability",
    "upper_lft_response",
]


def partition(N, n_delta):
    """Split ``N`` into ``N11, N12, N21, N22`` along the uncertainty channel.

    Parameters
    ----------
    N : control.StateSpace
        Closed loop with inputs ``[w_Δ, w]``, outputs ``[z_Δ, z]``.
    n_delta : tuple of int
        ``(n_zΔ, n_wΔ)``.

    Returns
    -------
    tuple of control.StateSpace
    """
    nz, nw = n_delta
    N = ct.ss(N)
    return N[:nz, :nw], N[:nz, nw:], N[nz:, :nw], N[nz:, nw:]


def nominal_stability(N) -> bool:
    """Nominal (internal) stability of the closed loop ``N`` (Eq. 6.3).

    Parameters
    ----------
    N : control.LTI
        Closed loop.

    Returns
    -------
    bool
    """
    return is_stable(N)


@dataclass
class NPResult:
    """Nominal performance.

    Attributes
    ----------
    hinf_norm : float
        ``‖N22‖∞``.
    omega : ndarray
        Grid of ``sigma``.
    sigma : ndarray
        ``σ̄(N22(jω))`` on the grid.
    satisfied : bool
        ``‖N22‖∞ < 1`` and nominally stable.
    """

    hinf_norm: float
    omega: np.ndarray
    sigma: np.ndarray
    satisfied: bool


def nominal_performance(N, n_delta, omega) -> NPResult:
    """Nominal performance ``‖N22‖∞ < 1`` (Eq. 6.4).

    Parameters
    ----------
    N : control.StateSpace
        Closed loop.
    n_delta : tuple of int
        ``(n_zΔ, n_wΔ)``.
    omega : array_like
        Grid for the singular-value plot [rad/s].

    Returns
    -------
    NPResult
    """
    N22 = partition(N, n_delta)[3]
    omega = np.asarray(omega, dtype=float)
    resp = frequency_response(N22, omega)
    sig = np.array([np.linalg.norm(resp[:, :, k], 2) for k in range(omega.size)])
    nrm = float(ct.norm(N22, "inf")) if is_stable(N22) else float("inf")
    return NPResult(nrm, omega, sig, bool(nrm < 1.0 and nominal_stability(N)))


def realize_complex_gain(c: complex, omega_c: float) -> ct.StateSpace:
    """Stable first-order system ``±|c| (s − α)/(s + α)`` equal to ``c`` at ``jω_c``.

    Its H∞ norm is ``|c|`` (all-pass). For ``ω_c = 0`` or real ``c`` the constant ``Re c`` is
    returned.

    Parameters
    ----------
    c : complex
        Target value.
    omega_c : float
        Frequency [rad/s].

    Returns
    -------
    control.StateSpace
    """
    mag, phi = abs(c), float(np.angle(c))
    if mag == 0 or omega_c <= 0 or abs(np.sin(phi)) < 1e-12:
        return ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[float(np.real(c))]])
    sign = 1.0
    if phi < 0:
        sign, phi = -1.0, phi + np.pi
    alpha = omega_c / np.tan((np.pi - phi) / 2.0)
    # sign*mag*(s - a)/(s + a) = sign*mag*(1 - 2a/(s + a))
    return ct.ss([[-alpha]], [[1.0]], [[-2.0 * alpha * sign * mag]], [[sign * mag]])


def destabilizing_perturbation(delta, omega_c: float, structure) -> ct.StateSpace:
    """Stable rational ``Δ(s)`` in the structure with ``Δ(jω_c) = delta`` and ``‖Δ‖∞ = σ̄(delta)``.

    Full blocks are realised from their dominant rank-one part ``σ u vᴴ`` (exact for the
    lower-bound Δ of :func:`~lambda_mu_controller.mu.mu_lower`) with first-order all-pass
    entries; repeated scalar blocks as ``δ(s) I``.

    Parameters
    ----------
    delta : ndarray
        Constant structured perturbation (``n_in × n_out`` of ``M``).
    omega_c : float
        Frequency [rad/s] where ``Δ(jω_c) = delta``.
    structure : sequence
        Block structure.

    Returns
    -------
    control.StateSpace
    """
    blocks = block_structure(structure)
    parts = []
    r0 = c0 = 0
    for b in blocks:
        Di = np.asarray(delta)[r0 : r0 + b.rows, c0 : c0 + b.cols]
        if b.kind == "full":
            U, s, Vh = np.linalg.svd(Di)
            u = U[:, 0] * s[0]
            v = Vh[0]  # Di ≈ u v (row)
            col = [realize_complex_gain(x, omega_c) for x in u]
            row = [realize_complex_gain(x, omega_c) for x in v]
            cs = col[0]
            for x in col[1:]:
                cs = ct.append(cs, x)
            rs = row[0]
            for x in row[1:]:
                rs = ct.append(rs, x)
            # column vector system (rows x 1) times row vector system (1 x cols)
            colv = cs * ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((b.rows, 0)), np.ones((b.rows, 1)))
            rowv = ct.ss(np.zeros((0, 0)), np.zeros((0, b.cols)), np.zeros((1, 0)), np.ones((1, b.cols))) * rs
            parts.append(ct.ss(colv * rowv))
        else:
            th = Di[0, 0]
            if b.kind == "real":
                th = np.real(th)
            d = realize_complex_gain(th, omega_c)
            blk = d
            for _ in range(b.rows - 1):
                blk = ct.append(blk, d)
            parts.append(ct.ss(blk))
        r0 += b.rows
        c0 += b.cols
    out = parts[0]
    for p in parts[1:]:
        out = ct.append(out, p)
    return ct.ss(out)


def close_loop_with(N11, Delta) -> ct.StateSpace:
    """Loop ``N11`` with ``w_Δ = Δ z_Δ`` closed (``(I − N11 Δ)⁻¹ N11``, positive feedback).

    Parameters
    ----------
    N11 : control.LTI
        Uncertainty channel of the closed loop.
    Delta : control.LTI
        Perturbation.

    Returns
    -------
    control.StateSpace
    """
    return ct.ss(ct.feedback(ct.ss(N11), ct.ss(Delta), sign=1))


@dataclass
class RSResult:
    """Robust stability (Eq. 6.12).

    Attributes
    ----------
    mu : MuResult
        μ bounds of ``N11``.
    peak_upper, peak_lower : float
        Peaks of the bounds.
    margin : float
        Guaranteed stability margin ``1/peak_upper`` (stable for all ``‖Δ‖∞ < margin``).
    margin_upper : float
        ``1/peak_lower``: a perturbation of this size destabilises.
    omega_critical : float
        Frequency of the lower-bound peak [rad/s].
    delta : ndarray
        Worst-case constant Δ at ``omega_critical`` (``σ̄ = margin_upper``).
    delta_sys : control.StateSpace or None
        Stable rational Δ(s) with ``Δ(jω_c) = delta``.
    verified : bool
        The loop closed with ``delta_sys`` has a pole on the imaginary axis at ``±jω_c``.
    pole_distance : float
        Distance of the nearest closed-loop pole to ``jω_c``.
    satisfied : bool
        ``peak_upper < 1``.
    """

    mu: MuResult
    peak_upper: float
    peak_lower: float
    margin: float
    margin_upper: float
    omega_critical: float
    delta: np.ndarray
    delta_sys: ct.StateSpace | None
    verified: bool
    pole_distance: float
    satisfied: bool


def robust_stability(N, uncertainty, n_delta, omega, *, refine=True, verify=True) -> RSResult:
    """Robust stability analysis with μ bounds of ``N11`` and a verified destabilising Δ.

    Parameters
    ----------
    N : control.StateSpace
        Closed loop (inputs ``[w_Δ, w]``, outputs ``[z_Δ, z]``).
    uncertainty : sequence
        Structure of Δ.
    n_delta : tuple of int
        ``(n_zΔ, n_wΔ)``.
    omega : array_like
        Frequency grid [rad/s].
    refine : bool
        Refine the grid around the peak.
    verify : bool
        Build the rational destabilising Δ(s) and close the loop with it.

    Returns
    -------
    RSResult
    """
    N11 = partition(N, n_delta)[0]
    res = mu_frequency(N11, uncertainty, omega, lower=True, refine=refine)
    pu, pl = res.peak_upper, res.peak_lower
    k = int(np.nanargmax(res.lower))
    w_c = float(res.omega[k])
    delta = res.delta[k]
    dsys, ok, dist = None, False, float("nan")
    if verify and pl > 0:
        dsys = destabilizing_perturbation(delta, w_c, uncertainty)
        cl = close_loop_with(N11, dsys)
        p = cl.poles()
        dist = float(np.min(np.abs(p - 1j * w_c)))
        ok = bool(dist <= 1e-5 * max(1.0, w_c))
    return RSResult(
        res,
        pu,
        pl,
        1.0 / pu if pu > 0 else float("inf"),
        1.0 / pl if pl > 0 else float("inf"),
        w_c,
        delta,
        dsys,
        ok,
        dist,
        bool(pu < 1.0),
    )


@dataclass
class RPResult:
    """Robust performance (Eq. 6.13).

    Attributes
    ----------
    mu : MuResult
        μ bounds of ``N`` with ``diag(Δ, Δ_P)``.
    peak_upper, peak_lower : float
        Peaks of the bounds.
    margin : float
        ``1/peak_upper``: performance ``‖F_u‖∞ < 1/β`` is guaranteed for ``‖Δ‖∞ ≤ β < margin``.
    omega_peak : float
        Frequency of the upper-bound peak [rad/s].
    satisfied : bool
        ``peak_upper < 1``.
    """

    mu: MuResult
    peak_upper: float
    peak_lower: float
    margin: float
    omega_peak: float
    satisfied: bool


def robust_performance(N, uncertainty, performance, omega, *, lower=True, refine=True) -> RPResult:
    """Robust performance with the augmented full performance block.

    Parameters
    ----------
    N : control.StateSpace
        Closed loop.
    uncertainty : sequence
        Structure of Δ.
    performance : Block or tuple
        Full complex performance block ``Δ_P`` (``n_w × n_z``).
    omega : array_like
        Frequency grid [rad/s].
    lower : bool
        Compute the lower bound too.
    refine : bool
        Refine the grid around the peak.

    Returns
    -------
    RPResult
    """
    perf = performance if isinstance(performance, Block) else block_structure([performance])[0]
    structure = (*block_structure(uncertainty), perf)
    res = mu_frequency(N, structure, omega, lower=lower, refine=refine)
    pu = res.peak_upper
    return RPResult(res, pu, res.peak_lower, 1.0 / pu if pu > 0 else float("inf"), res.omega_peak, bool(pu < 1))


def upper_lft_response(resp, delta, n_delta):
    """``F_u(N, Δ)`` of a frequency response for a constant Δ.

    Parameters
    ----------
    resp : ndarray
        ``(ny, nu, nw)`` response of ``N``.
    delta : ndarray
        ``n_wΔ × n_zΔ`` constant perturbation.
    n_delta : tuple of int
        ``(n_zΔ, n_wΔ)``.

    Returns
    -------
    ndarray
        ``(ny − n_zΔ, nu − n_wΔ, nw)``.
    """
    nz, nw = n_delta
    out = []
    for k in range(resp.shape[2]):
        M = resp[:, :, k]
        N11, N12, N21, N22 = M[:nz, :nw], M[:nz, nw:], M[nz:, :nw], M[nz:, nw:]
        out.append(N22 + N21 @ delta @ np.linalg.solve(np.eye(nz) - N11 @ delta, N12))
    return np.moveaxis(np.array(out), 0, 2)


def _wc_gain_at(M, blocks_unc, nw_delta, beta, bound, lo=1e-6, hi=1e6, iters=40):
    """Worst-case gain at one frequency from skewed μ (bisection on γ)."""
    perf = Block(M.shape[1] - nw_delta, M.shape[0] - sum(b.cols for b in blocks_unc), "full")
    structure = (*blocks_unc, perf)

    def mu_of(gamma):
        S = np.concatenate([np.full(nw_delta, beta), np.full(M.shape[1] - nw_delta, 1.0 / gamma)])
        Ms = M * S[None, :]
        return mu_upper(Ms, structure).value if bound == "upper" else mu_lower(Ms, structure, restarts=3).value

    nz = sum(b.cols for b in blocks_unc)
    rs = mu_upper(M[:nz, :nw_delta] * beta, blocks_unc).value if bound == "upper" else None
    if rs is not None and rs >= 1.0:
        return np.inf
    if mu_of(hi) >= 1.0:
        return np.inf
    if mu_of(lo) < 1.0:
        return lo
    a, b = np.log(lo), np.log(hi)
    for _ in range(iters):
        m = 0.5 * (a + b)
        if mu_of(np.exp(m)) >= 1.0:
            a = m
        else:
            b = m
    return float(np.exp(b))


def degradation_curve(N, uncertainty, n_delta, omega, beta, *, bound="upper"):
    """Compute the performance degradation curve ``max ‖F_u(N, Δ)‖∞`` over ``‖Δ‖∞ ≤ β`` (Fig. 6.12).

    At each frequency the worst-case gain γ(β) solves
    ``μ(N · diag(β I_{wΔ}, I_w/γ)) = 1`` (skewed μ, bisection on γ); the curve is its maximum over
    the grid. With ``bound='upper'`` (μ upper bound) the curve bounds the worst-case gain from
    above; it is infinite from the robust stability margin on. It crosses ``γ = 1/β`` at
    ``β = 1/peak μ_RP``.

    Parameters
    ----------
    N : control.StateSpace
        Closed loop.
    uncertainty : sequence
        Structure of Δ.
    n_delta : tuple of int
        ``(n_zΔ, n_wΔ)``.
    omega : array_like
        Frequency grid [rad/s] (a coarse grid around the μ peaks suffices).
    beta : array_like
        Uncertainty magnitudes ``σ̄_Δ``.
    bound : {'upper', 'lower'}
        μ bound used.

    Returns
    -------
    beta, gain : ndarray
        ``gain[i] = max_ω γ(β_i, ω)`` (``inf`` where robust stability is lost).
    """
    blocks = block_structure(uncertainty)
    beta = np.atleast_1d(np.asarray(beta, dtype=float))
    resp = frequency_response(N, np.asarray(omega, dtype=float))
    gains = []
    for b in beta:
        g = 0.0
        for k in range(resp.shape[2]):
            g = max(g, _wc_gain_at(resp[:, :, k], blocks, n_delta[1], b, bound))
            if not np.isfinite(g):
                break
        gains.append(g)
    return beta, np.asarray(gains)


def block_sensitivity(N, uncertainty, performance, n_delta, omega, *, factor=1.25):
    """Sensitivity of the robust-performance margin to the size of each uncertainty block.

    Block ``i`` is enlarged by ``factor`` (its input columns of ``N`` scaled), the robust
    performance μ is recomputed and the relative change of the margin ``1/peak μ_RP`` reported
    (thesis Sec. 6.5.3: +25 % on Δ_G changes the margin by −1 %, on Δ_Gd by −4 %).

    Parameters
    ----------
    N : control.StateSpace
        Closed loop.
    uncertainty : sequence
        Structure of Δ.
    performance : Block
        Performance block.
    n_delta : tuple of int
        ``(n_zΔ, n_wΔ)``.
    omega : array_like
        Frequency grid [rad/s].
    factor : float
        Enlargement of each block.

    Returns
    -------
    list of dict
        Per block: ``block`` (index), ``margin`` (baseline), ``margin_scaled``, ``change``
        (relative change of the margin).
    """
    blocks = block_structure(uncertainty)
    N = ct.ss(N)
    base = robust_performance(N, blocks, performance, omega, lower=False).margin
    out = []
    r0 = 0
    for i, b in enumerate(blocks):
        S = np.ones(N.ninputs)
        S[r0 : r0 + b.rows] = factor
        Ns = N * ct.ss(np.zeros((0, 0)), np.zeros((0, N.ninputs)), np.zeros((N.ninputs, 0)), np.diag(S))
        m = robust_performance(Ns, blocks, performance, omega, lower=False).margin
        out.append({"block": i, "margin": base, "margin_scaled": m, "change": (m - base) / base})
        r0 += b.rows
    return out
