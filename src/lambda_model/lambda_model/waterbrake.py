"""Water brake of the test bed: a fill-level plant under a PI torque loop (closed loop of Eq. 3.54).

The thesis gives the brake only as the closed loop ``G_wb = G K / (1 + G K)`` from the torque
set-point to the brake torque (3.54, printed with a sign typo), identified at the LME, and notes
that the loop becomes marginally stable near 500 N*m.  The numbers are not printed, so the
plant models the physics behind it (AVL Zoellner 9n 38F, Sec. 1.5):

* plant ``G``: the absorbed torque of a hydrodynamic brake grows with the square of the speed
  and with the water fill, ``M_wb = h * c_fill_max * omega_e * |omega_e|``; the fill fraction
  ``h`` follows the valve command ``u`` with a first-order lag ``tau_fill`` (valve + filling);
* controller ``K``: PI on the torque error, ``u = K_p e + K_i int(e) dt``, ``u`` clipped to
  [0, 1], the integral held while ``u`` saturates (anti-windup);
* set-point: from the input (steps, load profiles) or the propeller law ``C_p omega_e^2``
  (Table 5.3).

The marginal stability of the real loop near 500 N*m (un-modelled non-linearity of the brake) is
not reproduced; the loop here is well damped at every load.  :func:`closed_loop` gives the
linearised ``G_wb(s)`` at an operating speed, e.g. for the linear design models.
"""

from __future__ import annotations

__all__ = ["plant_gain", "closed_loop"]


def plant_gain(params, omega_e: float) -> float:
    """Return the static gain of the fill plant ``dM_wb/dh = c_fill_max omega_e^2`` [N*m per unit fill]."""
    return params.waterbrake.c_fill_max * omega_e * abs(omega_e)


def closed_loop(params, omega_e: float):
    """Linearised closed loop ``G_wb(s) = G K / (1 + G K)`` at a constant speed (3.54).

    ``G(s) = k / (tau_fill s + 1)`` with ``k = c_fill_max omega_e^2``, ``K(s) = K_p + K_i / s``.

    Parameters
    ----------
    params : lambda_model.parameters.Parameters
        Parameter set.
    omega_e : float
        Shaft speed [rad/s].

    Returns
    -------
    control.TransferFunction
        Set-point [N*m] -> brake torque [N*m]; unity DC gain.
    """
    import control

    wb = params.waterbrake
    k = plant_gain(params, omega_e)
    G = control.tf([k], [wb.tau_fill, 1.0])
    Kc = control.tf([wb.K_p, wb.K_i], [1.0, 0.0])
    return control.feedback(G * Kc, 1)
