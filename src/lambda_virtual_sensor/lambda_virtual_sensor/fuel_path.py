"""Fuel path and cycle delays of the virtual sensor (thesis Eqs. 2.82-2.90, 2.95-2.101).

Examples
--------
>>> from lambda_model.parameters import load_parameters
>>> w = WillansModel.from_parameters(load_parameters())
>>> w_e = 1600 * 2 * 3.141592653589793 / 60
>>> m_f = w.fuel_flow(w_e, 300.0)            # steady state (4.16)
>>> abs(w.torque(w_e, m_f) - 300.0) < 1e-9   # Willans (2.79) inverts it
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["WillansModel", "injection_delay", "cycle_delay", "induction_delay"]


@dataclass(frozen=True)
class WillansModel:
    """Willans engine model ``M_e = ew m_f H_LV / omega_e - M_loss(omega_e)`` (2.79, 2.84).

    Parameters
    ----------
    ew : float
        Thermodynamic efficiency ``e_w`` [-] (nominal: the estimator does not know delta_ew).
    p_ml : float
        Loss mean effective pressure at the reference piston speed [Pa].
    k_pml : float
        Share of ``p_ml`` growing with ``c_m^2`` (speed dependency of 2.84).
    c_m_ref : float
        Reference mean piston speed ``S omega / pi`` (2.83) [m/s].
    V_d : float
        Displacement [m^3] (2.80-2.82).
    stroke : float
        Stroke ``S`` [m].
    H_LV : float
        Lower calorific value [J/kg].
    """

    ew: float
    p_ml: float
    k_pml: float
    c_m_ref: float
    V_d: float
    stroke: float
    H_LV: float

    @classmethod
    def from_parameters(cls, params) -> WillansModel:
        """Nominal Willans model of a parameter set (sections ``willans``, ``engine``, ``fuel``)."""
        w, e = params.willans, params.engine
        return cls(
            ew=w.ew,
            p_ml=w.p_ml,
            k_pml=w.k_pml_cm2,
            c_m_ref=e.stroke * w.N_ref_rpm * (2.0 * math.pi / 60.0) / math.pi,
            V_d=e.V_d,
            stroke=e.stroke,
            H_LV=params.fuel.H_LV,
        )

    def m_loss(self, w_e: float) -> float:
        """Loss torque ``M_loss = V_d p_ml(c_m) / (4 pi)`` (2.82-2.83) [N*m]."""
        r = self.stroke * w_e / math.pi / self.c_m_ref
        p_ml = self.p_ml * (1.0 - self.k_pml + self.k_pml * r * r)
        return p_ml * self.V_d / (4.0 * math.pi)

    def torque(self, w_e: float, m_f: float) -> float:
        """Engine torque of a burning fuel flow (2.79) [N*m]."""
        w = max(w_e, 1.0)
        return self.ew * m_f * self.H_LV / w - self.m_loss(w)

    def fuel_flow(self, w_e: float, M_e: float, dw_e: float = 0.0, tau_inj: float = 0.0, J_w: float = 0.0) -> float:
        """Inverse Willans fuel estimate, Eq. 2.90 (2.86 for ``dw_e = 0``) [kg/s].

        ``m_f = (omega + domega/dt tau_inj) (M_e + J_w domega/dt + M_loss) / (H_LV ew)``

        Parameters
        ----------
        w_e : float
            Engine speed [rad/s].
        M_e : float
            Measured torque [N*m].
        dw_e : float
            Filtered engine acceleration [rad/s^2] (2.88-2.89).
        tau_inj : float
            Injection -> power-cycle delay [s] (2.85).
        J_w : float
            Inertia between the crank and the torque measurement [kg m^2] (2.88): 0 when the
            measured torque is the engine torque (the contract's ``T_e``), the shaft inertia when
            it is measured at the brake.

        Returns
        -------
        float
            Injected fuel flow (may be negative for a motored engine; the caller clips) [kg/s].
        """
        w = max(w_e, 1.0)
        return (w + dw_e * tau_inj) * (M_e + J_w * dw_e + self.m_loss(w)) / (self.H_LV * self.ew)


def injection_delay(w_e: float, inj_to_pc_deg: float) -> float:
    """Injection -> power-cycle delay ``tau_inj->PC`` (2.85) from a crank angle [s]."""
    return math.radians(inj_to_pc_deg) / max(abs(w_e), 1.0)


def cycle_delay(w_e: float) -> float:
    """Induction -> exhaust delay ``tau_ieg`` of 540 deg crank (2.95-2.96, 2.100) [s]."""
    return 3.0 * math.pi / max(abs(w_e), 1.0)


def induction_delay(w_e: float, z: int) -> float:
    """Manifold outlet -> induction delay ``tau_inl->ind = (3/2) / (n_e z)`` (2.101), ``n_e`` in rev/s [s]."""
    return 1.5 / (max(abs(w_e), 1.0) / (2.0 * math.pi) * z)
