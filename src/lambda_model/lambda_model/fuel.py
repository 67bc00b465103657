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


def afr_stoichiometric(
    carbon_pct: float, hydrogen_pct: float, M_C: float = 12.011, M_H: float = 1.008
) -> float:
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
