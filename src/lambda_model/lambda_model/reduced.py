"""Reduced non-linear and linear models of the engine's lambda (thesis Secs. 5.1-5.6).

* Third-order system (5.14-5.16) in ``x = (N_tc, Pi_c, Pi_t)`` with ``Pi_c = p_im / p_amb``,
  ``Pi_t = p_em / p_amb``, isothermal intake manifold (``T_im`` = cooler outlet, 5.17),
  adiabatic exhaust manifold with ``T_em = T_exh`` (5.17), and its Jacobian linearisation
  (5.27-5.29) with the output lambda = ``m_e / (m_f AFR_st)`` (5.18): :func:`third_order_linear`.
* First-order system (5.22-5.26): the manifolds in equilibrium (``Pi_c = f_coem(N_tc)`` from
  5.23 and ``Pi_t = f_tuem(N_tc, m_f)`` from the flow balance 5.24), ``J_tc dN_tc/dt =
  M_t - M_c``; linearised (5.30-5.36) to ``G_lambda(s) = K (s - s_z) / (s - s_p)`` (5.37, 5.47):
  :func:`first_order_model`.
* Maps of ``K``, ``s_z``, ``s_p`` over an ``(m_f, N_e)`` grid (Fig. 5.1), the limiting gains
  ``|G(j0)| < |G(j inf)| = lambda*/m_f*`` (5.42-5.46) and the propeller-law fuel curve (5.48).

Speeds are in rad/s here (the thesis' ``60/(2 pi)`` factors of 5.16-5.36 convert to rpm); the
pole and zero are in rad/s either way.  The duct and cooler losses of the plant are kept (the
thesis sets ``p_im = Pi_c p_amb``; here ``Pi_c`` of 5.14 is ``p_im / p_amb`` and the compressor
sees the loss-corrected ratio of 2.9), so every model's equilibrium is the static model's
(:mod:`lambda_model.static`).  Derivatives are central differences (relative step ``1e-5``;
the compressor map is C1, interpolated over cells of 500 rpm, far wider than the step).

Examples
--------
>>> from lambda_model.parameters import load_parameters
>>> from lambda_model.reduced import first_order_model
>>> fo = first_order_model(load_parameters(), 1600.0, M_req=300.0)
>>> bool(fo.s_p < 0 and fo.s_z < 0 and abs(fo.G0) < abs(fo.Ginf))
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize

from lambda_model.static import RPM, StaticError, StaticModel, StaticPoint

__all__ = [
    "ReducedModel",
    "FirstOrderModel",
    "first_order_model",
    "third_order_linear",
    "first_order_map",
    "propeller_fuel_curve",
]

_REL_STEP = 1e-5


@dataclass(frozen=True)
class FirstOrderModel:
    """First-order lambda model ``G(s) = K (s - s_z)/(s - s_p)`` (5.47) at one operating point.

    Attributes
    ----------
    point : StaticPoint
        The equilibrium.
    J_r, B_r, C_r, D_r : float
        ``d(dN_tc/dt)/dN_tc`` [1/s] (5.33), ``d(dN_tc/dt)/dm_f`` [rad/s^2 per kg/s] (5.34),
        ``d lambda/dN_tc`` [1/(rad/s)], ``d lambda/dm_f`` = ``-lambda/m_f`` [1/(kg/s)] (5.35).
    K, s_z, s_p : float
        Gain (= ``D_r``), zero and pole [rad/s] (5.38-5.39).
    G0, Ginf : float
        ``G(0)`` and ``G(j inf)`` (5.42-5.43).
    """

    point: StaticPoint
    J_r: float
    B_r: float
    C_r: float
    D_r: float
    K: float
    s_z: float
    s_p: float
    G0: float
    Ginf: float

    def tf(self):
        """Return ``G_lambda`` as a ``control.TransferFunction`` (m_f [kg/s] -> lambda)."""
        import control

        return control.tf([self.K, -self.K * self.s_z], [1.0, -self.s_p])


class ReducedModel:
    """Reduced non-linear engine model at fixed engine speed (5.14-5.26).

    Parameters
    ----------
    params : lambda_model.parameters.Parameters
        Parameter set.
    N_e_rpm : float
        Engine speed [rpm] (a fixed parameter of the reduced models, Ch. 3).
    uncertainty : Delta or Uncertainty, optional
        Table 5.1 deviations.
    static : StaticModel, optional
        Reuse a static model (its parameters and uncertainty win).
    """

    def __init__(self, params, N_e_rpm: float, uncertainty=None, static: StaticModel | None = None):
        self.sm = static or StaticModel(params, uncertainty)
        self.params = self.sm.params
        self.N_e = float(N_e_rpm) * RPM

    # ------------------------------------------------------------------ first order (5.22-5.26)
    def rhs(self, N_tc: float, m_f: float) -> float:
        """``dN_tc/dt = (M_t - M_c)/J_tc`` on the constraints 5.25 [rad/s^2] (5.26)."""
        im = self.sm.intake_match(self.N_e, N_tc)
        Pi_t = self.sm.pi_t_flow(self.N_e, N_tc, m_f, im)
        ex = self.sm._exhaust_at(self.N_e, N_tc, m_f, Pi_t * self.params.ambient.p_amb, im)
        return (ex["P_t"] - im["P_c"]) / (N_tc * self.params.turbocharger.J_tc)

    def lambda_(self, N_tc: float, m_f: float) -> float:
        """``lambda = m_c(N_tc) / (m_f AFR_st)`` on the constraint 5.23 (5.31)."""
        return self.sm.intake_match(self.N_e, N_tc)["m_e"] / (m_f * self.sm.AFR_st)

    # ------------------------------------------------------------------ third order (5.14-5.16)
    def compressor_flow(self, p_im: float, N_tc: float) -> dict:
        """Compressor flow through the ducts at manifold pressure ``p_im``: ``m = m_c(Pi_c(p_im, m))``."""
        sm = self.sm
        lo = 1e-6

        def h(m):
            return sm.compressor(p_im, m, 0.75, N_tc)["m_map"] - m

        hi = 0.2
        while h(hi) > 0 and hi < 5.0:
            hi *= 2.0
        m = scipy.optimize.brentq(h, lo, hi, xtol=1e-14, rtol=1e-15, maxiter=200)
        c = sm.compressor(p_im, m, 0.75, N_tc)
        c["m_c"] = m
        return c

    def third_order_rhs(self, x: np.ndarray, m_f: float) -> np.ndarray:
        """Right-hand side of 5.14-5.16 for ``x = (N_tc [rad/s], Pi_c, Pi_t)``."""
        p, sm = self.params, self.sm
        N_tc, Pi_c, Pi_t = float(x[0]), float(x[1]), float(x[2])
        p_amb = p.ambient.p_amb
        p_im, p_em = Pi_c * p_amb, Pi_t * p_amb
        c = self.compressor_flow(p_im, N_tc)
        T_im = c["T_ac"]  # isothermal manifold (5.17)
        m_e = sm.air_flow(self.N_e, p_im, T_im)
        T_em = sm.exhaust_temperature(m_f, m_e, T_im, p_em, p_im)  # T_em = T_exh (5.17)
        tb = sm.turbine(p_em, T_em, N_tc)
        dPi_c = (c["m_c"] - m_e) * p.gas.R_a * T_im / (p.intake.V_im * p_amb)  # (5.14)
        dPi_t = (m_e + m_f - tb["m_t"]) * p.gas.R_g * T_em / (p.exhaust.V_em * p_amb)  # (5.15)
        dN = (tb["P_t"] - c["P_c"]) / (N_tc * p.turbocharger.J_tc)  # (5.16)
        return np.array([dN, dPi_c, dPi_t])

    def third_order_lambda(self, x: np.ndarray, m_f: float) -> float:
        """Output 5.18 of the third-order model."""
        p = self.params
        p_im = float(x[1]) * p.ambient.p_amb
        c = self.compressor_flow(p_im, float(x[0]))
        return self.sm.air_flow(self.N_e, p_im, c["T_ac"]) / (m_f * self.sm.AFR_st)


def _d(f, x, h):
    return (f(x + h) - f(x - h)) / (2.0 * h)


def first_order_model(
    params,
    N_e_rpm: float,
    M_req: float | None = None,
    m_f: float | None = None,
    uncertainty=None,
    static=None,
) -> FirstOrderModel:
    """Linearise the first-order model (5.30-5.37) at ``(N_e, M_req)`` or ``(N_e, m_f)``.

    Parameters
    ----------
    params : lambda_model.parameters.Parameters
        Parameter set.
    N_e_rpm : float
        Engine speed [rpm].
    M_req, m_f : float, optional
        Operating point: torque [N*m] or fuel flow [kg/s] (exactly one).
    uncertainty : Delta or Uncertainty, optional
        Table 5.1 deviations.
    static : StaticModel, optional
        Shared static model.

    Returns
    -------
    FirstOrderModel

    Raises
    ------
    lambda_model.static.StaticError
        No equilibrium at the point.
    """
    rm = ReducedModel(params, N_e_rpm, uncertainty, static)
    pt = rm.sm.solve(N_e_rpm, M_req=M_req, m_f=m_f)
    N0, mf0 = pt.N_tc, pt.m_f
    hN, hm = _REL_STEP * N0, _REL_STEP * mf0
    J_r = _d(lambda n: rm.rhs(n, mf0), N0, hN)
    B_r = _d(lambda m: rm.rhs(N0, m), mf0, hm)
    C_r = _d(lambda n: rm.lambda_(n, mf0), N0, hN)
    D_r = -pt.lambda_ / mf0  # d/dm_f of m_c/(m_f AFR), exact
    K = D_r
    s_p = J_r
    s_z = J_r - C_r * B_r / D_r
    G0 = D_r - C_r * B_r / J_r
    return FirstOrderModel(pt, J_r, B_r, C_r, D_r, K, s_z, s_p, G0, D_r)


def third_order_linear(
    params, N_e_rpm: float, M_req: float | None = None, m_f: float | None = None, uncertainty=None
):
    """Jacobian linearisation of the third-order model (5.27-5.29) with the output 5.18.

    Parameters
    ----------
    params : lambda_model.parameters.Parameters
        Parameter set.
    N_e_rpm : float
        Engine speed [rpm].
    M_req, m_f : float, optional
        Operating point (exactly one).
    uncertainty : Delta or Uncertainty, optional
        Table 5.1 deviations.

    Returns
    -------
    sys : control.StateSpace
        States ``(N_tc [rad/s], Pi_c, Pi_t)``, input ``m_f`` [kg/s], output lambda.
    point : StaticPoint
        The equilibrium.
    """
    import control

    rm = ReducedModel(params, N_e_rpm, uncertainty)
    pt = rm.sm.solve(N_e_rpm, M_req=M_req, m_f=m_f)
    p_amb = params.ambient.p_amb
    x0 = np.array([pt.N_tc, pt.p_im / p_amb, pt.p_em / p_amb])
    u0 = pt.m_f
    A = np.zeros((3, 3))
    C = np.zeros((1, 3))
    for j in range(3):
        h = _REL_STEP * abs(x0[j])
        e = np.zeros(3)
        e[j] = h
        A[:, j] = (rm.third_order_rhs(x0 + e, u0) - rm.third_order_rhs(x0 - e, u0)) / (2 * h)
        C[0, j] = (rm.third_order_lambda(x0 + e, u0) - rm.third_order_lambda(x0 - e, u0)) / (2 * h)
    h = _REL_STEP * u0
    B = ((rm.third_order_rhs(x0, u0 + h) - rm.third_order_rhs(x0, u0 - h)) / (2 * h)).reshape(3, 1)
    D = np.array([[(rm.third_order_lambda(x0, u0 + h) - rm.third_order_lambda(x0, u0 - h)) / (2 * h)]])
    return control.ss(A, B, C, D), pt


def first_order_map(
    params, N_e_rpm_grid, m_f_grid=None, M_req_grid=None, uncertainty=None, progress=None
) -> dict:
    """Map ``K``, ``s_z``, ``s_p``, ``G(0)``, ``G(j inf)`` over an operating grid (Fig. 5.1).

    Parameters
    ----------
    params : lambda_model.parameters.Parameters
        Parameter set.
    N_e_rpm_grid : array_like
        Engine speeds [rpm] (rows).
    m_f_grid : array_like, optional
        Fuel flows [kg/s] (columns); or
    M_req_grid : array_like, optional
        Torques [N*m] (columns, converted per speed by 4.16).
    uncertainty : Delta or Uncertainty, optional
        Table 5.1 deviations.
    progress : callable, optional
        Called as ``progress(done, total)``.

    Returns
    -------
    dict
        ``N_e_rpm``, ``m_f`` (2-D), ``M_req`` (2-D), ``lambda``, ``K``, ``s_z``, ``s_p``, ``G0``,
        ``Ginf`` (2-D arrays, NaN where there is no equilibrium), ``limit_ok`` (5.46 holds).
    """
    N = np.asarray(N_e_rpm_grid, float)
    if (m_f_grid is None) == (M_req_grid is None):
        raise ValueError("give exactly one of m_f_grid and M_req_grid")
    cols = np.asarray(m_f_grid if m_f_grid is not None else M_req_grid, float)
    keys = ("m_f", "M_req", "lambda", "K", "s_z", "s_p", "G0", "Ginf")
    out = {k: np.full((len(N), len(cols)), np.nan) for k in keys}
    sm = StaticModel(params, uncertainty)
    total, done = len(N) * len(cols), 0
    for i, n in enumerate(N):
        for j, c in enumerate(cols):
            try:
                kw = {"m_f": c} if m_f_grid is not None else {"M_req": c}
                fo = first_order_model(params, n, static=sm, **kw)
            except StaticError:
                fo = None
            if fo is not None and fo.point.in_map:
                vals = (fo.point.m_f, fo.point.M_req, fo.point.lambda_, fo.K, fo.s_z, fo.s_p, fo.G0, fo.Ginf)
                for k, v in zip(keys, vals, strict=True):
                    out[k][i, j] = v
            done += 1
            if progress is not None:
                progress(done, total)
    out["N_e_rpm"] = N
    with np.errstate(invalid="ignore"):
        out["limit_ok"] = np.abs(out["G0"]) < np.abs(out["Ginf"])
    return out


def propeller_fuel_curve(params, N_e_rpm, r_g: float = 1.0, uncertainty=None) -> np.ndarray:
    """Fuel flow along the propeller law ``M_req = C_p/r_g^2 omega_e^2`` (5.48) [kg/s].

    ``m_f = (C_p/r_g^2 omega_e^3 + M_loss omega_e) / (H_LV ew)`` (the printed 5.48 lacks the
    ``omega_e`` of the loss term, see 4.16).  The test bed's engine drives the brake directly
    (``r_g = 1``, Table 5.3's C_p refers to the engine shaft).
    """
    sm = StaticModel(params, uncertainty)
    N = np.atleast_1d(np.asarray(N_e_rpm, float)) * RPM
    C = params.propeller.C_p / r_g**2
    return np.array([float(sm.fuel_flow(w, C * w * w)) for w in N])
