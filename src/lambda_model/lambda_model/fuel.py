"""Stoichiometry of the test-bed fuel (thesis Sec. 2.4.1, Table 2.1)."""

from __future__ import annotations

__all__ = ["fuel_composition", "afr_stoichiometric"]


def fuel_composition(carbon_pct: float, hydrogen_pct: float, M_C: float = 12.011, M_H: float = 1.008):
    """Return ``(a, b, y)`` of the fuel C_aH_b per kg of fuel (Eqs. 2.91-2.92).

    Parameters
    ----------
    carbon_pct, hydrogen_pct : float
        Mass fractions of carbon and hydrogen [%] (Table 2.1: 86.624, 13.37).
    M_C, M_H : float
        Molar masses [kg/kmol].

    Returns
    -------
    a : float
        kmol C per kg fuel (2.91).
    b : float
        kmol H per kg fuel (2.92).
    y : float
        Hydrogen-to-carbon ratio b/a.
    """
    a = carbon_pct / 100.0 / M_C
    b = hydrogen_pct / 100.0 / M_H
    return a, b, b / a


def afr_stoichiometric(carbon_pct: float, hydrogen_pct: float, M_C: float = 12.011, M_H: float = 1.008) -> float:
    """Stoichiometric air-to-fuel ratio AFR_st (Eq. 2.93).

    ``AFR_st = 34.56 (4 + y) / (12.011 + 1.008 y)`` with ``y = b/a`` from the fuel analysis;
    Table 2.1 gives 14.554.

    Parameters
    ----------
    carbon_pct, hydrogen_pct : float
        Mass fractions [%].
    M_C, M_H : float
        Molar masses [kg/kmol].

    Returns
    -------
    float
        AFR_st [kg air / kg fuel].

    Examples
    --------
    >>> round(afr_stoichiometric(86.624, 13.37), 2)
    14.55
    """
    _, _, y = fuel_composition(carbon_pct, hydrogen_pct, M_C, M_H)
    return 34.56 * (4.0 + y) / (M_C + M_H * y)


def o2_volume_fraction(lam, carbon_pct: float, hydrogen_pct: float, M_C: float = 12.011, M_H: float = 1.008):
    """Oxygen mole (volume) fraction of the wet exhaust of a lean C_aH_b flame at ``lam``.

    Per kg of fuel the products are ``a`` CO2, ``b/2`` H2O, ``(lam - 1)(a + b/4)`` O2 and
    ``3.76 lam (a + b/4)`` N2 (air as 21 % O2 / 79 % N2), so the fraction rises from 0 at
    ``lam = 1`` to 0.21 for pure air (``lam -> inf``).

    Parameters
    ----------
    lam : float or array_like
        Lambda of the exhaust gas (>= 1 for a meaningful result; clipped at 1).
    carbon_pct, hydrogen_pct : float
        Fuel mass fractions [%] (Table 2.1).
    M_C, M_H : float
        Molar masses [kg/kmol].

    Returns
    -------
    float or ndarray
        O2 mole fraction [-] (multiply by 100 for vol-%).
    """
    import numpy as np

    a, b, _ = fuel_composition(carbon_pct, hydrogen_pct, M_C, M_H)
    o = a + b / 4.0  # kmol O2 per kg fuel at stoichiometry
    L = np.maximum(np.asarray(lam, dtype=float), 1.0)
    x = (L - 1.0) * o / (a + b / 2.0 + (L - 1.0) * o + 3.76 * L * o)
    return float(x) if x.ndim == 0 else x
