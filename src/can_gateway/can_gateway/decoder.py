"""Pure frame decoder: CAN frame -> SI quantities, with an account of every rejection.

:class:`FrameDecoder` never raises on a frame.  Each received frame ends in exactly one of the
counters ``unknown`` (id not in the DBC), ``error_frames``, ``decode_errors`` (DBC id but not
decodable: remote frame, DLC other than the message length, codec failure) or ``decoded``.
Each quantity of a decoded frame ends in exactly one of ``published``, ``not_available``
(J1939 "not available" raw value), ``error_indicator`` (J1939 error raw value, or status 10),
``not_valid`` (status signal 00), ``out_of_range`` (reserved raw range or outside the DBC's
[minimum, maximum], or non-finite after conversion).  Published values are finite and inside the
DBC limits (converted to SI).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from can_gateway import dbc as _dbc
from can_gateway.quantities import (
    DEFAULT_BAROMETRIC_PRESSURE,
    DEFAULT_REFERENCE_TORQUE,
    QUANTITIES,
    T_E_FRACTION_SIGNAL,
)

__all__ = ["DecodeCounters", "FrameDecoder", "DECODED", "UNKNOWN", "ERROR_FRAME", "DECODE_ERROR"]

DECODED, UNKNOWN, ERROR_FRAME, DECODE_ERROR = "decoded", "unknown", "error_frame", "decode_error"

#: Linux SocketCAN error class bit "bus off" (linux/can/error.h CAN_ERR_BUSOFF).
CAN_ERR_BUSOFF = 0x00000040


@dataclass
class DecodeCounters:
    """Receive-side counters of a :class:`FrameDecoder`."""

    rx: int = 0
    unknown: int = 0
    error_frames: int = 0
    bus_off_frames: int = 0
    decode_errors: int = 0
    decoded: int = 0
    published: int = 0
    not_available: int = 0
    error_indicator: int = 0
    not_valid: int = 0
    out_of_range: int = 0

    def as_dict(self) -> dict[str, int]:
        """Return the counters as a plain dict."""
        return asdict(self)


class _Item:
    __slots__ = ("q", "sig", "qual", "lo", "hi")

    def __init__(self, q, sig, qual):
        self.q, self.sig, self.qual = q, sig, qual
        self.lo = sig.minimum if sig.minimum is not None else -math.inf
        self.hi = sig.maximum if sig.maximum is not None else math.inf


class FrameDecoder:
    """Decode test-bed frames into SI quantities (see module docstring for the accounting).

    Parameters
    ----------
    db : cantools.database.can.Database, optional
        The DBC (project DBC by default).
    reference_torque : float
        Engine reference torque T_ref [N*m] (SPN 544): T_e = percent / 100 * T_ref.
    barometric_pressure : float
        p_amb [Pa] used for the absolute p_im until an AMB frame is decoded.
    """

    def __init__(
        self,
        db=None,
        reference_torque: float = DEFAULT_REFERENCE_TORQUE,
        barometric_pressure: float = DEFAULT_BAROMETRIC_PRESSURE,
    ):
        self.db = db if db is not None else _dbc.load_database()
        self.index = _dbc.MessageIndex(self.db)
        self.reference_torque = float(reference_torque)
        self.p_amb = float(barometric_pressure)
        self.p_amb_measured = False
        self.counters = DecodeCounters()
        self.last_rejection: str = ""
        self._items: dict[str, list[_Item]] = {}
        for q in QUANTITIES:
            m = self.db.get_message_by_name(q.message)
            sig = m.get_signal_by_name(q.signal)
            qual = m.get_signal_by_name(q.qualifier) if q.qualifier else None
            self._items.setdefault(m.name, []).append(_Item(q, sig, qual))
        eec1 = self.db.get_message_by_name("EEC1")
        self._t_e_frac = eec1.get_signal_by_name(T_E_FRACTION_SIGNAL)

    def quantity_limits(self) -> dict[str, tuple[float, float]]:
        """Return the SI range [lo, hi] of every published quantity (DBC limits converted).

        Returns
        -------
        dict of str to (float, float)
        """
        out = {}
        for items in self._items.values():
            for it in items:
                a, b = self._conversion(it.q, it.lo, it.hi)
                out[it.q.key] = (min(a, b), max(a, b))
        return out

    def _conversion(self, q, lo, hi):
        if q.key == "T_e":
            g = self.reference_torque / 100.0
            return lo * g, (hi + self._t_e_frac.maximum) * g
        if q.key == "p_im":
            return lo * q.gain + 0.0, hi * q.gain + 125e3  # p_amb within the AMB range 0..125 kPa
        return lo * q.gain + q.bias, hi * q.gain + q.bias

    def decode(self, msg) -> tuple[str, str | None, dict[str, float]]:
        """Decode one frame; never raises.

        Parameters
        ----------
        msg : can.Message
            Received frame.

        Returns
        -------
        status : str
            ``DECODED``, ``UNKNOWN``, ``ERROR_FRAME`` or ``DECODE_ERROR``.
        name : str or None
            DBC message name (None unless the id is in the DBC).
        values : dict of str to float
            Published SI quantities of the frame (empty unless ``DECODED``).
        """
        c = self.counters
        c.rx += 1
        try:
            if msg.is_error_frame:
                c.error_frames += 1
                if msg.arbitration_id & CAN_ERR_BUSOFF:
                    c.bus_off_frames += 1
                return ERROR_FRAME, None, {}
            message = self.index.lookup(msg.arbitration_id, msg.is_extended_id)
        except Exception as exc:  # a malformed object, not a frame
            c.decode_errors += 1
            self.last_rejection = f"malformed frame object: {exc}"
            return DECODE_ERROR, None, {}
        if message is None:
            c.unknown += 1
            return UNKNOWN, None, {}
        try:
            if msg.is_remote_frame:
                raise ValueError("remote frame")
            data = bytes(msg.data)
            if msg.dlc != message.length or len(data) != message.length:
                raise ValueError(f"DLC {msg.dlc} (data {len(data)} bytes), DBC length {message.length}")
            raw = message.decode(data, decode_choices=False, scaling=False)
        except Exception as exc:
            c.decode_errors += 1
            self.last_rejection = f"{message.name}: {exc}"
            return DECODE_ERROR, message.name, {}
        c.decoded += 1
        values = {}
        for it in self._items.get(message.name, ()):
            v = self._quantity(it, raw)
            if v is not None:
                values[it.q.key] = v
        if "p_amb" in values:
            self.p_amb = values["p_amb"]
            self.p_amb_measured = True
        return DECODED, message.name, values

    def _quantity(self, it: _Item, raw: dict) -> float | None:
        c = self.counters
        sig = it.sig
        r = int(raw[sig.name])
        cls = _dbc.classify_raw(r, sig.length)
        if cls == _dbc.RAW_OK and it.qual is not None:
            status = int(raw[it.qual.name])
            if status == 0:
                c.not_valid += 1
                return None
            if status == 2:
                c.error_indicator += 1
                return None
        if cls == _dbc.RAW_NOT_AVAILABLE:
            c.not_available += 1
            return None
        if cls == _dbc.RAW_ERROR:
            c.error_indicator += 1
            return None
        phys = r * sig.scale + sig.offset
        if cls == _dbc.RAW_RESERVED or not (it.lo - 1e-9 <= phys <= it.hi + 1e-9):
            c.out_of_range += 1
            return None
        q = it.q
        if q.key == "T_e":
            fr = int(raw[self._t_e_frac.name])
            if _dbc.classify_raw(fr, self._t_e_frac.length) == _dbc.RAW_OK and fr <= 7:
                phys += fr * self._t_e_frac.scale
            value = phys * self.reference_torque / 100.0
        elif q.key == "p_im":
            value = phys * q.gain + self.p_amb
        else:
            value = phys * q.gain + q.bias
        if not math.isfinite(value):
            c.out_of_range += 1
            return None
        c.published += 1
        return value
