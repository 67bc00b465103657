"""Test-bed emulator core: the test bed's sensors and actuators as CAN frames of the project DBC.

A simulator (``lambda_plant_sim``) hands its sensor values as a dict of SI quantities to
:class:`TestbedEmulator` and gets back the frames the real ECU, analysers, EM inverter and water
brake would send, each at its DBC cycle time; the gateway's command frames (EM command, brake
set-point) are decoded back into SI.  :class:`CanTestbedPort` attaches an emulator to a
python-can bus (``virtual`` for SIL over CAN in one process).  No ROS import.

Sensor keys (all optional; a missing or non-finite key is sent as J1939 "not available"):

==========  =======  =====================================================
key         unit     frame
==========  =======  =====================================================
N_e         rad/s    EEC1 engine speed (SPN 190)
T_e         N*m      EEC1 actual percent torque (SPN 513 + SPN 4154) via T_ref
N_tc        rad/s    TC turbocharger speed (SPN 103)
p_im        Pa       IC1 intake-manifold pressure, absolute (sent as gauge, SPN 102)
T_im        K        IC1 intake-manifold temperature (SPN 105)
p_amb       Pa       AMB barometric pressure (SPN 108); emulator default if missing
lambda      1        LAMBDA_ANALYSER
NOx         ppm      AT1IG1 (SPN 3216)
O2          %        AT1IG1 (SPN 3217)
opacity     %        OPACITY_METER
T_em        N*m      EM_FEEDBACK torque
N_em        rad/s    EM_FEEDBACK speed (N_e if missing: one shaft)
M_wb        N*m      WB_ACTUAL torque
N_wb        rad/s    WB_ACTUAL speed (N_e if missing)
==========  =======  =====================================================

Commands decoded from the gateway's frames: ``cmd`` [V] (0 while EmEnable is not 01) with
``em_enable`` (bool), and ``M_req`` [N*m].

Examples
--------
>>> import can
>>> from can_gateway.testbed_emulator import TestbedEmulator, CanTestbedPort
>>> emu = TestbedEmulator()
>>> frames = emu.encode({"N_e": 167.55, "T_e": 300.0})      # every sensor frame, now
>>> len(frames), hex(frames[0].arbitration_id)
(9, '0xcf00400')
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import can

from can_gateway import dbc as _dbc
from can_gateway.quantities import (
    COMMANDS,
    DEFAULT_BAROMETRIC_PRESSURE,
    DEFAULT_REFERENCE_TORQUE,
    RPM_TO_RAD_S,
)

__all__ = ["SENSOR_KEYS", "COMMAND_KEYS", "SENSOR_MESSAGES", "TestbedEmulator", "CanTestbedPort"]

#: Sensor quantities the emulator encodes (SI units, see the module docstring).
SENSOR_KEYS = (
    "N_e", "T_e", "N_tc", "p_im", "T_im", "p_amb", "lambda", "NOx", "O2", "opacity",
    "T_em", "N_em", "M_wb", "N_wb",
)  # fmt: skip
#: Command quantities decoded from the gateway's frames.
COMMAND_KEYS = ("cmd", "em_enable", "M_req")

#: Sensor frames the emulator sends.
SENSOR_MESSAGES = (
    "EEC1",
    "AMB",
    "IC1",
    "TC",
    "AT1IG1",
    "LAMBDA_ANALYSER",
    "OPACITY_METER",
    "EM_FEEDBACK",
    "WB_ACTUAL",
)


def _num(signals, key):
    v = signals.get(key)
    if v is None:
        return math.nan
    try:
        v = float(v)
    except (TypeError, ValueError):
        return math.nan
    return v


class TestbedEmulator:
    """Encode sensor values into DBC frames at their cycle times; decode command frames.

    Parameters
    ----------
    db : cantools.database.can.Database, optional
        The DBC (project DBC by default).
    reference_torque : float
        Engine reference torque T_ref [N*m] (SPN 544); must match the gateway's parameter.
    p_amb : float
        Barometric pressure [Pa] sent in AMB and used for the gauge p_im when the sensor dict
        has no ``p_amb``.
    cycle_times : mapping of str to float, optional
        Per-message transmit periods [s] overriding the DBC's ``GenMsgCycleTime``.
    """

    __test__ = False  # not a pytest class

    def __init__(
        self,
        db=None,
        reference_torque: float = DEFAULT_REFERENCE_TORQUE,
        p_amb: float = DEFAULT_BAROMETRIC_PRESSURE,
        cycle_times: Mapping[str, float] | None = None,
    ):
        self.db = db if db is not None else _dbc.load_database()
        self.index = _dbc.MessageIndex(self.db)
        self.reference_torque = float(reference_torque)
        self.p_amb = float(p_amb)
        self.message_names = SENSOR_MESSAGES
        self._messages = {n: self.db.get_message_by_name(n) for n in SENSOR_MESSAGES}
        self.periods = {n: _dbc.cycle_time_s(m) for n, m in self._messages.items()}
        if cycle_times:
            for n, p in cycle_times.items():
                if n not in self.periods or not p > 0:
                    raise ValueError(f"cycle_times: bad entry {n!r}: {p!r} (known: {sorted(self.periods)})")
                self.periods[n] = float(p)
        self._next_due: dict[str, float] = {}
        self._cmd_messages = {}
        for key, (mname, vs, _cs, es) in COMMANDS.items():
            m = self.db.get_message_by_name(mname)
            self._cmd_messages[_dbc.pgn_of(m.frame_id)] = (key, m, vs, es)
        self.commands: dict[str, float] = {}
        self.command_time: dict[str, float] = {}
        self.command_count: dict[str, int] = {}  # key -> frames that carried it (new-value detection)
        self.command_frames = 0
        self.command_rejected = 0

    # ----------------------------------------------------------------- sensors -> frames
    def physical(self, signals: Mapping[str, float]) -> dict[str, dict[str, float]]:
        """Convert SI sensor values to the DBC units of each message's signals.

        Parameters
        ----------
        signals : mapping of str to float
            Sensor values (keys of :data:`SENSOR_KEYS`).

        Returns
        -------
        dict of str to dict of str to float
            ``{message name: {signal name: value in the DBC unit}}``; missing values are NaN.
        """
        g = lambda k: _num(signals, k)  # noqa: E731
        n_e = g("N_e")
        p_amb = g("p_amb")
        if not math.isfinite(p_amb):
            p_amb = self.p_amb
        pct = g("T_e") / self.reference_torque * 100.0
        if math.isfinite(pct):
            pct = min(max(pct, -125.0), 125.875)
            q = round(pct * 8.0) / 8.0
            whole = math.floor(q)
            frac = q - whole
            if whole > 125:
                whole, frac = 125, 0.875
        else:
            whole = frac = math.nan
        n_em = g("N_em") if math.isfinite(g("N_em")) else n_e
        n_wb = g("N_wb") if math.isfinite(g("N_wb")) else n_e
        return {
            "EEC1": {
                "EngSpeed": n_e / RPM_TO_RAD_S,
                "ActualEngPercentTorque": whole,
                "ActlEngPrcntTorqueHighRes": frac,
            },
            "AMB": {"BarometricPress": p_amb / 1000.0},
            "IC1": {
                "EngIntakeManifold1Press": (g("p_im") - p_amb) / 1000.0,
                "EngIntakeManifold1Temp": g("T_im") - 273.15,
            },
            "TC": {"EngTurbo1Speed": g("N_tc") / RPM_TO_RAD_S},
            "AT1IG1": {"AftrtrtmntIntakeNOx": g("NOx"), "AftrtrtmntIntakePrcntO2": g("O2")},
            "LAMBDA_ANALYSER": {"Lambda": g("lambda")},
            "OPACITY_METER": {"Opacity": g("opacity")},
            "EM_FEEDBACK": {"EmTorque": g("T_em"), "EmSpeed": n_em / RPM_TO_RAD_S},
            "WB_ACTUAL": {"WbTorque": g("M_wb"), "WbSpeed": n_wb / RPM_TO_RAD_S},
        }

    _STATUS = {
        "AT1IG1": {
            "AftrtrtmntIntakeNOx": "AftrtrtmntIntakeNOxReadingStable",
            "AftrtrtmntIntakePrcntO2": "AftrtrtmntIntakeO2ReadingStable",
        },
        "LAMBDA_ANALYSER": {"Lambda": "LambdaStatus"},
        "OPACITY_METER": {"Opacity": "OpacityStatus"},
    }

    def encode_message(self, name: str, signals: Mapping[str, float], timestamp: float = 0.0) -> can.Message:
        """Encode one sensor message from SI sensor values.

        Parameters
        ----------
        name : str
            Message name (one of :attr:`message_names`).
        signals : mapping of str to float
            Sensor values (SI).
        timestamp : float
            Frame timestamp [s].

        Returns
        -------
        can.Message
        """
        phys = self.physical(signals)[name]
        raw = {}
        for sig, status in self._STATUS.get(name, {}).items():
            raw[status] = 1 if math.isfinite(phys.get(sig, math.nan)) else 3
        if name == "AT1IG1":
            raw["AftrtrtmntIntakeGasSnsrPwrInRng"] = 1
            raw["AftrtrtmntIntakeGasSnsrAtTemp"] = 1
        return _dbc.encode_frame(self._messages[name], phys, timestamp=timestamp, raw=raw)

    def encode(self, signals: Mapping[str, float], timestamp: float = 0.0) -> list[can.Message]:
        """Encode every sensor message now, regardless of the schedule.

        Returns
        -------
        list of can.Message
        """
        return [self.encode_message(n, signals, timestamp) for n in self.message_names]

    def due(self, t: float, signals: Mapping[str, float]) -> list[can.Message]:
        """Return the sensor frames due at time ``t`` [s] (simulation or wall time).

        The first call sends every message; afterwards each message is sent once per cycle time
        (phase kept, no bursts after a gap).

        Parameters
        ----------
        t : float
            Current time [s]; must not decrease.
        signals : mapping of str to float
            Current sensor values (SI).

        Returns
        -------
        list of can.Message
        """
        out = []
        for n in self.message_names:
            nxt = self._next_due.get(n)
            if nxt is not None and t < nxt - 1e-9:  # tolerance: a summed sim time lags its grid
                continue
            period = self.periods[n]
            nxt = t + period if nxt is None else nxt + period
            if nxt <= t:
                nxt = t + period
            self._next_due[n] = nxt
            out.append(self.encode_message(n, signals, timestamp=t))
        return out

    def reset(self) -> None:
        """Forget the schedule and the received commands."""
        self._next_due.clear()
        self.commands.clear()
        self.command_time.clear()
        self.command_count.clear()

    # ----------------------------------------------------------------- command frames -> SI
    def decode_command(self, msg: can.Message, t: float | None = None) -> dict[str, float] | None:
        """Decode a gateway command frame; never raises.

        Parameters
        ----------
        msg : can.Message
            Any received frame.
        t : float, optional
            Reception time stored in :attr:`command_time` (``msg.timestamp`` by default).

        Returns
        -------
        dict or None
            ``{"cmd": V, "em_enable": 0.0 or 1.0}`` or ``{"M_req": N*m}``; None for frames that
            are not valid command frames.  The latest values are kept in :attr:`commands`, their
            reception time in :attr:`command_time` and the number of frames per key in
            :attr:`command_count`.
        """
        if msg.is_error_frame or msg.is_remote_frame or not msg.is_extended_id:
            return None
        entry = self._cmd_messages.get(_dbc.pgn_of(msg.arbitration_id))
        if entry is None:
            return None
        key, message, vs, es = entry
        try:
            if len(msg.data) != message.length:
                raise ValueError("length")
            raw = message.decode(bytes(msg.data), decode_choices=False, scaling=False)
        except Exception:
            self.command_rejected += 1
            return None
        sig = message.get_signal_by_name(vs)
        r = int(raw[vs])
        if _dbc.classify_raw(r, sig.length) != _dbc.RAW_OK:
            self.command_rejected += 1
            return None
        value = r * sig.scale + sig.offset
        if not sig.minimum - 1e-9 <= value <= sig.maximum + 1e-9:
            self.command_rejected += 1
            return None
        out = {key: value}
        if es is not None:
            enabled = int(raw[es]) == 1
            out["em_enable"] = 1.0 if enabled else 0.0
            if not enabled:
                out[key] = 0.0
        t = msg.timestamp if t is None else t
        self.commands.update(out)
        for k in out:
            self.command_time[k] = t
            self.command_count[k] = self.command_count.get(k, 0) + 1
        self.command_frames += 1
        return out


class CanTestbedPort:
    """An emulator attached to a python-can bus: the simulator's side of SIL over CAN.

    Parameters
    ----------
    bus : can.BusABC
        Bus shared with the gateway (e.g. ``can.Bus(interface="virtual", channel=...)``).
    emulator : TestbedEmulator, optional
        Encoder/decoder (a default one if omitted).

    Examples
    --------
    In the simulator's step (``t`` in simulation seconds)::

        port = CanTestbedPort(can.Bus(interface="virtual", channel="lambda_testbed"))
        port.step(t, {"N_e": ..., "T_e": ..., "N_tc": ..., "p_im": ..., "T_im": ...})
        cmd = port.commands.get("cmd", 0.0)      # [V], 0 until the gateway sends
        M_req = port.commands.get("M_req")       # [N*m] or None
    """

    def __init__(self, bus: can.BusABC, emulator: TestbedEmulator | None = None):
        self.bus = bus
        self.emulator = emulator or TestbedEmulator()
        self.sent = 0
        self.send_failed = 0

    @property
    def commands(self) -> dict[str, float]:
        """Latest decoded commands (``cmd``, ``em_enable``, ``M_req``)."""
        return self.emulator.commands

    def step(self, t: float, signals: Mapping[str, float]) -> dict[str, float]:
        """Send the sensor frames due at ``t``, then read all pending command frames.

        Returns
        -------
        dict
            The latest commands (see :attr:`commands`).
        """
        for msg in self.emulator.due(t, signals):
            try:
                self.bus.send(msg)
                self.sent += 1
            except can.CanError:
                self.send_failed += 1
        return self.poll(t)

    def poll(self, t: float | None = None) -> dict[str, float]:
        """Read every frame waiting on the bus without blocking and decode the commands."""
        while True:
            msg = self.bus.recv(0.0)
            if msg is None:
                break
            self.emulator.decode_command(msg, t)
        return self.emulator.commands
