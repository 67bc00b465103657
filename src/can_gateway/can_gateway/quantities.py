"""Map between DBC signals and the test bed's physical quantities (SI, thesis names).

Every received quantity is one DBC signal (optionally qualified by a status signal) and a linear
conversion from the DBC's unit to SI; two conversions need state: engine torque through the
engine reference torque (J1939 SPN 544) and the absolute intake pressure through the barometric
pressure (SPN 102 is gauge).

=========  =======  ===============================================  ===================
key        unit     DBC message.signal                               conversion
=========  =======  ===============================================  ===================
N_e        rad/s    EEC1.EngSpeed (SPN 190)                          rpm * pi/30
T_e        N*m      EEC1.ActualEngPercentTorque (+HighRes, 513/4154) % / 100 * T_ref
p_amb      Pa       AMB.BarometricPress (SPN 108)                    kPa * 1000
p_im       Pa       IC1.EngIntakeManifold1Press (SPN 102, gauge)     kPa * 1000 + p_amb
T_im       K        IC1.EngIntakeManifold1Temp (SPN 105)             degC + 273.15
N_tc       rad/s    TC.EngTurbo1Speed (SPN 103)                      rpm * pi/30
NOx        ppm      AT1IG1.AftrtrtmntIntakeNOx (SPN 3216)            1
O2         %        AT1IG1.AftrtrtmntIntakePrcntO2 (SPN 3217)        1
lambda     1        LAMBDA_ANALYSER.Lambda                           1
opacity    %        OPACITY_METER.Opacity                            1
T_em       N*m      EM_FEEDBACK.EmTorque                             1
N_em       rad/s    EM_FEEDBACK.EmSpeed                              rpm * pi/30
M_wb       N*m      WB_ACTUAL.WbTorque                               1
N_wb       rad/s    WB_ACTUAL.WbSpeed                                rpm * pi/30
=========  =======  ===============================================  ===================

Commands sent by the gateway: ``cmd`` [V] (EM_COMMAND.EmCommand) and ``M_req`` [N*m]
(WB_SETPOINT.WbTorqueSetpoint).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "Quantity",
    "QUANTITIES",
    "COMMANDS",
    "RPM_TO_RAD_S",
    "DEFAULT_REFERENCE_TORQUE",
    "DEFAULT_BAROMETRIC_PRESSURE",
    "DEFAULT_SOURCE_ADDRESS",
    "T_E_MESSAGE",
    "T_E_FRACTION_SIGNAL",
    "quantity",
]

#: rpm -> rad/s.
RPM_TO_RAD_S = math.pi / 30.0

#: Engine reference torque T_ref [N*m] (J1939 SPN 544) assumed when none is configured: the rated
#: torque of the CAT 3176B, 448 kW at 2300 rpm.  Set the ECU's SPN 544 value on the bench.
DEFAULT_REFERENCE_TORQUE = 448e3 / (2300 * RPM_TO_RAD_S)

#: Barometric pressure [Pa] used for the absolute p_im until an AMB frame arrives.
DEFAULT_BAROMETRIC_PRESSURE = 101325.0

#: J1939 source address of the gateway's own frames (EM command, brake set-point).
DEFAULT_SOURCE_ADDRESS = 0x80

T_E_MESSAGE = "EEC1"
T_E_FRACTION_SIGNAL = "ActlEngPrcntTorqueHighRes"


@dataclass(frozen=True)
class Quantity:
    """One physical quantity carried by a DBC signal.

    Parameters
    ----------
    key : str
        Thesis name (``N_e``, ``p_im``, ...).
    unit : str
        SI unit of the quantity.
    message, signal : str
        DBC message and signal names.
    gain, bias : float
        SI value = gain * DBC value + bias (state-dependent gains are applied by the decoder).
    qualifier : str or None
        2-bit status signal of the same message: 00 not valid, 01 valid, 10 error,
        11 not available (the value is then used as is).
    """

    key: str
    unit: str
    message: str
    signal: str
    gain: float = 1.0
    bias: float = 0.0
    qualifier: str | None = None


QUANTITIES: tuple[Quantity, ...] = (
    Quantity("N_e", "rad/s", "EEC1", "EngSpeed", RPM_TO_RAD_S),
    Quantity("T_e", "N*m", "EEC1", "ActualEngPercentTorque"),  # gain = T_ref / 100 (decoder)
    Quantity("p_amb", "Pa", "AMB", "BarometricPress", 1000.0),
    Quantity("p_im", "Pa", "IC1", "EngIntakeManifold1Press", 1000.0),  # bias = p_amb (decoder)
    Quantity("T_im", "K", "IC1", "EngIntakeManifold1Temp", 1.0, 273.15),
    Quantity("N_tc", "rad/s", "TC", "EngTurbo1Speed", RPM_TO_RAD_S),
    Quantity("NOx", "ppm", "AT1IG1", "AftrtrtmntIntakeNOx", qualifier="AftrtrtmntIntakeNOxReadingStable"),
    Quantity("O2", "%", "AT1IG1", "AftrtrtmntIntakePrcntO2", qualifier="AftrtrtmntIntakeO2ReadingStable"),
    Quantity("lambda", "1", "LAMBDA_ANALYSER", "Lambda", qualifier="LambdaStatus"),
    Quantity("opacity", "%", "OPACITY_METER", "Opacity", qualifier="OpacityStatus"),
    Quantity("T_em", "N*m", "EM_FEEDBACK", "EmTorque"),
    Quantity("N_em", "rad/s", "EM_FEEDBACK", "EmSpeed", RPM_TO_RAD_S),
    Quantity("M_wb", "N*m", "WB_ACTUAL", "WbTorque"),
    Quantity("N_wb", "rad/s", "WB_ACTUAL", "WbSpeed", RPM_TO_RAD_S),
)

#: Commands: key -> (DBC message, value signal, counter signal, enable signal or None).
COMMANDS: dict[str, tuple[str, str, str, str | None]] = {
    "cmd": ("EM_COMMAND", "EmCommand", "EmCommandCounter", "EmEnable"),
    "M_req": ("WB_SETPOINT", "WbTorqueSetpoint", "WbSetpointCounter", None),
}

_BY_KEY = {q.key: q for q in QUANTITIES}


def quantity(key: str) -> Quantity:
    """Return the :class:`Quantity` called ``key`` (KeyError naming the known keys)."""
    try:
        return _BY_KEY[key]
    except KeyError:
        raise KeyError(f"unknown quantity {key!r}; known: {sorted(_BY_KEY)}") from None
