"""Adaptive intake-manifold observer for the volumetric efficiency (thesis Eqs. 2.57-2.76).

Plant (2.21): ``dp_im/dt = b u - a(t) theta p_im`` with ``u = m_c T_ac`` [kg K/s],
``b = gamma_a R_a / V_im`` and ``a(t) = gamma_a V_d N_e P(omega_e) / (120 V_im)`` (``N_e`` in
rpm), ``eta_v = P(omega_e) theta`` (2.15).

* Identifier with output-error feedback (2.68):
  ``dp_hat/dt = -a theta_hat p_im + b u + g_p (p_im - p_hat)``; integrated exactly over each
  step for inputs held (stable for any step length).
* Filtered regressor (2.71): ``phi = -H_fi(a p_im)`` with ``H_fi = omega_f / (s + omega_f)``.
* Implementable identification error (2.74): ``eps = (H_fd + g_p H_fi)(p_im - p_hat)`` with
  ``H_fd = s H_fi``; for a slowly varying ``theta_hat`` it equals ``phi (theta - theta_hat)``.
* Least squares with projection and covariance resetting (2.75-2.76), on the regressor
  normalised by ``phi_n = gamma_a V_d N_ref P p_amb / (120 V_im)``:
  ``dtheta/dt = (Gamma + P) phi eps``, ``dP/dt = -P^2 phi^2`` inside ``S_eta``; both frozen when
  the update would leave ``eta_v in [eta_v_min, eta_v_max]`` (the estimate is put on the
  boundary); ``P`` is reset to ``P0`` when it falls below ``P_min``.

Deviation: the printed 2.76 lacks the minus sign of the least-squares covariance update
(``dP/dt = -P phi phi^T P``); with the printed sign ``P`` would grow without bound and
covariance resetting would be pointless.

Examples
--------
>>> obs = EtaVObserver(b=23.6, a_scale=10.0, eta_v0=0.7)
>>> t, p = 0.0, 1.5e5
>>> for k in range(2000):                 # true eta_v 0.9: u chosen so that dp/dt = 0
...     est = obs.update(k * 0.01, p, u=10.0 * 0.9 * p / 23.6, a=10.0, P_w=1.0)
>>> abs(obs.eta_v - 0.9) < 1e-3
True
"""

from __future__ import annotations

import math

__all__ = ["EtaVObserver"]


class EtaVObserver:
    """Identifier + least-squares adaptation of ``theta`` (``eta_v = P(omega) theta``).

    Parameters
    ----------
    b : float
        ``gamma_a R_a / V_im`` [J/(kg K m^3)] (2.19).
    a_scale : float
        Normalisation of ``a`` [1/s]: ``a`` at the reference speed with ``theta P = 1``; the
        regressor is divided by ``a_scale * p_scale``.
    p_scale : float
        Pressure normalisation [Pa] (ambient pressure).
    g_p, omega_f, gamma, P0, P_min, eta_v_min, eta_v_max, eta_v0 : float
        See :class:`lambda_virtual_sensor.config.EstimatorConfig`.
    max_step : float
        Longest step used for the adaptation [s]; longer gaps are treated as this long.
    """

    def __init__(
        self,
        b: float,
        a_scale: float,
        p_scale: float = 1.0e5,
        g_p: float = 20.0,
        omega_f: float = 20.0,
        gamma: float = 0.5,
        P0: float = 2.0,
        P_min: float = 0.2,
        eta_v_min: float = 0.5,
        eta_v_max: float = 1.1,
        eta_v0: float = 0.9,
        max_step: float = 0.05,
    ):
        if not eta_v_min < eta_v_max:
            raise ValueError(f"eta_v_min: value {eta_v_min} must be below eta_v_max = {eta_v_max}")
        self.b = float(b)
        self.phi_n = float(a_scale) * float(p_scale)
        self.g_p, self.omega_f = float(g_p), float(omega_f)
        self.gamma, self.P0, self.P_min = float(gamma), float(P0), float(P_min)
        self.eta_v_min, self.eta_v_max = float(eta_v_min), float(eta_v_max)
        self.eta_v0 = min(max(float(eta_v0), self.eta_v_min), self.eta_v_max)
        self.max_step = float(max_step)
        self.reset()

    def reset(self) -> None:
        """Back to the initial estimate; the next sample initialises the identifier."""
        self.theta = None  # set from eta_v0 and P(omega) at the first sample
        self.P = self.P0
        self.eta_v = self.eta_v0
        self.p_hat = None
        self._t = None
        self._phi_f = 0.0  # H_fi(a p)
        self._e_f = 0.0  # H_fi(e)
        self.eps = 0.0
        self.phi = 0.0
        self.resets = 0
        self.projected = False

    def update(self, t: float, p_im: float, u: float, a: float, P_w: float) -> float:
        """Advance to sample time ``t`` and return the volumetric-efficiency estimate.

        Parameters
        ----------
        t : float
            Sample time [s] (strictly increasing; the caller checks).
        p_im : float
            Measured manifold pressure [Pa].
        u : float
            ``m_c T_ac`` arriving at the manifold [kg K/s].
        a : float
            ``gamma_a V_d N_e P(omega_e) / (120 V_im)`` [1/s] (``theta = 1``).
        P_w : float
            Speed shape ``P(omega_e)`` [-] (to map ``theta`` to ``eta_v``).

        Returns
        -------
        float
            ``eta_v = P(omega_e) theta_hat``, always within ``[eta_v_min, eta_v_max]``.
        """
        if self.theta is None:
            self.theta = self.eta_v0 / P_w
        if self.p_hat is None or self._t is None:
            self.p_hat = p_im
            self._phi_f = a * p_im
            self._e_f = 0.0
            self._t = t
            self.eta_v = min(max(P_w * self.theta, self.eta_v_min), self.eta_v_max)
            return self.eta_v
        h = t - self._t
        self._t = t
        if h <= 0.0:
            return self.eta_v
        # identifier (2.68), exact for inputs held over the step
        g = self.g_p
        drive = self.b * u - a * p_im * self.theta
        k = math.exp(-g * h)
        self.p_hat = self.p_hat * k + (1.0 - k) * (p_im + drive / g)
        e = p_im - self.p_hat
        # filters (2.70-2.74): H_fi by exact ZOH, H_fd e = omega_f (e - H_fi e)
        kf = 1.0 - math.exp(-self.omega_f * h)
        self._phi_f += kf * (a * p_im - self._phi_f)
        self._e_f += kf * (e - self._e_f)
        eps = self.omega_f * (e - self._e_f) + g * self._e_f  # (2.74)
        phi = -self._phi_f  # (2.71)
        phin = phi / self.phi_n
        epsn = eps / self.phi_n
        self.eps, self.phi = eps, phi
        # least squares with projection (2.75-2.76); step bounded so that one update never
        # overshoots the instantaneous LS solution
        hs = min(h, self.max_step)
        gain = min((self.gamma + self.P) * phin * phin * hs, 1.0)
        theta_new = self.theta + (gain * epsn / phin if phin != 0.0 else 0.0)
        eta_new = P_w * theta_new
        self.projected = not (self.eta_v_min <= eta_new <= self.eta_v_max)
        if self.projected:
            eta_new = min(max(eta_new, self.eta_v_min), self.eta_v_max)
            self.theta = eta_new / P_w  # on the boundary of S_eta; P frozen
        else:
            self.theta = theta_new
            self.P = self.P / (1.0 + self.P * phin * phin * hs)  # exact solution of dP/dt = -P^2 phi^2
            if self.P < self.P_min:  # covariance resetting
                self.P = self.P0
                self.resets += 1
        self.eta_v = eta_new
        return self.eta_v
