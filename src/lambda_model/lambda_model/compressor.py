"""Centrifugal compressor map from first principles (thesis Sec. 2.2.6, Eqs. 2.22-2.56).

MODEL II, ``Pi_c(m_c, N_tc)``, is computed from the impeller geometry: ideal enthalpy rise
with slip (2.22-2.31), incidence (2.32-2.35), friction with Haaland's factor (2.36-2.39), jet-wake
mixing (2.40-2.41) and vane-less diffuser losses (2.42), corrected isentropic efficiency
(2.43-2.45), pressure ratio (2.46-2.49) with the inlet state (2.50-2.55).  It is tabulated on a
regular (N_tc, m_c) grid and inverted row by row on its stable (negative-slope) branch to MODEL I,
``m_c(Pi_c, N_tc)``, by linear interpolation, as the thesis does.  Points above the peak of a
speed line (surge side) or beyond the end of the table (high-flow side, where the efficiency has
fallen below ``eta_min_map``; choke is not modelled, as in the thesis) are outside the map and are
flagged, never silently extrapolated.

Deviations from the printed equations (documented, dimensionally necessary):

* 2.50 is ``T_1 = T_amb - c_1^2 / (2 c_pa)`` (the printed form lacks ``c_pa``).
* 2.11 is the ideal-gas density after a compression with efficiency eta:
  ``rho_3 = rho_1 Pi eta / (Pi^((gamma-1)/gamma) - 1 + eta)`` (the printed form is inverted).
* 2.40 uses the square of ``(1 - eps_wake - b*)/(1 - eps_wake)`` as in Gravdal & Egeland [11];
  the printed linear factor makes the loss negative for ``b* > 1 - eps_wake``.
* 2.42 needs the stagnation-pressure loss of the diffuser; it is closed with
  ``p_02 - p_03 = zeta_vld * rho_2 c_2^2 / 2`` and ``p_3 = p_03 - rho_3 c_3^2 / 2`` (2.55, c_3 from 2.10).

Examples
--------
>>> from lambda_model.parameters import load_parameters
>>> from lambda_model.compressor import CompressorMap
>>> cmap = CompressorMap.from_parameters(load_parameters())
>>> N = 30000 * 2 * 3.141592653589793 / 60          # rad/s
>>> m = cmap.mass_flow(1.3, N)                         # MODEL I, kg/s
>>> abs(cmap.pressure_ratio(m, N) - 1.3) < 1e-3        # MODEL II inverts it
True
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["CompressorMap", "OutOfMapError", "model2_pressure_ratio"]

_RPM = 2.0 * math.pi / 60.0


class OutOfMapError(ValueError):
    """An operating point lies outside the tabulated compressor map."""


def model2_pressure_ratio(m_c, N_tc, comp, gas, amb, A_duct: float, n_iter: int = 30):
    """Solve MODEL II: pressure ratio and efficiency for given flow and speed (2.22-2.55).

    Parameters
    ----------
    m_c : array_like
        Compressor mass flow [kg/s].
    N_tc : array_like
        Turbocharger speed [rad/s] (broadcast against ``m_c``).
    comp : lambda_model.parameters.Compressor
        Geometry and loss coefficients.
    gas : lambda_model.parameters.Gas
        Gas properties.
    amb : lambda_model.parameters.Ambient
        Inlet (engine-room) state.
    A_duct : float
        Outlet duct area [m^2] (2.10, c_3 in 2.55).
    n_iter : int
        Fixed-point iterations on the densities (converges in < 20).

    Returns
    -------
    Pi_c : ndarray
        Static outlet pressure over ambient pressure, ``p_3 / p_amb``.
    eta : ndarray
        Corrected isentropic efficiency (2.45).
    parts : dict
        Intermediate quantities (``dh_ideal``, ``dh_i``, ``dh_fil``, ``dh_mix``, ``dh_vld`` [J/kg]).
    """
    m = np.asarray(m_c, dtype=float)
    w = np.asarray(N_tc, dtype=float)
    m, w = np.broadcast_arrays(m, w)
    g = gas.gamma_a
    R = gas.R_a
    cp = gas.cp_a
    ex = g / (g - 1.0)
    p_amb, T_amb = amb.p_amb, amb.T_amb
    r2 = comp.D2 / 2.0
    r1 = math.sqrt((comp.D1_tip**2 + comp.D1_hub**2) / 8.0)  # rms inducer radius
    A1 = math.pi / 4.0 * (comp.D1_tip**2 - comp.D1_hub**2)
    U2 = w * r2  # (2.25)
    U1 = w * r1
    cot_b2 = 1.0 / math.tan(math.radians(comp.beta2_deg))
    cot_b1 = 1.0 / math.tan(math.radians(comp.beta1b_deg))
    sigma = comp.sigma_slip

    # --- inlet state (2.50-2.54), iterated on rho_1 (2.22)
    rho_amb = p_amb / (R * T_amb)
    rho1 = np.full_like(m, rho_amb)
    for _ in range(8):
        c1 = m / (rho1 * A1)  # (2.22)
        T1 = T_amb - 0.5 * c1**2 / cp  # (2.50)
        p1s = p_amb * (T1 / T_amb) ** ex  # (2.51)
        p1 = p1s - comp.zeta_in * 0.5 * rho1 * c1**2  # (2.52)
        rho1 = np.maximum(p1, 1.0) / (R * T1)  # (2.53)
    p01 = p1 + 0.5 * rho1 * c1**2  # (2.54)
    T01 = T_amb  # adiabatic intake: stagnation temperature conserved
    rho01 = p01 / (R * T01)

    # --- incidence loss (2.32-2.35), c_1a = c_1 (axial inflow, 2.34)
    dh_i = 0.5 * (U1 - cot_b1 * c1) ** 2

    # --- friction factor, Haaland (2.38) with Re = U_2 b_2 / nu (2.39)
    Re = np.maximum(U2 * comp.b2 / gas.nu_a, 1.0)
    f_i = (-1.8 * np.log10(6.9 / Re + (comp.eps_rough / 3.7) ** 1.1)) ** -2

    rho2 = rho01.copy()
    rho3 = rho01.copy()
    eta = np.full_like(m, 0.7)
    Pi0 = np.ones_like(m)
    for _ in range(n_iter):
        c2r = m / (rho2 * math.pi * comp.D2 * comp.b2)  # (2.23)
        c2tn = U2 - c2r * cot_b2  # (2.24), no slip
        dh_ideal = sigma * (U2**2 - U2 * c2r * cot_b2)  # (2.31)
        c2t_real = sigma * c2tn  # (2.26)
        c2sq = c2r**2 + c2t_real**2
        T02 = T01 + dh_ideal / cp
        T2 = np.maximum(T02 - 0.5 * c2sq / cp, 0.5 * T01)
        # friction (2.36-2.37) with the stagnation densities
        p02_est = p01 * np.maximum(1.0 + eta * dh_ideal / (cp * T01), 1e-6) ** ex
        rho02 = p02_est / (R * T02)
        w_b = m / (0.5 * (rho01 + rho02) * comp.A_av)  # (2.37)
        dh_fil = f_i * (comp.l_i / comp.D_i) * 0.5 * w_b**2  # (2.36)
        # jet-wake mixing (2.40-2.41)
        tan_a2 = c2r / np.maximum(sigma * U2, 1e-9)  # (2.41)
        wake = ((1.0 - comp.eps_wake - comp.b_star) / (1.0 - comp.eps_wake)) ** 2
        dh_mix = 1.0 / (1.0 + tan_a2**2) * wake * 0.5 * c2sq  # (2.40)
        # vane-less diffuser (2.42) with the stagnation pressures of the current iterate
        p03 = p01 * Pi0
        c3 = m / (rho3 * A_duct)  # (2.10)
        p3 = np.maximum(p03 - 0.5 * rho3 * c3**2, 1.0)  # (2.55)
        p02 = p03 + comp.zeta_vld * 0.5 * rho2 * c2sq
        kk = (g - 1.0) / g
        dh_vld = cp * T02 * ((p3 / p03) ** kk - (p3 / p02) ** kk)  # (2.42)
        dh_loss = dh_i + dh_fil + dh_mix + dh_vld  # (2.44)
        eta = (
            dh_ideal / np.where(dh_ideal + dh_loss > 0, dh_ideal + dh_loss, np.nan)
            - comp.d_eta_clearance
            - comp.d_eta_backflow
            - comp.d_eta_volute
        )  # (2.45)
        base = 1.0 + eta * dh_ideal / (T01 * cp)
        Pi0 = np.where(base > 0, np.abs(base) ** ex, np.nan)  # (2.49): p_03 / p_01
        # densities for the next iterate
        p2 = p02_est * (T2 / T02) ** ex
        rho2 = np.where(np.isfinite(p2), p2 / (R * T2), rho01)
        Pi_s = np.maximum(p3 / p1, 1e-3)
        eta_s = np.where(np.isfinite(eta) & (eta > 0.05), eta, 0.05)
        rho3 = rho1 * Pi_s * eta_s / (Pi_s ** ((g - 1.0) / g) - 1.0 + eta_s)  # (2.11), ideal gas
    p03 = p01 * Pi0
    c3 = m / (rho3 * A_duct)
    p3 = p03 - 0.5 * rho3 * c3**2
    Pi_c = p3 / p_amb
    parts = {"dh_ideal": dh_ideal, "dh_i": dh_i, "dh_fil": dh_fil, "dh_mix": dh_mix, "dh_vld": dh_vld}
    return Pi_c, eta, parts


@dataclass(frozen=True)
class _Tables:
    N_grid: np.ndarray  # rad/s, rows
    m_grid: np.ndarray  # kg/s, MODEL II columns
    Pi2: np.ndarray  # MODEL II Pi_c[N, m] (NaN outside the map)
    eta2: np.ndarray  # efficiency on the MODEL II grid
    Pi_grid: np.ndarray  # MODEL I columns
    m1: np.ndarray  # MODEL I m_c[N, Pi], clamped to the branch ends outside it
    eta1: np.ndarray  # efficiency on the MODEL I grid (clamped likewise)
    Pi_lo: np.ndarray  # per row: lowest Pi on the map (high-flow end)
    Pi_hi: np.ndarray  # per row: highest Pi (surge side, peak of the speed line)
    m_surge: np.ndarray  # per row: flow at the peak
    m_end: np.ndarray  # per row: flow at the high-flow end


class CompressorMap:
    """Tabulated compressor map, MODEL II ``Pi_c(m_c, N_tc)`` and MODEL I ``m_c(Pi_c, N_tc)``.

    Build it with :meth:`from_parameters` (tables cached per parameter set).  All speeds are
    in rad/s, flows in kg/s; the pressure ratio is ``p_3 / p_amb`` (static outlet pressure).

    Parameters
    ----------
    tables : _Tables
        Precomputed tables (use :meth:`from_parameters`).
    cp_a, gamma_a, T_amb : float
        For :meth:`outlet_temperature` (2.16) and :meth:`power` (2.56).
    """

    def __init__(self, tables: _Tables, cp_a: float, gamma_a: float, T_amb: float):
        self._t = tables
        self.cp_a = cp_a
        self.gamma_a = gamma_a
        self.T_amb = T_amb

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_parameters(cls, params, n_speed: int = 81, n_flow: int = 321, n_pi: int = 461) -> CompressorMap:
        """Build (or fetch from the cache) the map of a parameter set.

        Parameters
        ----------
        params : lambda_model.parameters.Parameters
            Parameter set (sections ``compressor``, ``gas``, ``ambient``, ``intake``).
        n_speed, n_flow, n_pi : int
            Grid sizes: speed rows, MODEL II flow columns, MODEL I pressure-ratio columns.

        Returns
        -------
        CompressorMap
        """
        tables = _build_tables(
            params.compressor, params.gas, params.ambient, params.intake.A_duct, n_speed, n_flow, n_pi
        )
        return cls(tables, params.gas.cp_a, params.gas.gamma_a, params.ambient.T_amb)

    # ------------------------------------------------------------------ ranges
    @property
    def speed_range(self) -> tuple[float, float]:
        """Tabulated turbocharger speed range ``(min, max)`` [rad/s]."""
        return float(self._t.N_grid[0]), float(self._t.N_grid[-1])

    @property
    def tables(self) -> _Tables:
        """The raw tables (read-only arrays; used by the plant's compiled kernel)."""
        return self._t

    def pressure_ratio_range(self, N_tc):
        """Return ``(Pi_lo, Pi_hi)`` of the map at speed ``N_tc`` [rad/s] (NaN outside the speed range)."""
        N = np.asarray(N_tc, dtype=float)
        inside = (N >= self._t.N_grid[0]) & (N <= self._t.N_grid[-1])
        lo = np.where(inside, np.interp(N, self._t.N_grid, self._t.Pi_lo), np.nan)
        hi = np.where(inside, np.interp(N, self._t.N_grid, self._t.Pi_hi), np.nan)
        return lo, hi

    def surge_flow(self, N_tc):
        """Flow at the peak of the speed line (surge side end of MODEL I) [kg/s]."""
        return np.interp(np.asarray(N_tc, dtype=float), self._t.N_grid, self._t.m_surge)

    def in_map(self, Pi_c, N_tc):
        """Boolean validity of MODEL I points ``(Pi_c, N_tc)``."""
        Pi = np.asarray(Pi_c, dtype=float)
        lo, hi = self.pressure_ratio_range(N_tc)
        with np.errstate(invalid="ignore"):
            return np.isfinite(Pi) & (Pi >= lo) & (Pi <= hi)

    # ------------------------------------------------------------------ MODEL II
    def pressure_ratio(self, m_c, N_tc, check: bool = True):
        """MODEL II: pressure ratio ``Pi_c(m_c, N_tc)`` by bilinear interpolation.

        Parameters
        ----------
        m_c : array_like
            Mass flow [kg/s].
        N_tc : array_like
            Speed [rad/s].
        check : bool
            Raise :class:`OutOfMapError` for points outside the map (else NaN there).

        Returns
        -------
        ndarray or float
        """
        Pi = self._bilinear2(self._t.Pi2, m_c, N_tc)
        return self._finish(Pi, check, "MODEL II point (m_c, N_tc) outside the compressor map")

    def efficiency(self, m_c, N_tc, check: bool = True):
        """Isentropic efficiency ``eta_is,c(m_c, N_tc)`` (2.45) on the MODEL II grid."""
        eta = self._bilinear2(self._t.eta2, m_c, N_tc)
        return self._finish(eta, check, "efficiency point (m_c, N_tc) outside the compressor map")

    # ------------------------------------------------------------------ MODEL I
    def mass_flow(self, Pi_c, N_tc, check: bool = True):
        """MODEL I: mass flow ``m_c(Pi_c, N_tc)`` on the stable branch.

        Parameters
        ----------
        Pi_c : array_like
            Pressure ratio ``p_3 / p_amb``.
        N_tc : array_like
            Speed [rad/s].
        check : bool
            True: raise :class:`OutOfMapError` if any point is outside the map.
            False: return NaN there.

        Returns
        -------
        ndarray or float
        """
        m, valid = self.mass_flow_flagged(Pi_c, N_tc)
        m = np.where(valid, m, np.nan)
        return self._finish(m, check, "MODEL I point (Pi_c, N_tc) outside the compressor map")

    def mass_flow_flagged(self, Pi_c, N_tc):
        """MODEL I with a validity flag instead of an error.

        Outside the map the flow is clamped to the nearest end of the speed line's stable
        branch (surge flow above it, high-flow end below it); the flag says so.

        Returns
        -------
        m_c : ndarray
            Flow [kg/s], finite for finite inputs.
        valid : ndarray of bool
            True inside the map.
        """
        Pi = np.asarray(Pi_c, dtype=float)
        N = np.asarray(N_tc, dtype=float)
        valid = self.in_map(Pi, N)
        m = self._bilinear1(self._t.m1, Pi, N)
        return m, valid

    def efficiency_at_pressure_ratio(self, Pi_c, N_tc):
        """Efficiency on the MODEL I grid, ``eta_is,c(m_c(Pi_c, N_tc), N_tc)`` (clamped like the flow)."""
        return self._bilinear1(self._t.eta1, np.asarray(Pi_c, float), np.asarray(N_tc, float))

    # ------------------------------------------------------------------ thermodynamics
    def outlet_temperature(self, Pi_c, eta):
        """Compressor outlet temperature ``T_c`` (2.16) [K]."""
        g = self.gamma_a
        return self.T_amb + self.T_amb * (np.asarray(Pi_c, float) ** ((g - 1.0) / g) - 1.0) / np.asarray(eta, float)

    def power(self, m_c, Pi_c, eta):
        """Compressor power ``P_c = m_c c_pa (T_c - T_amb)`` (2.56) [W]."""
        return np.asarray(m_c, float) * self.cp_a * (self.outlet_temperature(Pi_c, eta) - self.T_amb)

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _finish(x, check: bool, what: str):
        x = np.asarray(x, dtype=float)
        if check and not np.all(np.isfinite(x)):
            raise OutOfMapError(what)
        return float(x) if x.ndim == 0 else x

    def _bilinear2(self, table, m_c, N_tc):
        t = self._t
        m = np.asarray(m_c, dtype=float)
        N = np.asarray(N_tc, dtype=float)
        out_of_range = (N < t.N_grid[0]) | (N > t.N_grid[-1]) | (m < t.m_grid[0]) | (m > t.m_grid[-1])
        val = _bilinear(table, t.N_grid, t.m_grid, N, m)
        return np.where(out_of_range, np.nan, val)

    def _bilinear1(self, table, Pi, N):
        t = self._t
        Nc = np.clip(N, t.N_grid[0], t.N_grid[-1])
        Pic = np.clip(Pi, t.Pi_grid[0], t.Pi_grid[-1])
        return _bilinear(table, t.N_grid, t.Pi_grid, Nc, Pic)


def _bilinear(table, xg, yg, x, y):
    """Bilinear interpolation on a regular grid (x rows, y columns); NaN propagates."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    nx, ny = len(xg), len(yg)
    fx = np.clip((x - xg[0]) / (xg[1] - xg[0]), 0.0, nx - 1 - 1e-12)
    fy = np.clip((y - yg[0]) / (yg[1] - yg[0]), 0.0, ny - 1 - 1e-12)
    fx = np.where(np.isfinite(fx), fx, 0.0)
    fy = np.where(np.isfinite(fy), fy, 0.0)
    i = fx.astype(int)
    j = fy.astype(int)
    u = fx - i
    v = fy - j
    return (
        table[i, j] * (1 - u) * (1 - v)
        + table[i + 1, j] * u * (1 - v)
        + table[i, j + 1] * (1 - u) * v
        + table[i + 1, j + 1] * u * v
    )


@functools.lru_cache(maxsize=16)
def _build_tables(comp, gas, amb, A_duct, n_speed, n_flow, n_pi) -> _Tables:
    N_grid = np.linspace(comp.N_min_rpm, comp.N_max_rpm, n_speed) * _RPM
    m_grid = np.linspace(0.0, comp.m_max, n_flow)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # non-physical corners -> NaN
        Pi2, eta2, _ = model2_pressure_ratio(m_grid[None, :], N_grid[:, None], comp, gas, amb, A_duct)
    Pi_lo = np.empty(n_speed)
    Pi_hi = np.empty(n_speed)
    m_surge = np.empty(n_speed)
    m_end = np.empty(n_speed)
    valid2 = np.isfinite(Pi2) & np.isfinite(eta2) & (eta2 > 0)
    for k in range(n_speed):
        row = np.where(valid2[k], Pi2[k], -np.inf)
        ipk = int(np.argmax(row))
        # high-flow end: last point of the falling branch with eta above the map limit
        iend = ipk
        while (
            iend + 1 < n_flow
            and valid2[k, iend + 1]
            and eta2[k, iend + 1] >= comp.eta_min_map
            and Pi2[k, iend + 1] < Pi2[k, iend]
        ):
            iend += 1
        if iend == ipk:
            iend = min(ipk + 1, n_flow - 1)
        Pi_hi[k] = Pi2[k, ipk]
        Pi_lo[k] = Pi2[k, iend]
        m_surge[k] = m_grid[ipk]
        m_end[k] = m_grid[iend]
        # outside the stable branch the MODEL II table is marked invalid
        keep = np.zeros(n_flow, bool)
        keep[ipk : iend + 1] = True
        Pi2[k, ~keep & ~((np.arange(n_flow) < ipk) & valid2[k])] = np.nan
    eta2 = np.where(np.isfinite(Pi2), eta2, np.nan)
    Pi_grid = np.linspace(max(0.5, np.nanmin(Pi_lo) - 0.05), np.nanmax(Pi_hi) + 0.05, n_pi)
    m1 = np.empty((n_speed, n_pi))
    eta1 = np.empty((n_speed, n_pi))
    for k in range(n_speed):
        sl = slice(int(np.searchsorted(m_grid, m_surge[k])), int(np.searchsorted(m_grid, m_end[k])) + 1)
        Pi_b = Pi2[k, sl][::-1]  # increasing
        m_b = m_grid[sl][::-1]
        e_b = eta2[k, sl][::-1]
        m1[k] = np.interp(Pi_grid, Pi_b, m_b)  # clamps to the branch ends outside it
        eta1[k] = np.interp(Pi_grid, Pi_b, e_b)
    return _Tables(N_grid, m_grid, Pi2, eta2, Pi_grid, m1, eta1, Pi_lo, Pi_hi, m_surge, m_end)
