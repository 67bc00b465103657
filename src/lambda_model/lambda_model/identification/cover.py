"""Multiplicative uncertainty weights that cover a family of models (Sec. 3.10.3, 5.49-5.50).

For a family ``G_k`` and a nominal ``G_nom`` the relative errors
``l_k(w) = |G_k(jw)/G_nom(jw) - 1|`` are bounded from above by the magnitude of a
stable, minimum-phase weight ``W`` of chosen order, so that every member lies in
``G_nom (1 + W Delta)``, ``||Delta||_inf <= 1`` (Eq. 3.58) — at least on the grid.

The weight is a gain times second-order sections ``s^2 + 2 zeta w0 s + w0^2``
(plus one first-order section ``s + w0`` for odd orders) in numerator and
denominator, with ``w0 > 0`` and ``zeta > 0`` by parametrisation, so it is stable
and minimum phase by construction.  Its log-magnitude is fitted to
``l(w) = max_k l_k(w)`` by non-linear least squares penalising undershoot more than
overshoot (from several starting points), and the gain is finally raised by the
largest remaining shortfall, so ``|W(jw)| >= l(w)`` holds on every grid point.

Examples
--------
>>> import numpy as np, control
>>> from lambda_model.identification.cover import uncertainty_cover
>>> nom = control.tf([1], [1, 1])
>>> fam = [control.tf([k], [tau, 1]) for k, tau in ((0.8, 0.7), (1.2, 1.4), (1.1, 0.9))]
>>> w = np.logspace(-2, 2, 200)
>>> W = uncertainty_cover(fam, nom, 2, w)
>>> bool(np.all(np.abs(W(1j * w)) >= relative_errors(fam, nom, w).max(axis=0)))
True
"""

from __future__ import annotations

import numpy as np
from scipy import optimize

__all__ = ["relative_errors", "uncertainty_cover", "weight_from_parameters"]


def _freqresp(sys, omega: np.ndarray) -> np.ndarray:
    if callable(sys):
        return np.asarray(sys(1j * omega), dtype=complex).reshape(-1)
    return np.asarray(sys, dtype=complex).reshape(-1)


def relative_errors(family, nominal, omega) -> np.ndarray:
    """Multiplicative relative errors of a family about a nominal.

    Parameters
    ----------
    family : sequence
        SISO members: python-control systems (anything callable as ``G(1j*w)``) or arrays of
        their frequency responses on ``omega``.
    nominal : system or array_like
        Nominal model or its frequency response on ``omega``.
    omega : array_like
        Frequency grid [rad/s].

    Returns
    -------
    ndarray
        ``|G_k(jw)/G_nom(jw) - 1|``, shape ``(len(family), len(omega))``.
    """
    omega = np.asarray(omega, dtype=float)
    g0 = _freqresp(nominal, omega)
    if np.any(g0 == 0):
        raise ValueError("the nominal has a zero on the frequency grid; relative errors are undefined")
    return np.array([np.abs(_freqresp(g, omega) / g0 - 1.0) for g in family])


def _sections(order: int) -> tuple[int, int]:
    return order // 2, order % 2


def _logmag(params: np.ndarray, order: int, omega: np.ndarray) -> np.ndarray:
    n2, n1 = _sections(order)
    out = np.full(len(omega), params[0])
    p = params[1:]
    for sign, part in ((1.0, p[: len(p) // 2]), (-1.0, p[len(p) // 2 :])):
        for i in range(n2):
            w0, z = np.exp(part[2 * i]), np.exp(part[2 * i + 1])
            out += sign * 0.5 * np.log((w0**2 - omega**2) ** 2 + (2 * z * w0 * omega) ** 2)
        if n1:
            w0 = np.exp(part[2 * n2])
            out += sign * 0.5 * np.log(w0**2 + omega**2)
    return out


def weight_from_parameters(params, order: int):
    """Build the weight from its (log) parameters.

    Parameters
    ----------
    params : array_like
        ``[log k, numerator sections..., denominator sections...]``; each second-order section
        is ``(log w0, log zeta)``, a first-order section ``(log w0,)``.
    order : int
        Order of the weight.

    Returns
    -------
    control.TransferFunction
        ``k * N(s) / D(s)``, stable and minimum phase.
    """
    import control

    params = np.asarray(params, dtype=float)
    n2, n1 = _sections(order)
    p = params[1:]
    polys = []
    for part in (p[: len(p) // 2], p[len(p) // 2 :]):
        poly = np.array([1.0])
        for i in range(n2):
            w0, z = np.exp(part[2 * i]), np.exp(part[2 * i + 1])
            poly = np.polymul(poly, [1.0, 2 * z * w0, w0**2])
        if n1:
            poly = np.polymul(poly, [1.0, np.exp(part[2 * n2])])
        polys.append(poly)
    return control.tf(np.exp(params[0]) * polys[0], polys[1])


def uncertainty_cover(
    family, nominal, order: int, omega, *, undershoot_weight: float = 10.0, n_starts: int = 4, seed: int = 0
):
    """Stable minimum-phase multiplicative weight above every member's relative error.

    Parameters
    ----------
    family : sequence
        SISO members (python-control systems or frequency responses on ``omega``); the nominal
        itself may be among them.
    nominal : system or array_like
        Nominal model ``G_nom`` (or its frequency response).
    order : int
        Order of the weight (0 gives a constant).
    omega : array_like
        Frequency grid [rad/s] on which the cover is guaranteed.
    undershoot_weight : float, optional
        Penalty factor of undershoot relative to overshoot in the log-magnitude fit.
    n_starts : int, optional
        Number of starting points of the fit (the first is deterministic, the rest random).
    seed : int, optional
        Seed of the random starting points.

    Returns
    -------
    control.TransferFunction
        ``W(s)`` with ``|W(jw)| >= max_k |G_k(jw)/G_nom(jw) - 1|`` on every grid point, all poles
        and zeros in the open left half plane.
    """
    omega = np.asarray(omega, dtype=float)
    if omega.ndim != 1 or len(omega) < 2 or np.any(omega <= 0):
        raise ValueError("omega must be a grid of at least two positive frequencies")
    order = int(order)
    if order < 0:
        raise ValueError(f"order must be >= 0, got {order}")
    bound = relative_errors(family, nominal, omega).max(axis=0)
    floor = 1e-9 * max(bound.max(), 1e-300)
    target = np.log(np.maximum(bound, floor))
    n2, n1 = _sections(order)
    lw = np.log(omega)
    rng = np.random.default_rng(seed)

    def start(random: bool) -> np.ndarray:
        m = n2 + n1
        if m == 0:
            return np.array([np.median(target)])
        centres = np.linspace(lw.min(), lw.max(), 2 * m + 2)[1:-1]
        if random:
            centres = rng.uniform(lw.min(), lw.max(), 2 * m)
        zc, pc = np.sort(centres[0::2]), np.sort(centres[1::2])
        parts = []
        for c in (zc, pc):
            part = []
            for i in range(n2):
                part += [c[i], np.log(rng.uniform(0.2, 2.0) if random else 0.7)]
            if n1:
                part += [c[-1]]
            parts.append(part)
        x = np.concatenate([[0.0], parts[0], parts[1]])
        x[0] = np.median(target - _logmag(x, order, omega))
        return x

    def resid(x):
        r = _logmag(x, order, omega) - target
        return np.where(r >= 0, r, undershoot_weight * r)

    best = None
    for i in range(max(1, n_starts)):
        x0 = start(i > 0)
        if order == 0:
            best = x0
            break
        res = optimize.least_squares(resid, x0, method="trf", max_nfev=400)
        if best is None or res.cost < best[1]:
            best = (res.x, res.cost)
    x = best if order == 0 else best[0]
    shortfall = float(np.max(target - _logmag(x, order, omega)))
    x = x.copy()
    x[0] += max(shortfall, 0.0) + 1e-9
    return weight_from_parameters(x, order)
