"""Structured singular value μ: block structures, upper and lower bounds, frequency sweeps.

Conventions (those of MATLAB's ``mussv``): the loop is ``y = M u``, ``u = Δ y``, with ``M`` of size
``n_out × n_in`` and ``Δ = diag(Δ_1, …, Δ_m)`` of size ``n_in × n_out``. Block ``Δ_i`` is
``rows × cols``; it reads ``cols`` outputs of ``M`` and drives ``rows`` inputs of ``M``. So the sum
of the block rows is the column count of ``M`` and the sum of the block columns its row count.

μ(M) = 1 / min{σ̄(Δ) : Δ structured, det(I − MΔ) = 0} (thesis Eq. 6.7).

Upper bound
    ``min_D σ̄(D_l M D_r⁻¹)`` (Eq. 6.11) with the D (and, for real blocks, G) scales of Fan, Tits and
    Doyle computed by SLICOT ``AB13MD`` (slycot) where the structure consists of full complex blocks
    and non-repeated real scalars (non-square full blocks are padded square with zero rows or
    columns, which leaves μ unchanged). Structures with repeated scalars are handled by a direct
    minimisation over the commuting D scales (full matrices on repeated blocks) of a smoothed σ̄;
    repeated *real* scalars are then bounded as if they were complex (a valid, conservative bound).
Lower bound
    The power iteration of Packard and Doyle with restarts; its Δ is verified by an eigenvalue
    computation of ``MΔ``, so the value returned is always a true lower bound and the returned
    Δ makes ``det(I − MΔ)`` vanish with ``σ̄(Δ) = 1/μ_lower``. Real blocks are projected onto
    ±1 after the complex iteration (a heuristic: the real lower bound may be conservative or 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.optimize

__all__ = [
    "Block",
    "MuResult",
    "block_structure",
    "complex_scalar",
    "frequency_response",
    "full_block",
    "mu_bounds",
    "mu_frequency",
    "mu_lower",
    "mu_upper",
    "real_scalar",
    "structure_shape",
]

_FULL, _COMPLEX, _REAL = "full", "complex", "real"


@dataclass(frozen=True)
class Block:
    """One block ``Δ_i`` of a block-diagonal uncertainty structure.

    Parameters
    ----------
    rows, cols : int
        Size of ``Δ_i`` (rows = inputs of ``M`` it drives, cols = outputs of ``M`` it reads).
    kind : {'full', 'complex', 'real'}
        ``'full'``: full complex ``rows × cols`` matrix; ``'complex'``: repeated complex scalar
        ``δ I`` (rows == cols); ``'real'``: repeated real scalar ``δ I`` (rows == cols).
    """

    rows: int
    cols: int
    kind: str = _FULL

    def __post_init__(self):
        if self.kind not in (_FULL, _COMPLEX, _REAL):
            raise ValueError(f"block kind must be 'full', 'complex' or 'real', got {self.kind!r}")
        if int(self.rows) < 1 or int(self.cols) < 1:
            raise ValueError(f"block sizes must be positive, got {self.rows}x{self.cols}")
        if self.kind != _FULL and self.rows != self.cols:
            raise ValueError("repeated scalar blocks must be square")

    @property
    def repeated(self) -> bool:
        """True for a repeated scalar block of size > 1."""
        return self.kind != _FULL and self.rows > 1

    @property
    def scalar(self) -> bool:
        """True for a (possibly repeated) scalar block."""
        return self.kind != _FULL or (self.rows == 1 and self.cols == 1)


def full_block(rows: int, cols: int | None = None) -> Block:
    """Full complex block of ``rows × cols`` (square if ``cols`` is omitted).

    Parameters
    ----------
    rows : int
        Rows of Δ_i (inputs of M it drives).
    cols : int, optional
        Columns of Δ_i (outputs of M it reads); default ``rows``.

    Returns
    -------
    Block
    """
    return Block(int(rows), int(rows if cols is None else cols), _FULL)


def complex_scalar(n: int = 1) -> Block:
    """Repeated complex scalar block ``δ I_n``.

    Parameters
    ----------
    n : int
        Number of repetitions.

    Returns
    -------
    Block
    """
    return Block(int(n), int(n), _COMPLEX)


def real_scalar(n: int = 1) -> Block:
    """Repeated real scalar block ``δ I_n`` with real δ.

    Parameters
    ----------
    n : int
        Number of repetitions.

    Returns
    -------
    Block
    """
    return Block(int(n), int(n), _REAL)


def block_structure(spec) -> tuple[Block, ...]:
    """Normalise a block structure.

    Parameters
    ----------
    spec : sequence of Block or of (r, c) pairs
        Either :class:`Block` objects or MATLAB ``mussv``-style rows: ``[r, c]`` with ``c > 0`` a
        full ``r × c`` complex block, ``[n, 0]`` a repeated complex scalar of size n and
        ``[-n, 0]`` a repeated real scalar of size n.

    Returns
    -------
    tuple of Block
    """
    blocks = []
    for item in spec:
        if isinstance(item, Block):
            blocks.append(item)
            continue
        r, c = (int(v) for v in item)
        if c == 0:
            blocks.append(real_scalar(-r) if r < 0 else complex_scalar(r))
        else:
            blocks.append(full_block(r, c))
    if not blocks:
        raise ValueError("a block structure needs at least one block")
    return tuple(blocks)


def structure_shape(structure) -> tuple[int, int]:
    """Shape ``(n_out, n_in)`` of the matrices ``M`` that fit a structure.

    Parameters
    ----------
    structure : sequence
        Block structure (see :func:`block_structure`).

    Returns
    -------
    tuple of int
        ``(sum of block columns, sum of block rows)``.
    """
    blocks = block_structure(structure)
    return sum(b.cols for b in blocks), sum(b.rows for b in blocks)


def _slices(blocks):
    """Per block (output-slice of M, input-slice of M)."""
    out, inp, o, i = [], [], 0, 0
    for b in blocks:
        out.append(slice(o, o + b.cols))
        inp.append(slice(i, i + b.rows))
        o += b.cols
        i += b.rows
    return out, inp


def _check(M, blocks):
    M = np.atleast_2d(np.asarray(M, dtype=complex))
    n_out, n_in = structure_shape(blocks)
    if M.shape != (n_out, n_in):
        raise ValueError(f"matrix of shape {M.shape} does not fit the structure (needs {(n_out, n_in)})")
    return M


# ----------------------------------------------------------------------------------------------
# upper bound
# ----------------------------------------------------------------------------------------------


@dataclass
class UpperBound:
    """Result of :func:`mu_upper`.

    Attributes
    ----------
    value : float
        Upper bound of μ.
    d : list
        Per block the optimal scale: a positive float for non-repeated blocks, an ``n × n`` matrix
        for repeated scalar blocks.
    D_left, D_right : ndarray
        Scaling matrices (``n_out × n_out`` and ``n_in × n_in``): for complex structures
        ``σ̄(D_left M D_right⁻¹) = value``.
    method : str
        ``'ab13md'`` or ``'dscale'``.
    x : ndarray or None
        Warm start for the next ``ab13md`` call.
    """

    value: float
    d: list
    D_left: np.ndarray
    D_right: np.ndarray
    method: str
    x: np.ndarray | None = None


def _scaling_matrices(blocks, d):
    Dl = [np.eye(b.cols) * dk if np.isscalar(dk) else np.asarray(dk) for b, dk in zip(blocks, d, strict=True)]
    Dr = [np.eye(b.rows) * dk if np.isscalar(dk) else np.asarray(dk) for b, dk in zip(blocks, d, strict=True)]
    return _blkdiag(Dl), _blkdiag(Dr)


def _blkdiag(mats):
    n = sum(m.shape[0] for m in mats)
    out = np.zeros((n, n), dtype=complex)
    k = 0
    for m in mats:
        out[k : k + m.shape[0], k : k + m.shape[0]] = m
        k += m.shape[0]
    return out


def _ab13md(M, blocks, x=None):
    """Upper bound by SLICOT AB13MD on the zero-padded square matrix."""
    from slycot import ab13md

    sizes = [max(b.rows, b.cols) for b in blocks]
    n = sum(sizes)
    Z = np.zeros((n, n), dtype=complex)
    out_sl, in_sl = _slices(blocks)
    rows_idx = np.concatenate(
        [np.arange(s.stop - s.start) + o for s, o in zip(out_sl, np.cumsum([0, *sizes[:-1]]), strict=True)]
    )
    cols_idx = np.concatenate(
        [np.arange(s.stop - s.start) + o for s, o in zip(in_sl, np.cumsum([0, *sizes[:-1]]), strict=True)]
    )
    Z[np.ix_(rows_idx, cols_idx)] = M
    itype = np.array([1 if b.kind == _REAL else 2 for b in blocks])
    nblock = np.array(sizes)
    try:
        mu, dvec, _g, xout = ab13md(Z, nblock, itype, x)
    except Exception:
        if x is None:
            raise
        mu, dvec, _g, xout = ab13md(Z, nblock, itype)
    offs = np.cumsum([0, *sizes[:-1]])
    d = [float(dvec[o]) for o in offs]
    dmax = max(d)
    d = [dk / dmax for dk in d]
    return float(mu), d, xout


def _dscale_objective(M, blocks, layout, t):
    """Smoothed σ̄(D_l M D_r⁻¹) and its gradient in the scale parameters."""
    out_sl, in_sl = _slices(blocks)

    def unpack(p):
        d = []
        for b, (k, n) in zip(blocks, layout, strict=True):
            if n == 0:
                d.append(float(np.exp(p[k])))
            else:
                m = b.rows
                d.append((p[k : k + m * m] + 1j * p[k + m * m : k + 2 * m * m]).reshape(m, m))
        return d

    def fun(p):
        d = unpack(p)
        Dl, Dr = _scaling_matrices(blocks, d)
        try:
            Dri = np.linalg.inv(Dr)
            Dli = np.linalg.inv(Dl)
        except np.linalg.LinAlgError:
            return np.inf, np.zeros_like(p)
        A = Dl @ M @ Dri
        U, s, Vh = np.linalg.svd(A, full_matrices=False)
        smax = s[0]
        e = np.exp((s - smax) / t)
        w = e / e.sum()
        f = smax + t * np.log(e.sum())
        X = A @ (Vh.conj().T * w) @ U.conj().T  # Σ w_k A v_k u_kᴴ  (n_out × n_out)
        Y = (Vh.conj().T * w) @ U.conj().T @ A  # Σ w_k v_k u_kᴴ A  (n_in × n_in)
        g = np.zeros_like(p)
        Gl = Dli @ X
        Gr = Dri @ Y
        for b, (k, n), so, si in zip(blocks, layout, out_sl, in_sl, strict=True):
            if n == 0:
                g[k] = np.real(np.trace(X[so, so])) - np.real(np.trace(Y[si, si]))
            else:
                m = b.rows
                H = (Gl[so, so] - Gr[si, si]).T
                g[k : k + m * m] = np.real(H).ravel()
                g[k + m * m : k + 2 * m * m] = -np.imag(H).ravel()
        return f, g

    return fun, unpack


def _dscale_upper(M, blocks):
    """Upper bound by minimising a smoothed σ̄ over commuting D scales (any complex structure)."""
    layout, k = [], 0
    p0 = []
    for b in blocks:
        if b.repeated:
            m = b.rows
            layout.append((k, m))
            p0.extend(np.eye(m).ravel())
            p0.extend(np.zeros(m * m))
            k += 2 * m * m
        else:
            layout.append((k, 0))
            p0.append(0.0)
            k += 1
    p = np.asarray(p0, dtype=float)
    smax0 = np.linalg.norm(M, 2)
    if smax0 == 0.0:
        d = [1.0 if not b.repeated else np.eye(b.rows) for b in blocks]
        Dl, Dr = _scaling_matrices(blocks, d)
        return 0.0, d, Dl, Dr
    Ms = M / smax0
    best_val, best_p = np.inf, p
    for t in (3e-2, 3e-3, 3e-4, 3e-5, 3e-6):
        fun, unpack = _dscale_objective(Ms, blocks, layout, t)
        res = scipy.optimize.minimize(fun, best_p, jac=True, method="BFGS", options={"gtol": 1e-10, "maxiter": 400})
        d = unpack(res.x)
        Dl, Dr = _scaling_matrices(blocks, d)
        val = np.linalg.norm(Dl @ Ms @ np.linalg.inv(Dr), 2)
        if val < best_val:
            best_val, best_p = val, res.x
    d = unpack(best_p)
    Dl, Dr = _scaling_matrices(blocks, d)
    return float(best_val * smax0), d, Dl, Dr


def mu_upper(M, structure, *, x=None, method="auto") -> UpperBound:
    """Upper bound of μ of a complex matrix with optimal D (and G) scales.

    Parameters
    ----------
    M : array_like
        ``n_out × n_in`` complex matrix.
    structure : sequence
        Block structure (see :func:`block_structure`).
    x : ndarray, optional
        Warm start returned by a previous call on a nearby matrix (``ab13md`` only).
    method : {'auto', 'ab13md', 'dscale'}
        ``'auto'`` uses ``ab13md`` unless the structure has repeated scalars.

    Returns
    -------
    UpperBound
    """
    blocks = block_structure(structure)
    M = _check(M, blocks)
    has_repeated = any(b.repeated for b in blocks)
    if method == "auto":
        method = "dscale" if has_repeated else "ab13md"
    if method == "ab13md" and has_repeated:
        raise ValueError("ab13md does not support repeated scalar blocks")
    if len(blocks) == 1 and blocks[0].kind == _REAL and blocks[0].rows == 1:
        # AB13MD returns 0 for a lone 1x1 real block; μ is |m| if m is real, else 0.
        m = M[0, 0]
        val = abs(m) if abs(m.imag) <= 1e-12 * max(abs(m), 1e-300) else 0.0
        return UpperBound(float(val), [1.0], np.eye(1), np.eye(1), "closed-form", None)
    if len(blocks) == 1 and blocks[0].kind == _FULL:
        val = float(np.linalg.norm(M, 2))
        return UpperBound(val, [1.0], np.eye(M.shape[0]), np.eye(M.shape[1]), "closed-form", None)
    if method == "ab13md":
        if not np.any(M):
            d = [1.0] * len(blocks)
            Dl, Dr = _scaling_matrices(blocks, d)
            return UpperBound(0.0, d, Dl, Dr, "ab13md", None)
        mu, d, xout = _ab13md(M, blocks, x)
        Dl, Dr = _scaling_matrices(blocks, d)
        return UpperBound(mu, d, Dl.real, Dr.real, "ab13md", xout)
    work = [Block(b.rows, b.cols, _COMPLEX) if b.kind == _REAL else b for b in blocks]
    mu, d, Dl, Dr = _dscale_upper(M, work)
    return UpperBound(mu, d, Dl, Dr, "dscale", None)


# ----------------------------------------------------------------------------------------------
# lower bound
# ----------------------------------------------------------------------------------------------


@dataclass
class LowerBound:
    """Result of :func:`mu_lower`.

    Attributes
    ----------
    value : float
        Lower bound of μ (0 if no destabilising Δ was found).
    delta : ndarray
        Structured ``n_in × n_out`` perturbation with ``det(I − M Δ) = 0`` and
        ``σ̄(Δ) = 1/value`` (zeros when ``value == 0``).
    iterations : int
        Power iterations spent.
    """

    value: float
    delta: np.ndarray
    iterations: int = 0


def _unit(v):
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def _delta_from(a, w, blocks, out_sl, in_sl, n_in, n_out, real_proj=False):
    """Block-diagonal Δ aligning a (M output) with w (M input), σ̄(Δ) ≤ 1."""
    D = np.zeros((n_in, n_out), dtype=complex)
    for b, so, si in zip(blocks, out_sl, in_sl, strict=True):
        ai, wi = a[so], w[si]
        na, nw = np.linalg.norm(ai), np.linalg.norm(wi)
        if b.kind == _FULL:
            if na > 0 and nw > 0:
                D[si, so] = np.outer(wi, ai.conj()) / (na * nw)
        else:
            c = np.vdot(ai, wi)  # aᴴ w
            th = c / abs(c) if abs(c) > 0 else 1.0
            if b.kind == _REAL and real_proj:
                th = 1.0 if np.real(th) >= 0 else -1.0
            D[si, so] = th * np.eye(b.rows)
    return D


def _verify(M, D, has_real):
    """μ lower bound certified by Δ: (value, scaled Δ with det(I − MΔ)=0)."""
    lam = np.linalg.eigvals(M @ D)
    nd = np.linalg.norm(D, 2)
    if nd == 0 or lam.size == 0:
        return 0.0, None
    if has_real:
        real = lam[np.abs(lam.imag) <= 1e-9 * np.maximum(np.abs(lam), 1e-300)]
        if real.size == 0:
            return 0.0, None
        lam_c = real[np.argmax(np.abs(real))].real
    else:
        lam_c = lam[np.argmax(np.abs(lam))]
    if abs(lam_c) == 0:
        return 0.0, None
    return float(abs(lam_c) / nd), D / lam_c


def mu_lower(M, structure, *, restarts=6, maxiter=300, tol=1e-10, seed=0, target=None, max_restarts=40) -> LowerBound:
    """Lower bound of μ by the Packard–Doyle power iteration with restarts.

    Parameters
    ----------
    M : array_like
        ``n_out × n_in`` complex matrix.
    structure : sequence
        Block structure (see :func:`block_structure`).
    restarts : int
        Number of starting vectors (the first from the top singular vectors of ``M``, the others
        seeded random).
    maxiter : int
        Iterations per start.
    tol : float
        Relative convergence tolerance on the iterated gain.
    seed : int
        Seed of the random restarts (results are reproducible).
    target : float, optional
        Known upper bound: further restarts (up to ``max_restarts``) are made while the lower
        bound is more than 1e-6 (relative) below it.
    max_restarts : int
        Limit of restarts when ``target`` is given.

    Returns
    -------
    LowerBound
    """
    blocks = block_structure(structure)
    M = _check(M, blocks)
    n_out, n_in = M.shape
    out_sl, in_sl = _slices(blocks)
    has_real = any(b.kind == _REAL for b in blocks)
    best = LowerBound(0.0, np.zeros((n_in, n_out), dtype=complex), 0)
    if not np.any(M):
        return best
    rng = np.random.default_rng(seed)
    U, _s, Vh = np.linalg.svd(M)
    MH = M.conj().T
    total = 0
    n_starts = max(1, restarts)
    r = -1
    while True:
        r += 1
        if r >= n_starts and (target is None or best.value >= target * (1 - 1e-6) or r >= max_restarts):
            break
        if r == 0:
            b, w = Vh[0].conj().copy(), Vh[0].conj().copy()
        else:
            b = _unit(rng.standard_normal(n_in) + 1j * rng.standard_normal(n_in))
            w = _unit(rng.standard_normal(n_in) + 1j * rng.standard_normal(n_in))
        beta_old = -1.0
        for _k in range(maxiter):
            total += 1
            a = M @ b
            beta = np.linalg.norm(a)
            if beta == 0:
                break
            a /= beta
            D = _delta_from(a, w, blocks, out_sl, in_sl, n_in, n_out)
            z = D.conj().T @ w
            w_new = MH @ z
            nw = np.linalg.norm(w_new)
            if nw == 0:
                break
            w = w_new / nw
            D = _delta_from(a, w, blocks, out_sl, in_sl, n_in, n_out)
            b = D @ a
            if abs(beta - beta_old) <= tol * beta:
                break
            beta_old = beta
        for proj in (False, True) if has_real else (False,):
            D = _delta_from(a, w, blocks, out_sl, in_sl, n_in, n_out, real_proj=proj or has_real)
            val, Dwc = _verify(M, D, has_real)
            if Dwc is not None and val > best.value:
                best = LowerBound(val, Dwc, total)
    best.iterations = total
    return best


def mu_bounds(M, structure, **kwargs) -> tuple[float, float]:
    """Upper and lower bound of μ of one complex matrix.

    Parameters
    ----------
    M : array_like
        ``n_out × n_in`` complex matrix.
    structure : sequence
        Block structure (see :func:`block_structure`).
    **kwargs
        Passed to :func:`mu_lower`.

    Returns
    -------
    upper, lower : float
    """
    up = mu_upper(M, structure)
    lo = mu_lower(M, structure, **kwargs)
    return up.value, lo.value


# ----------------------------------------------------------------------------------------------
# frequency sweeps
# ----------------------------------------------------------------------------------------------


def frequency_response(sys, omega) -> np.ndarray:
    """Frequency response ``(ny, nu, len(omega))`` of an LTI system (continuous or discrete).

    Parameters
    ----------
    sys : control.LTI
        System; a discrete-time system is evaluated at ``exp(jω dt)``.
    omega : array_like
        Frequencies [rad/s].

    Returns
    -------
    ndarray
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    if sys.isdtime(strict=True):
        s = np.exp(1j * omega * sys.dt)
    else:
        s = 1j * omega
    resp = np.asarray(sys(s, squeeze=False))
    return resp.reshape(sys.noutputs, sys.ninputs, omega.size)


@dataclass
class MuResult:
    """μ bounds over frequency.

    Attributes
    ----------
    omega : ndarray
        Frequencies [rad/s] (sorted, including refinement points).
    upper, lower : ndarray
        Bounds at each frequency (``lower`` is NaN where not computed).
    d : list
        Optimal D scales per frequency (list of per-block scales, see :class:`UpperBound`).
    delta : list
        Worst-case Δ (lower bound) per frequency, or None.
    structure : tuple of Block
    """

    omega: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    d: list = field(default_factory=list)
    delta: list = field(default_factory=list)
    structure: tuple = ()

    @property
    def peak_upper(self) -> float:
        """Peak of the upper bound over frequency."""
        return float(np.max(self.upper))

    @property
    def peak_lower(self) -> float:
        """Peak of the lower bound over frequency."""
        return float(np.nanmax(self.lower)) if np.any(np.isfinite(self.lower)) else float("nan")

    @property
    def omega_peak(self) -> float:
        """Frequency of the upper-bound peak [rad/s]."""
        return float(self.omega[int(np.argmax(self.upper))])

    @property
    def omega_peak_lower(self) -> float:
        """Frequency of the lower-bound peak [rad/s]."""
        return float(self.omega[int(np.nanargmax(self.lower))])

    @property
    def delta_peak(self):
        """Worst-case Δ at the lower-bound peak (``σ̄ = 1/peak_lower``)."""
        return self.delta[int(np.nanargmax(self.lower))] if self.delta else None


def _sweep(resp, blocks, lower, lower_kw):
    ups, los, ds, dels = [], [], [], []
    x = None
    for k in range(resp.shape[2]):
        up = mu_upper(resp[:, :, k], blocks, x=x)
        x = up.x
        ups.append(up.value)
        ds.append(up.d)
        if lower:
            kw = {"target": up.value, **lower_kw}
            lo = mu_lower(resp[:, :, k], blocks, **kw)
            los.append(lo.value)
            dels.append(lo.delta)
        else:
            los.append(np.nan)
            dels.append(None)
    return ups, los, ds, dels


def mu_frequency(
    sys,
    structure,
    omega,
    *,
    lower=True,
    refine=True,
    refine_points=6,
    refine_rounds=4,
    refine_tol=1e-4,
    lower_kw=None,
) -> MuResult:
    """μ bounds of a frequency response over a grid, refined around the peak.

    Parameters
    ----------
    sys : control.LTI or ndarray
        System (continuous or discrete) or precomputed response ``(ny, nu, len(omega))``
        (no refinement possible then).
    structure : sequence
        Block structure (see :func:`block_structure`).
    omega : array_like
        Initial frequency grid [rad/s].
    lower : bool
        Also compute the lower bound and worst-case Δ at each frequency.
    refine : bool
        Insert points around the upper-bound peak until it changes by less than ``refine_tol``
        (relative) or ``refine_rounds`` rounds are done.
    refine_points : int
        Points inserted per round on each side of the peak.
    refine_rounds : int
        Maximum refinement rounds.
    refine_tol : float
        Relative change of the peak that stops refinement.
    lower_kw : dict, optional
        Options of :func:`mu_lower`.

    Returns
    -------
    MuResult
    """
    blocks = block_structure(structure)
    omega = np.sort(np.atleast_1d(np.asarray(omega, dtype=float)))
    lower_kw = dict(lower_kw or {})
    if isinstance(sys, np.ndarray):
        resp = sys
        refine = False
    else:
        resp = frequency_response(sys, omega)
    ups, los, ds, dels = _sweep(resp, blocks, lower, lower_kw)
    om = list(omega)
    if refine and len(om) >= 2:
        nyq = np.pi / sys.dt if sys.isdtime(strict=True) else np.inf
        for _ in range(refine_rounds):
            k = int(np.argmax(ups))
            peak = ups[k]
            lo_w = om[k - 1] if k > 0 else om[k] / 2.0
            hi_w = om[k + 1] if k + 1 < len(om) else min(om[k] * 2.0, nyq)
            if lo_w <= 0:
                lo_w = om[k] * 1e-3 if om[k] > 0 else 0.0
            cand = np.concatenate(
                [
                    np.linspace(lo_w, om[k], refine_points + 2)[1:-1],
                    np.linspace(om[k], hi_w, refine_points + 2)[1:-1],
                ]
            )
            cand = np.array([c for c in cand if 0 <= c < nyq and not np.any(np.isclose(om, c, rtol=1e-12))])
            if cand.size == 0:
                break
            r2 = frequency_response(sys, cand)
            u2, l2, d2, de2 = _sweep(r2, blocks, lower, lower_kw)
            om += list(cand)
            ups += u2
            los += l2
            ds += d2
            dels += de2
            order = np.argsort(om)
            om = [om[i] for i in order]
            ups = [ups[i] for i in order]
            los = [los[i] for i in order]
            ds = [ds[i] for i in order]
            dels = [dels[i] for i in order]
            if max(u2) <= peak * (1 + refine_tol):
                break
    return MuResult(np.asarray(om), np.asarray(ups), np.asarray(los, dtype=float), ds, dels, blocks)
