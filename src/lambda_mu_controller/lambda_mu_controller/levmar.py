"""Deterministic Levenberg–Marquardt: MINPACK ``lmder``'s algorithm in NumPy/LAPACK.

SciPy's ``least_squares(method="lm")`` and ``leastsq`` call MINPACK ``lmder``, which in SciPy
1.17 returns different solutions for identical inputs depending on the process's heap state
(``bench/minpack_heap_state.py``; scipy/scipy#15178).  The D-K iteration's D-scale fits
(:mod:`.dscale_fit`) must give the same numbers for the same inputs, so this module carries the
same algorithm (Moré, "The Levenberg–Marquardt algorithm: implementation and theory", 1978;
MINPACK ``lmder``/``lmpar``/``qrsolv``, ``mode = 1``), each step a LAPACK/BLAS call or a
whole-array NumPy operation on arrays it has just computed, in a fixed order:

* scaling ``D``: the Jacobian's column norms, never decreasing (MINPACK ``mode = 1``); the trust
  region is ``‖D p‖ ≤ Δ``, ``Δ₀ = factor · ‖D x₀‖``, updated by ``lmder``'s rules (actual over
  predicted reduction against 0.25 and 0.75, the same contraction and expansion factors);
* the damping λ by ``lmpar``'s safeguarded Newton iteration on ``‖D p(λ)‖ = Δ`` (at most 10
  steps, 10 % tolerance); the damped least-squares problem by one Householder QR (LAPACK
  ``dgeqrf``) of ``[R qtf; √λ I 0]`` where MINPACK uses Givens rotations (same solution);
* ``lmder``'s stopping tests (``ftol``, ``xtol``, ``gtol``, ``max_nfev``, the machine-precision ones).

Two deliberate differences, both about round-off deciding a step:

* the QR with column pivoting (LAPACK ``dgeqp3``) is of the scaled Jacobian ``J D⁻¹`` and is
  truncated to its numerical rank (pivots ``≤ rtol · |R₀₀|``, :data:`RANK_RTOL`).  MINPACK keeps a
  pivot of ``1e-16`` as if it were information: at a cancelling pole–zero pair (the D-scale fits'
  odd-order start, where two columns are exact negatives) the step along the cancelling direction
  then has a length and sign set by round-off;
* the Gauss–Newton step of a rank-deficient Jacobian is the least-norm one, not MINPACK's basic
  solution: the basic solution moves whichever of two equivalent parameters the pivoting put
  first, and a tie in the column norms is broken by round-off.

Identical inputs give bitwise identical results (for one BLAS kernel and thread count, as every
LAPACK call does).  Inputs that differ by round-off give results that differ by about the
convergence tolerance where the problem has a unique local minimum nearby; SciPy's lm moved a
third of the D-K iterations' fits by more than that, some into another local minimum
(``bench/bench_dscale_fit.py --round-off``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.linalg.blas
import scipy.linalg.lapack

__all__ = ["RANK_RTOL", "LMResult", "levenberg_marquardt"]

#: pivots of the scaled Jacobian's QR below this (relative to the first) are taken as zero
RANK_RTOL = 1e-10

_EPS = float(np.finfo(float).eps)
_TINY = float(np.finfo(float).tiny)

#: MINPACK's ``info`` codes
_MESSAGES = {
    0: "improper input parameters",
    1: "relative reduction of the sum of squares is at most ftol",
    2: "relative change of x is at most xtol",
    3: "ftol and xtol both satisfied",
    4: "cosine of the angle between f and any Jacobian column is at most gtol",
    5: "max_nfev function evaluations reached",
    6: "ftol is too small: no further reduction of the sum of squares possible",
    7: "xtol is too small: no further improvement of x possible",
    8: "gtol is too small: f is orthogonal to the Jacobian's columns to machine precision",
    -1: "f is not finite at the starting point",
    -2: "the Jacobian is not finite",
}


@dataclass
class LMResult:
    """Result of :func:`levenberg_marquardt`.

    Attributes
    ----------
    x : ndarray
        Solution.
    fun : ndarray
        Residuals at ``x``.
    cost : float
        ``0.5 · ‖fun‖²``.
    nfev, njev : int
        Function and Jacobian evaluations.
    status : int
        MINPACK's ``info`` (1–4 converged, 5 evaluation limit, 6–8 tolerances too small,
        -1 non-finite residuals at the start, -2 a non-finite Jacobian).
    message : str
        What ``status`` means.
    """

    x: np.ndarray
    fun: np.ndarray
    cost: float
    nfev: int
    njev: int
    status: int
    message: str

    @property
    def success(self) -> bool:
        """Whether a convergence test stopped the iteration (status 1–4)."""
        return 1 <= self.status <= 4


_dnrm2 = scipy.linalg.blas.dnrm2


def _norm(v) -> float:
    """Euclidean norm without overflow or underflow (BLAS ``dnrm2``, as MINPACK's ``enorm``)."""
    return float(_dnrm2(v))


_dtrtrs = scipy.linalg.lapack.dtrtrs
_dgeqp3 = scipy.linalg.lapack.dgeqp3
_dgeqrf = scipy.linalg.lapack.dgeqrf
_dormqr = scipy.linalg.lapack.dormqr


def _tri_solve(R, b, trans: int = 0) -> np.ndarray:
    """``R⁻¹ b`` (``trans = 0``) or ``R⁻ᵀ b`` (1) for upper triangular ``R`` (LAPACK ``dtrtrs``)."""
    x, info = _dtrtrs(R, b, lower=0, trans=trans)
    if info != 0:
        raise np.linalg.LinAlgError(f"dtrtrs: info {info}")
    return x


def _qr_truncated(A, f, rtol):
    """Factor ``A P = Q R`` with column pivoting (LAPACK ``dgeqp3``), truncated to its numerical rank.

    Returns ``(R[:r], perm, (Qᵀ f)[:r])`` with ``r`` the number of leading pivots
    ``|R_jj| > rtol · |R_00|``.  The rows beyond ``r`` carry only round-off (a direction in which
    ``A`` is singular, such as the two parameters of a cancelling pole–zero pair); a step that used
    them would point where round-off says.
    """
    n = A.shape[1]
    qr, jpvt, tau, _, info = _dgeqp3(A)
    if info != 0:
        raise np.linalg.LinAlgError(f"dgeqp3: info {info}")
    qtf, _, info = _dormqr("L", "T", qr, tau, f.reshape(-1, 1), max(1, f.size))
    if info != 0:
        raise np.linalg.LinAlgError(f"dormqr: info {info}")
    d = np.abs(np.diag(qr[:n, :n]))
    small = d <= rtol * d[0]  # pivoting makes |R_jj| non-increasing: the rank is the leading run
    r = int(np.argmax(small)) if np.any(small) else n
    return np.triu(qr[:r, :n]), jpvt - 1, qtf[:r, 0]


def _min_norm_solve(R, qtf):
    """Solve ``R z = qtf`` for the least-norm ``z`` (``R`` r × n upper trapezoidal, rank r).

    For ``r < n`` through the QR factorisation of ``Rᵀ``: unlike the basic solution (the trailing
    unknowns set to zero), it does not depend on which of two equivalent columns (a cancelling
    pole–zero pair) the pivoting put last.
    """
    r, n = R.shape
    if r == n:
        return _tri_solve(R, qtf)
    z = np.zeros(n)
    if r == 0:
        return z
    qr, tau, _, info = _dgeqrf(np.ascontiguousarray(R.T))
    if info != 0:
        raise np.linalg.LinAlgError(f"dgeqrf: info {info}")
    z[:r] = _tri_solve(qr[:r, :r], qtf, 1)  # dtrtrs reads the upper triangle only
    out, _, info = _dormqr("L", "N", qr, tau, z.reshape(-1, 1), max(1, n))
    if info != 0:
        raise np.linalg.LinAlgError(f"dormqr: info {info}")
    return out[:, 0]


def _damped_solve(R, sqrt_par, qtf):
    """Solve ``min_z ‖R z − qtf‖² + λ‖z‖²``; return ``z`` and the triangular factor of ``[R; √λ I]``.

    ``R`` is r × n upper trapezoidal, ``S`` n × n with the factor in its upper triangle (for
    :func:`_tri_solve` only: below the diagonal are the Householder vectors).

    One Householder QR (LAPACK ``dgeqrf``) of ``[R qtf; √λ I 0]``: its last column becomes the
    transformed right-hand side.
    """
    r, n = R.shape
    M = np.zeros((r + n, n + 1))
    M[:r, :n] = R
    M[:r, n] = qtf
    M[np.arange(r, r + n), np.arange(n)] = sqrt_par
    qr, _, _, info = _dgeqrf(M)
    if info != 0:
        raise np.linalg.LinAlgError(f"dgeqrf: info {info}")
    S = qr[:n, :n]  # upper triangle: dtrtrs reads nothing below the diagonal
    return _tri_solve(S, qr[:n, n].copy()), S


def _lmpar(R, qtf, delta, par):
    """MINPACK ``lmpar`` in scaled, permuted coordinates: the damping λ and the step ``z``.

    ``z`` minimises ``‖R z − qtf‖² + λ‖z‖²`` with ``‖z‖ ≈ Δ`` (within 10 %), or is the
    Gauss–Newton (least-norm) step, ``λ = 0``, if that is shorter than ``1.1 Δ``.

    ``R`` is the rank-truncated factor (r × n) of the scaled Jacobian ``J D⁻¹ P``; the step of
    the unscaled problem is ``−D⁻¹ P z``.  Returns ``(λ, z)``.
    """
    r, n = R.shape
    z = _min_norm_solve(R, qtf)
    znorm = _norm(z)
    fp = znorm - delta
    if fp <= 0.1 * delta:
        return 0.0, z
    # lower bound of λ (Newton step of φ(λ) = ‖z(λ)‖ − Δ from λ = 0) when of full rank
    parl = 0.0
    if r == n:
        t = _norm(_tri_solve(R, z / znorm, 1))
        if 0.0 < t < np.inf:
            parl = ((fp / delta) / t) / t
    # upper bound: ‖Rᵀ qtf‖ / Δ (the scaled gradient's norm over Δ)
    gnorm = _norm(R.T @ qtf)
    paru = gnorm / delta
    if paru == 0.0:
        paru = _TINY / min(delta, 0.1)
    par = min(max(par, parl), paru)
    if par == 0.0:
        par = gnorm / znorm
    for it in range(1, 11):
        if par == 0.0:
            par = max(_TINY, 0.001 * paru)
        z, S = _damped_solve(R, np.sqrt(par), qtf)
        znorm = _norm(z)
        prev, fp = fp, znorm - delta
        if abs(fp) <= 0.1 * delta or (parl == 0.0 and fp <= prev and prev < 0.0) or it == 10:
            break
        # Newton correction of λ
        t = _norm(_tri_solve(S, z / znorm, 1))
        if not 0.0 < t < np.inf:
            break
        parc = ((fp / delta) / t) / t
        if fp > 0.0:
            parl = max(parl, par)
        elif fp < 0.0:
            paru = min(paru, par)
        par = max(parl, par + parc)
    return par, z


def levenberg_marquardt(
    fun, jac, x0, *, ftol=1e-8, xtol=1e-8, gtol=1e-8, max_nfev=None, factor=100.0, rtol=None
) -> LMResult:
    """Minimise ``0.5 · ‖fun(x)‖²`` by MINPACK's Levenberg–Marquardt (``lmder``, ``mode = 1``).

    Parameters
    ----------
    fun : callable
        ``fun(x) -> ndarray (m,)``, residuals (``m ≥ n``).
    jac : callable
        ``jac(x) -> ndarray (m, n)``, their Jacobian.
    x0 : array_like
        Start (n,).
    ftol, xtol, gtol : float
        ``lmder``'s tolerances (as :func:`scipy.optimize.least_squares`): relative reduction of
        the sum of squares, relative size of the trust region, cosine between ``fun`` and the
        Jacobian's columns.
    max_nfev : int, optional
        Function evaluations allowed (default ``100 · (n + 1)``).
    factor : float
        Initial trust radius ``factor · ‖D x₀‖`` (MINPACK's default 100).
    rtol : float, optional
        Numerical rank of the scaled Jacobian: pivots ``|R_jj| ≤ rtol · |R_00|`` are zero (default :data:`RANK_RTOL`).

    Returns
    -------
    LMResult
        The best point found (``lmder`` only ever moves to points that lower the sum of squares).

    Notes
    -----
    Deterministic: no state but the arguments, and only LAPACK/BLAS calls whose result depends on
    their inputs alone, so identical inputs give bitwise identical results.
    """
    rtol = RANK_RTOL if rtol is None else float(rtol)
    x = np.array(x0, dtype=float, copy=True).reshape(-1)
    n = x.size
    if max_nfev is None:
        max_nfev = 100 * (n + 1)
    f = np.asarray(fun(x), dtype=float).reshape(-1)
    nfev, njev = 1, 0
    fnorm = _norm(f)
    if n == 0 or f.size < n or ftol < 0 or xtol < 0 or gtol < 0 or factor <= 0:
        return LMResult(x, f, 0.5 * fnorm**2, nfev, njev, 0, _MESSAGES[0])
    if not np.isfinite(fnorm):
        return LMResult(x, f, float("inf"), nfev, njev, -1, _MESSAGES[-1])
    par = 0.0
    first = True
    diag = np.zeros(n)
    delta = xnorm = 0.0
    info = 0
    while info == 0:
        J = np.asarray(jac(x), dtype=float).reshape(f.size, n)
        njev += 1
        if not np.all(np.isfinite(J)):
            info = -2
            break
        acnorm = np.sqrt(np.sum(J * J, axis=0))
        if first:
            diag = np.where(acnorm == 0.0, 1.0, acnorm)
            xnorm = _norm(diag * x)
            delta = factor * xnorm if xnorm != 0.0 else factor
        # scaled gradient test (the cosine between f and the Jacobian's columns)
        g = J.T @ f
        live = acnorm != 0.0
        gnorm = float(np.max(np.abs(g[live] / (acnorm[live] * fnorm)), initial=0.0)) if fnorm != 0.0 else 0.0
        if gnorm <= gtol:
            info = 4
            break
        diag = np.maximum(diag, acnorm)
        # the trust region is ‖D p‖ ≤ Δ: work with the scaled Jacobian J D⁻¹ (pivoted, rank-truncated)
        R, perm, qtf = _qr_truncated(J / diag, f, rtol)
        while True:
            par, z = _lmpar(R, qtf, delta, par)
            u = np.empty(n)
            u[perm] = -z
            p = u / diag
            xt = x + p
            pnorm = _norm(z)
            if first:
                delta = min(delta, pnorm)
            ft = np.asarray(fun(xt), dtype=float).reshape(-1)
            nfev += 1
            fnorm1 = _norm(ft)
            if not np.isfinite(fnorm1):
                fnorm1 = float("inf")
            actred = 1.0 - (fnorm1 / fnorm) ** 2 if 0.1 * fnorm1 < fnorm else -1.0
            t1 = _norm(R @ z) / fnorm
            t2 = np.sqrt(par) * pnorm / fnorm
            prered = t1 * t1 + t2 * t2 / 0.5
            dirder = -(t1 * t1 + t2 * t2)
            ratio = actred / prered if prered != 0.0 else 0.0
            if ratio <= 0.25:
                t = 0.5 if actred >= 0.0 else 0.5 * dirder / (dirder + 0.5 * actred)
                if 0.1 * fnorm1 >= fnorm or t < 0.1:
                    t = 0.1
                delta = t * min(delta, pnorm / 0.1)
                par = par / t
            elif par == 0.0 or ratio >= 0.75:
                delta = pnorm / 0.5
                par = 0.5 * par
            if ratio >= 1e-4:  # successful step
                x, f, fnorm = xt, ft, fnorm1
                xnorm = _norm(diag * x)
                first = False
            if abs(actred) <= ftol and prered <= ftol and 0.5 * ratio <= 1.0:
                info = 1
            if delta <= xtol * xnorm:
                info = 3 if info == 1 else 2
            if info:
                break
            if nfev >= max_nfev:
                info = 5
            elif abs(actred) <= _EPS and prered <= _EPS and 0.5 * ratio <= 1.0:
                info = 6
            elif delta <= _EPS * xnorm:
                info = 7
            elif gnorm <= _EPS:
                info = 8
            if info or ratio >= 1e-4:
                break
    return LMResult(x, f, 0.5 * fnorm**2, nfev, njev, info, _MESSAGES[info])
