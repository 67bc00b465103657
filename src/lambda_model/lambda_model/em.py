"""Electric motor of the hybrid test bed: the identified G_elm(s) of Eq. 3.48.

``G_elm(s) = (1485.7 s + 7345.2) / (s^3 + 3.1475 s^2 + 6.6877 s + 3.0062)`` maps the frequency-
inverter command [V] to the EM torque on the common shaft [N*m] (DC gain 2443 N*m/V, so 0.041 V
gives 100 N*m, Sec. 5.7).  In the plant its output is limited by the rating: ``|M_em| <=
min(M_rated, P_rated / omega_e)``.

An identified model replaces Eq. 3.48 through the parameter file: ``em.model_file`` names an
``identify`` ``model.yaml`` (3 poles, at most 1 zero, no delay) whose coefficients the loader
writes into ``em.num``/``em.den`` (:mod:`lambda_model.parameters`), so every function here, the
kernel's discretised G_elm and the linearisation use it.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

__all__ = ["g_elm", "g_elm_ss", "dc_gain", "hankel_singular_values", "discretise", "torque_limit"]


def g_elm(params):
    """G_elm (3.48) as a ``control.TransferFunction`` (command [V] -> torque [N*m])."""
    import control

    return control.tf(list(params.em.num), list(params.em.den))


def g_elm_ss(params):
    """Controllable-canonical state-space matrices ``(A, B, C, D)`` of G_elm."""
    num = np.asarray(params.em.num, float)
    den = np.asarray(params.em.den, float)
    num = num / den[0]
    den = den / den[0]
    n = len(den) - 1
    A = np.zeros((n, n))
    A[0, :] = -den[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = np.zeros((1, n))
    C[0, n - len(num) :] = num
    D = np.zeros((1, 1))
    return A, B, C, D


def dc_gain(params) -> float:
    """Steady-state gain of G_elm [N*m/V] (7345.2 / 3.0062 = 2443.3)."""
    return float(params.em.num[-1] / params.em.den[-1])


def hankel_singular_values(params) -> np.ndarray:
    """Hankel singular values of G_elm (Table 3.1: 1440, 294, 73), descending.

    Computed from the controllability and observability Gramians (scipy Lyapunov solver).
    """
    A, B, C, _ = g_elm_ss(params)
    Wc = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    Wo = scipy.linalg.solve_continuous_lyapunov(A.T, -C.T @ C)
    ev = np.linalg.eigvals(Wc @ Wo)
    return np.sort(np.sqrt(np.abs(ev.real)))[::-1]


def discretise(params, dt: float) -> np.ndarray:
    """Zero-order-hold discretisation of G_elm packed for the kernel: Ad (9), Bd (3), C (3), D (1)."""
    A, B, C, D = g_elm_ss(params)
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A * dt
    M[:n, n:] = B * dt
    E = scipy.linalg.expm(M)
    Ad, Bd = E[:n, :n], E[:n, n:]
    return np.concatenate([Ad.ravel(), Bd.ravel(), C.ravel(), D.ravel()]).astype(np.float64)


def torque_limit(params, omega_e: float) -> float:
    """EM torque limit ``min(M_rated, P_rated / |omega_e|)`` [N*m]."""
    return float(min(params.em.M_rated, params.em.P_rated / max(abs(omega_e), 1.0)))
