"""Air-path algebra of the virtual sensor (thesis Eqs. 2.8-2.18, 2.98-2.99), scalar and fast.

The compressor map is the plant's (:class:`lambda_model.compressor.CompressorMap`, MODEL I);
:class:`CompressorLookup` reads its tables with plain-float bilinear interpolation (a few µs
per sample instead of numpy's per-call overhead).  The duct/cooler loss form of Eq. 2.9 and the
ideal-gas density of Eq. 2.11 follow ``lambda_model.compressor`` (its documented correction of
the printed 2.11).

Examples
--------
>>> from lambda_model.parameters import load_parameters
>>> from lambda_model.compressor import CompressorMap
>>> p = load_parameters()
>>> cmap = CompressorMap.from_parameters(p)
>>> look = CompressorLookup(cmap)
>>> N = 30000 * 2 * 3.141592653589793 / 60
>>> m, eta, ok = look(1.3, N)
>>> abs(m - cmap.mass_flow(1.3, N)) < 1e-9
True
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "RPM",
    "CompressorLookup",
    "AirPathConstants",
    "compressor_pressure_ratio",
    "cooler_outlet_temperature",
    "charge_air_delay",
    "eta_v_prior",
]

RPM = 2.0 * math.pi / 60.0  # rad/s per rpm


class CompressorLookup:
    """Scalar MODEL I lookup ``(m_c, eta_is_c, in_map) = f(Pi_c, N_tc)`` on the plant's map.

    Parameters
    ----------
    cmap : lambda_model.compressor.CompressorMap
        The plant's compressor map (shared, not copied physics): the lookup is the plant's own
        C1-continuous :func:`lambda_model.kernel.comp_lookup` on ``cmap.packed``.

    Notes
    -----
    Outside the map the flow is clamped to the end of the speed line's stable branch (as
    ``CompressorMap.mass_flow_flagged``) and the flag is False.
    """

    def __init__(self, cmap):
        from lambda_model.kernel import comp_lookup

        self._lookup = comp_lookup
        self._T = cmap.packed
        self.cmap = cmap

    def __call__(self, Pi_c: float, N_tc: float) -> tuple[float, float, bool]:
        """Return ``(m_c [kg/s], eta_is_c [-], in_map)`` at ``Pi_c`` and ``N_tc`` [rad/s]."""
        m, e, ok = self._lookup(float(Pi_c), float(N_tc), self._T)
        return float(m), float(e), bool(ok)


class AirPathConstants:
    """Plain-float constants of the air path taken from a parameter set.

    Parameters
    ----------
    params : lambda_model.parameters.Parameters
        Parameter set (sections ``ambient``, ``gas``, ``engine``, ``intake``).
    """

    def __init__(self, params):
        a, g, e, i = params.ambient, params.gas, params.engine, params.intake
        self.p_amb, self.T_amb, self.T_w = a.p_amb, a.T_amb, a.T_w
        self.R_a, self.gamma_a, self.cp_a = g.R_a, g.gamma_a, g.cp_a
        self.ka = (g.gamma_a - 1.0) / g.gamma_a
        self.rho1 = a.p_amb / (g.R_a * a.T_amb)  # compressor inlet density (2.11)
        self.V_d, self.z = e.V_d, e.z
        self.V_im, self.A_duct, self.zeta, self.k_dac, self.c_ef = (
            i.V_im,
            i.A_duct,
            i.zeta_total,
            i.k_dac,
            i.c_ef,
        )
        self.L_ad, self.L_ac, self.A_ac = i.L_ad, i.L_ac, i.A_ac


def compressor_pressure_ratio(p_im: float, m_c: float, eta_c: float, k: AirPathConstants) -> float:
    """Compressor pressure ratio from the manifold pressure, Eqs. 2.9-2.11.

    ``Pi_c = (p_im + zeta 1/2 rho_3 c_3^2 + p_dac) / p_amb`` with ``c_3 = m_c / (rho_3 A_duct)``
    (2.10), ``rho_3`` the ideal-gas outlet density after a compression with efficiency
    ``eta_c`` (2.11) and the cooler drop ``p_dac = k_dac m_c^2``.

    Parameters
    ----------
    p_im : float
        Intake-manifold pressure [Pa].
    m_c : float
        Compressor flow [kg/s] (previous sample's, the loss terms are small).
    eta_c : float
        Compressor isentropic efficiency [-].
    k : AirPathConstants

    Returns
    -------
    float
        ``Pi_c`` [-].
    """
    eta = min(max(eta_c, 0.3), 0.95)
    Pi = max(p_im / k.p_amb, 0.5)
    rho3 = k.rho1 * Pi * eta / (Pi**k.ka - 1.0 + eta)  # (2.11)
    c3 = m_c / (rho3 * k.A_duct)  # (2.10)
    return (p_im + k.zeta * 0.5 * rho3 * c3 * c3 + k.k_dac * m_c * m_c) / k.p_amb  # (2.9)


def cooler_outlet_temperature(Pi_c: float, eta_c: float, m_c: float, k: AirPathConstants) -> tuple[float, float]:
    """Compressor outlet and air-cooler outlet temperatures, Eqs. 2.16-2.18.

    Returns
    -------
    T_c : float
        Compressor outlet temperature (2.16) [K].
    T_ac : float
        Cooler outlet temperature ``ef T_w + (1 - ef) T_c`` with ``ef = 1 - c m_c^2`` (2.17-2.18) [K].
    """
    eta = min(max(eta_c, 0.3), 0.95)
    T_c = k.T_amb + k.T_amb * (max(Pi_c, 0.5) ** k.ka - 1.0) / eta  # (2.16)
    ef = min(max(1.0 - k.c_ef * m_c * m_c, 0.0), 1.0)  # (2.17)
    return T_c, ef * k.T_w + (1.0 - ef) * T_c  # (2.18)


def charge_air_delay(p_im: float, Pi_c: float, eta_c: float, T_ac: float, m_c: float, k: AirPathConstants) -> float:
    """Transport delay compressor outlet -> manifold, ``tau_ad + tau_ac`` (Eqs. 2.98-2.99) [s].

    ``tau_ad = L_ad / c_3`` with ``c_3`` from 2.10; ``tau_ac = L_ac A_ac rho_av / m_c`` with
    ``rho_av`` the mean of the compressor-outlet density (2.11) and the cooler-outlet density
    ``p_im / (R_a T_ac)``.
    """
    m = max(m_c, 1e-3)
    eta = min(max(eta_c, 0.3), 0.95)
    Pi = max(Pi_c, 0.5)
    rho3 = k.rho1 * Pi * eta / (Pi**k.ka - 1.0 + eta)
    tau_ad = k.L_ad * rho3 * k.A_duct / m  # (2.98), c_3 = m / (rho_3 A)
    rho_av = 0.5 * (rho3 + p_im / (k.R_a * max(T_ac, 200.0)))
    tau_ac = k.L_ac * k.A_ac * rho_av / m  # (2.99)
    return tau_ad + tau_ac


def eta_v_prior(params):
    """Speed shape ``P(omega_e)`` of the volumetric efficiency (Eq. 2.15), a callable.

    The quadratic in ``N_e`` [krpm] through the parameter file's support points
    (``engine.eta_v_N_rpm``, ``engine.eta_v_values``); the observer identifies ``theta`` in
    ``eta_v = P(omega_e) theta``.

    Returns
    -------
    callable
        ``P(omega_e [rad/s]) -> float``.
    """
    nk = np.asarray(params.engine.eta_v_N_rpm, float) / 1000.0
    c2, c1, c0 = (float(c) for c in np.polyfit(nk, np.asarray(params.engine.eta_v_values, float), 2))

    def P(w_e: float) -> float:
        n = w_e / RPM / 1000.0
        return c0 + c1 * n + c2 * n * n

    return P
