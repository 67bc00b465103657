"""Continuous-time transfer-function estimation from sampled data (thesis Sec. 3.7.3).

The estimator follows the thesis' three steps, as MATLAB's ``tfest`` does:

1. **Prefiltered least squares** (3.39-3.45): input and output pass through a
   state-variable filter ``L(s) = (lambda/(s+lambda))**n`` (SVF, 3.41) or the
   generalised Poisson-moment filter of order ``n+1`` (GPMF, 3.42); the filtered
   derivatives form the regressor (3.40) of the differential equation (3.36) and
   are solved by least squares (3.45).
2. **Instrumental-variable refinement** (3.46-3.47), in the simplified refined IV
   form for continuous time (SRIVC, Young): the prefilter becomes ``1/A(s)`` of the
   current estimate (3.43) and the output derivatives in the instruments are
   replaced by those of the noise-free auxiliary model ``B/A u``; iterated to
   convergence.  The thesis prints (3.47) with ``zeta zeta^T``; the IV estimate
   used here is the standard ``(sum zeta phi^T)^-1 sum zeta z``.
3. **Output-error refinement** by non-linear least squares
   (:func:`scipy.optimize.least_squares`) of ``y - G(s) u`` simulated exactly for
   the declared intersample behaviour of the input (zero- or first-order hold).

Times are scaled internally by the prefilter cut-off so the polynomial
coefficients are of order one.  Means/offsets are the caller's choice
(:mod:`.preprocess`) or an estimated output offset (``offset=True``, the offset
term of 3.33-3.34).

Examples
--------
>>> import numpy as np, scipy.signal as sig
>>> from lambda_model.identification.ctfit import tfest
>>> dt = 0.01; t = np.arange(20000) * dt
>>> u = np.sign(np.sin(0.7 * t) + np.sin(3.1 * t))
>>> _, y, _ = sig.lsim(([1485.7, 7345.2], [1, 3.1475, 6.6877, 3.0062]), u, t, interp=False)
>>> m = tfest(u, y, dt, n_poles=3, n_zeros=1)
>>> np.allclose(m.den, [1, 3.1475, 6.6877, 3.0062], rtol=1e-6)
True
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, signal

__all__ = [
    "IdentificationError",
    "IdentifiedTF",
    "NotPersistentlyExcitingError",
    "UnstableModelError",
    "simulate_tf",
    "tfest",
]


class IdentificationError(ValueError):
    """The data or the requested structure do not give a usable model."""


class NotPersistentlyExcitingError(IdentificationError):
    """The input does not excite enough frequencies to determine the model (Def. 3.2, Thm. 3.3)."""


class UnstableModelError(IdentificationError):
    """The estimate is unstable, so it is refused (the thesis' models are stable)."""


@dataclass(frozen=True)
class IdentifiedTF:
    """A continuous-time transfer function estimated from sampled data.

    ``y(t) = G(s) u(t - delay_s) + offset`` with ``G = num/den``.

    Attributes
    ----------
    num : ndarray
        Numerator coefficients, descending powers of ``s``.
    den : ndarray
        Monic denominator coefficients, descending powers of ``s``.
    dt : float
        Sample period of the estimation data [s].
    delay_s : float
        Input delay [s] (a multiple of ``dt``).
    offset : float
        Output offset (0 unless estimated); the offset term of (3.33) is ``alpha = den[-1] * offset``.
    intersample : str
        Intersample behaviour of the input assumed by the fit, ``'zoh'`` or ``'foh'``.
    method : str
        Last stage that produced the estimate: ``'ls'``, ``'iv'`` or ``'oe'``.
    cost : float
        Mean squared output error on the estimation data.
    info : dict
        Stage details (prefilter cut-off, iteration counts, optimiser status).
    """

    num: np.ndarray
    den: np.ndarray
    dt: float
    delay_s: float = 0.0
    offset: float = 0.0
    intersample: str = "zoh"
    method: str = "oe"
    cost: float = float("nan")
    info: dict = field(default_factory=dict)

    @property
    def poles(self) -> np.ndarray:
        """Poles [rad/s]."""
        return np.roots(self.den)

    @property
    def zeros(self) -> np.ndarray:
        """Finite zeros [rad/s]."""
        num = np.trim_zeros(np.asarray(self.num, dtype=float), "f")
        return np.roots(num) if len(num) > 1 else np.array([])

    @property
    def dc_gain(self) -> float:
        """Static gain ``G(0)``."""
        return float(self.num[-1] / self.den[-1])

    @property
    def alpha(self) -> float:
        """Offset term of the differential equation, Eq. (3.34)."""
        return float(self.den[-1] * self.offset)

    def tf(self, pade_order: int | None = None):
        """Return the model as a :class:`control.TransferFunction`.

        Parameters
        ----------
        pade_order : int, optional
            Order of a Padé approximation of the delay; None leaves the delay out.

        Returns
        -------
        control.TransferFunction
            ``num/den`` (times the Padé approximant of ``exp(-s delay_s)`` if asked).
        """
        import control

        g = control.tf(self.num, self.den)
        if pade_order and self.delay_s > 0:
            g = g * control.tf(*control.pade(self.delay_s, pade_order))
        return g

    def simulate(self, u) -> np.ndarray:
        """Response to an input sampled at ``dt`` from rest (including delay and offset).

        Parameters
        ----------
        u : array_like
            Input samples.

        Returns
        -------
        ndarray
            Output samples.
        """
        return simulate_tf(self.num, self.den, u, self.dt, self.delay_s, self.intersample) + self.offset


def _delay_samples(delay_s: float, dt: float) -> int:
    return int(round(delay_s / dt))


def _shift(u: np.ndarray, d: int) -> np.ndarray:
    if d <= 0:
        return u
    return np.concatenate([np.zeros(d), u[:-d]])


def _cfilter(num, den, x, dt, method):
    """Filter x by the proper CT filter num/den to x (zero initial state)."""
    with warnings.catch_warnings():  # leading numerator zeros of the ZOH equivalent are expected
        warnings.simplefilter("ignore", signal.BadCoefficients)
        bd, ad, _ = signal.cont2discrete((np.atleast_1d(num), np.atleast_1d(den)), dt, method=method)
    return signal.lfilter(np.ravel(bd), ad, x)


def simulate_tf(num, den, u, dt: float, delay_s: float = 0.0, intersample: str = "zoh") -> np.ndarray:
    """Exact sampled response of ``num/den`` to a held input (zero initial state).

    Parameters
    ----------
    num, den : array_like
        Transfer function, descending powers of ``s``.
    u : array_like
        Input samples.
    dt : float
        Sample period [s].
    delay_s : float, optional
        Input delay [s], rounded to a multiple of ``dt``.
    intersample : {'zoh', 'foh'}, optional
        Input held constant (commands) or linear between samples.

    Returns
    -------
    ndarray
        Output samples.
    """
    u = _shift(np.asarray(u, dtype=float), _delay_samples(delay_s, dt))
    return _cfilter(num, den, u, dt, intersample)


def _stabilise(den: np.ndarray) -> np.ndarray:
    """Mirror right-half-plane roots of a monic polynomial into the left half plane."""
    r = np.roots(den)
    if np.all(r.real < 0):
        return den
    r = np.where(r.real >= 0, -np.abs(r.real) - 1e-6 + 1j * r.imag, r)
    return np.real(np.poly(r))


def _default_cutoff(y: np.ndarray, dt: float) -> float:
    """Prefilter cut-off [rad/s] from the output spectrum (twice its 95 % power frequency)."""
    y = signal.detrend(y)
    p = np.abs(np.fft.rfft(y)) ** 2
    p[0] = 0.0
    f = np.fft.rfftfreq(len(y), dt)
    c = np.cumsum(p)
    if c[-1] <= 0:
        return 0.1 * np.pi / dt
    f95 = f[np.searchsorted(c, 0.95 * c[-1])]
    return float(np.clip(2 * 2 * np.pi * f95, 2 * np.pi / (len(y) * dt), 0.3 * np.pi / dt))


class _Problem:
    """Scaled-time problem: s' = s/wc, dt' = dt*wc, coefficient of s^k times wc**(k-n)."""

    def __init__(self, u, y, dt, n, m, k0, offset, intersample, wc):
        self.u, self.y, self.n, self.m, self.k0 = u, y, n, m, k0
        self.offset, self.method_u, self.wc = offset, intersample, wc
        self.dts = dt * wc
        self.one = np.ones_like(y)
        self.nb = m - k0 + 1

    def split(self, theta):
        n = self.n
        a = np.concatenate([[1.0], theta[:n]])
        b = np.concatenate([theta[n : n + self.nb], np.zeros(self.k0)])
        c = theta[n + self.nb] if self.offset else 0.0
        return a, b, c

    def regressors(self, den, y, u, x=None):
        """Build the filtered regressor (3.40), target and instruments (3.46) for prefilter 1/den."""
        n, m = self.n, self.m
        yf = [_cfilter(np.eye(1, n + 1, n - i).ravel(), den, y, self.dts, "foh") for i in range(n + 1)]
        uf = [
            _cfilter(np.eye(1, n + 1, n - j).ravel(), den, u, self.dts, self.method_u) for j in range(m + 1)
        ]
        cols = [-yf[n - 1 - i] for i in range(n)] + [uf[m - j] for j in range(self.nb)]
        if self.offset:
            cols.append(_cfilter([1.0], den, self.one, self.dts, "zoh"))
        phi = np.column_stack(cols)
        if x is None:
            return phi, yf[n], None
        xf = [_cfilter(np.eye(1, n + 1, n - i).ravel(), den, x, self.dts, "foh") for i in range(n)]
        zeta = phi.copy()
        for i in range(n):
            zeta[:, i] = -xf[n - 1 - i]
        return phi, yf[n], zeta

    def simulate(self, theta, free_response: bool = False):
        """Simulate from rest; optionally also return the free responses of the n filter states."""
        a, b, c = self.split(theta)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", signal.BadCoefficients)
            bd, ad, _ = signal.cont2discrete((b, a), self.dts, method=self.method_u)
        bd = np.ravel(bd)
        y = signal.lfilter(bd, ad, self.u) + c
        if not free_response:
            return y
        zero = np.zeros_like(self.u)
        free = np.column_stack(
            [signal.lfilter(bd, ad, zero, zi=np.eye(1, self.n, i).ravel())[0] for i in range(self.n)]
        )
        return y, free

    def unscale(self, theta):
        a, b, c = self.split(theta)
        n, wc = self.n, self.wc
        pw = np.arange(n, -1, -1)  # powers of s of a
        a_phys = a * wc ** (n - pw)
        b_phys = b * wc ** (n - np.arange(self.m, -1, -1))
        return b_phys, a_phys, c


def _ls_solve(phi, z, zeta=None):
    scale = np.linalg.norm(phi, axis=0)
    scale[scale == 0] = 1.0
    if zeta is None:
        th, *_ = np.linalg.lstsq(phi / scale, z, rcond=None)
    else:
        th, *_ = np.linalg.lstsq((zeta / scale).T @ (phi / scale), (zeta / scale).T @ z, rcond=None)
    return th / scale


def _check_excitation(pb: _Problem, phi: np.ndarray) -> None:
    scale = np.linalg.norm(phi, axis=0)
    if np.any(scale == 0):
        raise NotPersistentlyExcitingError(
            "data are not persistently exciting: a filtered regressor is identically zero"
        )
    sv = np.linalg.svd(phi / scale, compute_uv=False)
    if sv[-1] < 1e-9 * sv[0]:
        raise NotPersistentlyExcitingError(
            f"data are not persistently exciting of the order needed for {pb.n} poles and "
            f"{pb.m} zeros (regressor condition number {sv[0] / max(sv[-1], 1e-300):.3g}); "
            "use a richer input such as a PRBS (Sec. 3.7.1) or fewer parameters"
        )


def _fit_fixed_delay(u, y, dt, n, m, k0, offset, intersample, wc, prefilter, iv_iter, refine, estimate_x0):
    pb = _Problem(u, y, dt, n, m, k0, offset, intersample, wc)
    order = n + 1 if prefilter == "gpmf" else n
    svf = np.real(np.poly(-np.ones(order)))  # (s'+1)^order in scaled time: lambda = wc
    # the filter's DC gain is irrelevant for the regression; only s^i/svf matter
    phi, z, _ = pb.regressors(svf, y, u)
    _check_excitation(pb, phi)
    theta = _ls_solve(phi, z)
    info = {"cutoff_rad_s": wc, "prefilter": prefilter, "iv_iterations": 0}
    method = "ls"
    for it in range(iv_iter):
        a, b, _ = pb.split(theta)
        a = _stabilise(a)
        theta = np.concatenate([a[1:], theta[n:]])
        x = _cfilter(b, a, u, pb.dts, intersample)
        phi, z, zeta = pb.regressors(a, y, u, x)
        new = _ls_solve(phi, z, zeta)
        info["iv_iterations"] = it + 1
        method = "iv"
        done = np.linalg.norm(new - theta) <= 1e-9 * max(np.linalg.norm(theta), 1e-300)
        theta = new
        if done or not np.all(np.isfinite(theta)):
            break
    if not np.all(np.isfinite(theta)):
        raise IdentificationError("the instrumental-variable iteration diverged")
    a, b, c = pb.split(theta)
    if not np.all(np.roots(a).real < 0):
        theta = np.concatenate([_stabilise(a)[1:], theta[n:]])
    big = 1e3 * (np.abs(y).max() + 1.0)

    def resid(th):
        a, _, _ = pb.split(th)
        if not np.all(np.roots(a).real < 0):
            return np.full_like(y, big)
        if estimate_x0:  # variable projection: the best initial state for these parameters
            y_sim, free = pb.simulate(th, free_response=True)
            r = y - y_sim
            if np.all(np.isfinite(free)) and np.all(np.isfinite(r)):
                x0, *_ = np.linalg.lstsq(free, r, rcond=None)
                r = r - free @ x0
        else:
            r = y - pb.simulate(th)
        return np.where(np.isfinite(r), r, big)

    if refine:
        res = optimize.least_squares(
            resid, theta, method="lm", xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=400 * (len(theta) + 1)
        )
        info["oe_status"] = int(res.status)
        info["oe_nfev"] = int(res.nfev)
        if np.mean(res.fun**2) <= np.mean(resid(theta) ** 2):
            theta = res.x
            method = "oe"
    cost = float(np.mean(resid(theta) ** 2))
    return pb, theta, method, cost, info


def tfest(
    u,
    y,
    dt: float,
    n_poles: int,
    n_zeros: int,
    *,
    delay_s: float | str = 0.0,
    max_delay_s: float | None = None,
    offset: bool = False,
    zeros_at_origin: int = 0,
    intersample: str = "zoh",
    cutoff_rad_s: float | None = None,
    prefilter: str = "svf",
    iv_iterations: int = 30,
    refine: bool = True,
    initial_state: str = "estimate",
) -> IdentifiedTF:
    """Estimate a continuous-time transfer function from equally sampled data.

    Parameters
    ----------
    u, y : array_like
        Input and output samples (preprocess them first, :mod:`.preprocess`). The record
        need not start at rest (see ``initial_state``).
    dt : float
        Sample period [s].
    n_poles, n_zeros : int
        Numbers of poles ``n`` and zeros ``m`` (``0 <= m <= n``; ``m = n`` is biproper).
    delay_s : float or 'estimate', optional
        Known input delay [s] (rounded to a multiple of ``dt``), or ``'estimate'`` to choose
        the multiple of ``dt`` in ``[0, max_delay_s]`` with the smallest output error.
    max_delay_s : float, optional
        Search limit for ``delay_s='estimate'`` (default ``20 * dt``).
    offset : bool, optional
        Estimate a constant output offset (offset term (3.33)-(3.34)) with the model.
    zeros_at_origin : int, optional
        Number of the ``n_zeros`` zeros fixed at ``s = 0`` (e.g. 1 for an acceleration
        response to a load step, whose final value is zero).
    intersample : {'zoh', 'foh'}, optional
        Input held between samples (commands, PRBS) or linear between them.
    cutoff_rad_s : float, optional
        Prefilter cut-off ``lambda`` [rad/s]; default twice the frequency below which
        95 % of the output power lies.
    prefilter : {'svf', 'gpmf'}, optional
        Initial prefilter, (3.41) or (3.42).
    iv_iterations : int, optional
        Maximum SRIVC iterations (0: least squares only).
    refine : bool, optional
        Refine by output-error non-linear least squares.
    initial_state : {'estimate', 'zero'}, optional
        In the output-error step, estimate the model's state at the first sample (by variable
        projection, so a record that does not start at rest, e.g. after mean removal, is fitted
        without bias) or assume rest. The returned model always simulates from rest.

    Returns
    -------
    IdentifiedTF
        The estimate (stable).

    Raises
    ------
    NotPersistentlyExcitingError
        If the input is constant or the filtered regressor is rank deficient.
    UnstableModelError
        If the estimate is unstable.
    IdentificationError
        For other failures (too little data, non-finite samples, divergence).
    """
    u = np.asarray(u, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    n, m, k0 = int(n_poles), int(n_zeros), int(zeros_at_origin)
    if n < 1 or not 0 <= m <= n or not 0 <= k0 <= m:
        raise IdentificationError(
            f"need n_poles >= 1, 0 <= n_zeros <= n_poles, 0 <= zeros_at_origin <= n_zeros; got {n}, {m}, {k0}"
        )
    if intersample not in ("zoh", "foh"):
        raise IdentificationError(f"intersample must be 'zoh' or 'foh', got {intersample!r}")
    if prefilter not in ("svf", "gpmf"):
        raise IdentificationError(f"prefilter must be 'svf' or 'gpmf', got {prefilter!r}")
    if u.shape != y.shape:
        raise IdentificationError(f"u and y differ in length ({len(u)} vs {len(y)})")
    if not (dt > 0 and np.isfinite(dt)):
        raise IdentificationError(f"dt must be positive, got {dt}")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise IdentificationError("data contain non-finite samples (flag and replace outliers first)")
    n_par = n + m - k0 + 1 + int(offset)
    if len(u) < 10 * n_par:
        raise IdentificationError(f"{len(u)} samples are too few for {n_par} parameters")
    u_span = np.ptp(u)
    if u_span <= 1e-12 * max(1.0, float(np.abs(u).max())):
        raise NotPersistentlyExcitingError(
            "the input is constant, so the data are not persistently exciting (Def. 3.2): "
            "no model can be distinguished; excite the system, e.g. with a PRBS (Sec. 3.7.1)"
        )
    if initial_state not in ("estimate", "zero"):
        raise IdentificationError(f"initial_state must be 'estimate' or 'zero', got {initial_state!r}")
    estimate_x0 = initial_state == "estimate"
    wc = float(cutoff_rad_s) if cutoff_rad_s is not None else _default_cutoff(y, dt)
    if isinstance(delay_s, str):
        if delay_s != "estimate":
            raise IdentificationError(f"delay_s must be a number or 'estimate', got {delay_s!r}")
        d_max = _delay_samples(20 * dt if max_delay_s is None else max_delay_s, dt)
        candidates = range(0, d_max + 1)
    else:
        if delay_s < 0:
            raise IdentificationError(f"delay_s must be >= 0, got {delay_s}")
        candidates = [_delay_samples(delay_s, dt)]
    best = None
    for d in candidates:
        ud = _shift(u, d)
        if len(candidates) > 1:  # cheap screening with the IV estimate, refine only the best
            pb, th, meth, cost, info = _fit_fixed_delay(
                ud,
                y,
                dt,
                n,
                m,
                k0,
                offset,
                intersample,
                wc,
                prefilter,
                min(iv_iterations, 5),
                False,
                estimate_x0,
            )
        else:
            pb, th, meth, cost, info = _fit_fixed_delay(
                ud, y, dt, n, m, k0, offset, intersample, wc, prefilter, iv_iterations, refine, estimate_x0
            )
        if best is None or cost < best[4]:
            best = (d, pb, th, meth, cost, info)
    d, pb, th, meth, cost, info = best
    if len(candidates) > 1 and refine:
        pb, th, meth, cost, info = _fit_fixed_delay(
            _shift(u, d),
            y,
            dt,
            n,
            m,
            k0,
            offset,
            intersample,
            wc,
            prefilter,
            iv_iterations,
            True,
            estimate_x0,
        )
    num, den, c = pb.unscale(th)
    poles = np.roots(den)
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
        raise IdentificationError("the estimate is not finite")
    if not np.all(poles.real < 0):
        raise UnstableModelError(f"the estimated model is unstable (poles {np.round(poles, 6).tolist()})")
    info["delay_samples"] = d
    info["initial_state"] = initial_state
    return IdentifiedTF(
        num=num,
        den=den,
        dt=float(dt),
        delay_s=d * float(dt),
        offset=float(c),
        intersample=intersample,
        method=meth,
        cost=cost,
        info=info,
    )
