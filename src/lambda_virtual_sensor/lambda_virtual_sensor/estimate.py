"""The result of one estimator sample (shared by both virtual sensors)."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Estimate", "check_inputs"]


@dataclass(frozen=True)
class Estimate:
    """One virtual-sensor sample.

    Attributes
    ----------
    t : float
        Sample time [s].
    valid : bool
        False: the inputs were rejected (``reason`` says why); the numbers must not be used.
    lambda_ : float
        In-cylinder lambda estimate [-] (NaN when invalid).
    eta_v : float
        Volumetric efficiency estimate [-] (N_tc-only: the nominal value it assumes).
    m_air : float
        Cylinder air flow ``m_e`` [kg/s].
    m_f : float
        Injected fuel flow estimate [kg/s] (>= 0).
    m_c : float
        Compressor flow from the map [kg/s].
    p_im : float
        Manifold pressure used [Pa] (N_tc-only: the estimate of 4.26).
    T_im : float
        Manifold temperature used [K].
    combustion : bool
        False while the fuel estimate is below ``m_f_min`` (lambda of the last charge is held).
    in_map : bool
        The compressor operating point lies on the map.
    reason : str
        Why the sample is invalid or degraded ("" when fine).
    """

    t: float
    valid: bool
    lambda_: float = math.nan
    eta_v: float = math.nan
    m_air: float = math.nan
    m_f: float = math.nan
    m_c: float = math.nan
    p_im: float = math.nan
    T_im: float = math.nan
    combustion: bool = True
    in_map: bool = True
    reason: str = ""


def check_inputs(t_last: float | None, t: float, **values) -> str:
    """Return why a sample is unusable ("" if it is fine).

    Non-finite values (None allowed only where the caller passes none), a time that does not
    increase, and a non-positive engine speed, pressure or temperature are rejected.
    """
    if not (isinstance(t, int | float) and math.isfinite(t)):
        return f"non-finite time t = {t!r}"
    if t_last is not None and t <= t_last:
        return f"out-of-order sample: t = {t!r} <= last t = {t_last!r}"
    for name, v in values.items():
        if v is None:
            continue
        if not (isinstance(v, int | float) and math.isfinite(v)):
            return f"non-finite input {name} = {v!r}"
    for name in ("N_e", "N_tc", "p_im", "T_im"):
        v = values.get(name)
        if v is not None and v <= 0.0:
            return f"input {name} = {v!r} must be > 0"
    return ""
