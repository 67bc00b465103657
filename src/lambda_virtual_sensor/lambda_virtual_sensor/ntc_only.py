"""N_tc-only virtual lambda sensor for plants without a torque meter (thesis Sec. 4.5, 4.25-4.30).

Inputs ``N_e`` and ``N_tc`` only.  The static relations come from the plant library's Ch. 4
model (:class:`lambda_model.static.StaticModel`, nominal parameters, constant ``eta_v``):

* ``p_im = zeta(N_tc; N_e)`` and the air flow from the compressor/engine match (4.1-4.4, 4.26);
* the compressor power ``P_c(N_tc; N_e)`` of that match (4.8);
* the turbine power ``P_t(N_tc, m_f; N_e)`` with the exhaust manifold in steady state
  (``m_t = m_e + m_f``, ``T_ti = T_exh``, 4.6-4.7, 4.25-4.27).

They are tabulated once per engine-speed node (100 rpm apart, built lazily).  Online the
turbocharger power balance with the shaft's kinetic energy (4.28-4.29) is filtered to make the
derivative realisable (4.30)::

    H_fi[P_t] = H_df[1/2 J_tc omega_tc^2] + H_fi[P_c(N_tc; N_e)]

and ``P_t(H_fi N_tc, m_f; N_e) = H_fi[P_t]`` is inverted for the fuel flow; lambda is
``m_e / (m_f AFR_st)`` with the air flow at the filtered speed.  The filter (``tau_ntc``)
removes the noise of the derivative and delays the estimate (Fig. 4.4: "slow response").

Examples
--------
>>> from lambda_model.parameters import load_parameters
>>> est = NtcOnlyEstimator(load_parameters())
>>> e = est.update(0.0, N_e=167.55, N_tc=3149.2)
>>> bool(e.valid and 3.0 < e.lambda_ < 5.0)
True
"""

from __future__ import annotations

import math

import numpy as np

from lambda_virtual_sensor.air_path import RPM
from lambda_virtual_sensor.config import EstimatorConfig, validate_config
from lambda_virtual_sensor.estimate import Estimate, check_inputs
from lambda_virtual_sensor.filters import FilteredDerivative, LowPass

__all__ = ["NtcOnlyEstimator", "StaticTables"]

_NODE_RPM = 100.0


class StaticTables:
    """Lazily built Ch. 4 tables ``p_im, T_im, m_e, P_c (N_tc)`` and ``P_t(N_tc, m_f)`` per N_e node.

    Parameters
    ----------
    static_model : lambda_model.static.StaticModel
        Nominal static model.
    n_tc : int
        Turbocharger-speed grid points over the map's speed range.
    n_f : int
        Fuel-flow grid points from 0 to the full-load fuel flow.
    """

    def __init__(self, static_model, n_tc: int = 41, n_f: int = 21):
        self.sm = static_model
        lo, hi = static_model.cmap.speed_range
        self.N_tc = np.linspace(lo * 1.001, hi * 0.999, n_tc)
        self.n_f = n_f
        self._nodes: dict[int, dict] = {}

    def node(self, k: int) -> dict:
        """Tables of engine-speed node ``k`` (``N_e = k * 100 rpm``)."""
        tab = self._nodes.get(k)
        if tab is None:
            tab = self._build(k * _NODE_RPM * RPM)
            self._nodes[k] = tab
        return tab

    def _build(self, w_e: float) -> dict:
        from lambda_model.static import StaticError

        sm = self.sm
        p = sm.params
        n = len(self.N_tc)
        m_f_fl = (p.engine.M_full_load + sm.M_loss(w_e)) * w_e / (p.fuel.H_LV * sm.ew)
        m_f = np.linspace(0.0, m_f_fl, self.n_f)
        p_im = np.full(n, np.nan)
        T_im = np.full(n, np.nan)
        m_e = np.full(n, np.nan)
        P_c = np.full(n, np.nan)
        P_t = np.full((n, self.n_f), np.nan)
        for i, N in enumerate(self.N_tc):
            try:
                im = sm.intake_match(w_e, N)
            except StaticError:
                continue
            p_im[i], T_im[i], m_e[i], P_c[i] = im["p_im"], im["T_im"], im["m_e"], im["P_c"]
            for j, mf in enumerate(m_f):
                try:
                    p_em = sm.pi_t_flow(w_e, N, mf, im) * p.ambient.p_amb
                except StaticError:
                    continue
                T_em = sm.exhaust_temperature(mf, im["m_e"], im["T_im"], p_em, im["p_im"])
                P_t[i, j] = sm.turbine(p_em, T_em, N)["P_t"]
        return {"m_f": m_f, "p_im": p_im, "T_im": T_im, "m_e": m_e, "P_c": P_c, "P_t": P_t}

    def lookup(self, w_e: float, N_tc: float):
        """Interpolate the tables at ``(N_e, N_tc)``.

        Returns
        -------
        scalars : dict
            ``p_im, T_im, m_e, P_c`` at the point.
        m_f : ndarray
            The fuel grid [kg/s].
        P_t_row : ndarray
            Turbine power over that grid [W], made non-decreasing.
        ok : bool
            False outside the tabulated range.
        """
        x = w_e / RPM / _NODE_RPM
        k0 = int(math.floor(x))
        u = x - k0
        ok = True
        fy = (N_tc - self.N_tc[0]) / (self.N_tc[1] - self.N_tc[0])
        if fy < 0.0 or fy > len(self.N_tc) - 1.000001:
            ok = False
            fy = min(max(fy, 0.0), len(self.N_tc) - 1.000001)
        j = int(fy)
        v = fy - j
        out = {}
        rows = []
        mfs = []
        for kk, wgt in ((k0, 1.0 - u), (k0 + 1, u)):
            if wgt == 0.0 and kk != k0:
                continue
            tab = self.node(kk)
            for key in ("p_im", "T_im", "m_e", "P_c"):
                val = tab[key][j] * (1.0 - v) + tab[key][j + 1] * v
                out[key] = out.get(key, 0.0) + wgt * val
            rows.append((wgt, tab["P_t"][j] * (1.0 - v) + tab["P_t"][j + 1] * v))
            mfs.append(tab["m_f"])
        if len(rows) == 1:
            row, m_f = rows[0][1], mfs[0]
        else:  # fuel grids differ between nodes: interpolate the second onto the first
            m_f = mfs[0]
            row = rows[0][0] * rows[0][1] + rows[1][0] * np.interp(m_f, mfs[1], rows[1][1])
        if not all(math.isfinite(out[k]) for k in out) or not np.all(np.isfinite(row)):
            ok = False
        return out, m_f, np.maximum.accumulate(np.nan_to_num(row, nan=-np.inf)), ok


class NtcOnlyEstimator:
    """Virtual lambda from the turbocharger (and engine) speed only (thesis Sec. 4.5).

    Parameters
    ----------
    params : lambda_model.parameters.Parameters
        Nominal parameter set.
    config : EstimatorConfig, optional
        Uses ``tau_ntc``, ``m_f_min`` and ``lambda_max``.
    compressor_map : lambda_model.compressor.CompressorMap, optional
        Shared map.
    """

    name = "ntc_only"

    def __init__(self, params, config: EstimatorConfig | None = None, compressor_map=None, tables=None):
        from lambda_model.static import StaticModel

        cfg = config or EstimatorConfig()
        reasons = validate_config(cfg)
        if reasons:
            raise ValueError("; ".join(reasons))
        self.params = params
        self.config = cfg
        self.tables = tables or StaticTables(StaticModel(params, compressor_map=compressor_map))
        self._J = params.turbocharger.J_tc
        self._AFR = params.fuel.AFR_st
        self.reset()

    def reset(self) -> None:
        """Forget the filter states."""
        tau = self.config.tau_ntc
        self._t: float | None = None
        self._w_e = LowPass(tau)
        self._w_tc = LowPass(tau)
        self._P_c = LowPass(tau)
        self._dE = FilteredDerivative(tau)
        self._lam = math.nan
        self.last: Estimate | None = None

    def update(self, t: float, N_e: float, N_tc: float, p_im=None, T_e=None, T_im=None) -> Estimate:
        """Process one sample (``p_im``, ``T_e``, ``T_im`` are accepted and ignored).

        Parameters
        ----------
        t : float
            Sample time [s], strictly increasing.
        N_e, N_tc : float
            Engine and turbocharger speeds [rad/s].

        Returns
        -------
        Estimate
        """
        reason = check_inputs(self._t, t, N_e=N_e, N_tc=N_tc)
        if not reason and N_e < 300.0 * RPM:
            reason = f"engine not running: N_e = {N_e:.1f} rad/s"
        if reason:
            return Estimate(t=t, valid=False, reason=reason)
        self._t = t
        cfg = self.config
        now, _, _, ok_raw = self.tables.lookup(N_e, N_tc)
        if not ok_raw:
            return Estimate(t=t, valid=False, reason="operating point outside the static model's tables")
        w_e = self._w_e.update(t, N_e)
        w_tc = self._w_tc.update(t, N_tc)
        P_c = self._P_c.update(t, now["P_c"])  # H_fi[P_c(N_tc; N_e)]
        dE = self._dE.update(t, 0.5 * self._J * N_tc * N_tc)  # H_df[1/2 J omega^2]
        P_t = dE + P_c  # (4.30)
        sc, m_f_grid, row, ok = self.tables.lookup(w_e, w_tc)
        if not ok:
            return Estimate(t=t, valid=False, reason="operating point outside the static model's tables")
        if P_t <= row[0]:
            m_f = 0.0
        else:
            m_f = float(np.interp(P_t, row, m_f_grid))
        combustion = m_f >= cfg.m_f_min
        if combustion:
            lam = float(min(max(sc["m_e"] / (m_f * self._AFR), 0.0), cfg.lambda_max))
        else:
            lam = self._lam if math.isfinite(self._lam) else cfg.lambda_max
        self._lam = lam
        self.last = Estimate(
            t=t,
            valid=True,
            lambda_=lam,
            eta_v=self.tables.sm.eta_v(w_e),
            m_air=sc["m_e"],
            m_f=m_f,
            m_c=sc["m_e"],
            p_im=sc["p_im"],
            T_im=sc["T_im"],
            combustion=combustion,
            in_map=True,
            reason="" if combustion else "no combustion (fuel cut): lambda held",
        )
        return self.last
