r"""Serialised messages of a fixed shape, packed in one call: publishing without rclpy's conversion.

``Publisher.publish(msg)`` converts an rclpy message to its C struct field by field (attribute
reads, type and range checks) before DDS serialises it; ``Publisher.publish(bytes)`` hands the
serialised CDR straight to DDS and costs a third to a half of it (2 µs against 3.6 µs for a
``std_msgs/Float64``, 6.5 µs for a ``sensor_msgs/JointState`` here).  A node that sends the same
message shape every period (the plant simulator's thirteen topics) can keep that shape: the
strings (``frame_id``, joint names) and sequence lengths come from a template message, and only
the numbers that change are packed.

:class:`FixedEncoder` lays a template out by the CDR rules of ROS 2's DDS (little-endian
encapsulation ``CDR_LE``; every primitive aligned to its size, at most 8, counted from the end of
the 4-byte encapsulation header; a string is its uint32 length with the terminating NUL, then
its bytes; a sequence is its uint32 count, then its elements) as one :class:`struct.Struct`.  It
checks itself when it is made: the template packed must give exactly the bytes of
:func:`lambda_common.intra.serialize` (the bytes a raw DDS subscription receives, tested against
DDS), or it raises :class:`ValueError` and the caller publishes typed messages.  No ROS import:
the layout comes from the message class's ``SLOT_TYPES`` (rosidl definitions).

Examples
--------
>>> from std_msgs.msg import Float64
>>> enc = FixedEncoder(Float64(), ["data"])
>>> enc.pack(1.5)
b'\x00\x01\x00\x00\x00\x00\x00\x00\x00\x00\xf8?'
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

__all__ = ["FixedEncoder"]

#: rosidl basic type -> (struct code, size [bytes]).
_BASIC = {
    "boolean": ("?", 1),
    "octet": ("B", 1),
    "char": ("B", 1),
    "uint8": ("B", 1),
    "int8": ("b", 1),
    "uint16": ("H", 2),
    "int16": ("h", 2),
    "uint32": ("I", 4),
    "int32": ("i", 4),
    "float": ("f", 4),
    "uint64": ("Q", 8),
    "int64": ("q", 8),
    "double": ("d", 8),
    "long double": ("d", 8),
}
_HEADER = b"\x00\x01\x00\x00"  # CDR_LE encapsulation, options 0


def _number(v):
    """Return a field value as struct packs it: rclpy holds ``byte`` as bytes and ``char`` as str."""
    if isinstance(v, (bytes, bytearray)):
        return v[0]
    if isinstance(v, str):
        return ord(v)
    return v.item() if hasattr(v, "item") else v


class FixedEncoder:
    """CDR bytes of one message shape, with the named fields filled in per call.

    Parameters
    ----------
    template : rosidl message
        Gives every field that is not named in ``variable`` (strings, joint names, constant
        numbers) and the length of every sequence.
    variable : sequence of str
        Dotted paths of the fields :meth:`pack` takes, in its argument order: a numeric field
        (``"header.stamp.sec"``, ``"fluid_pressure"``) takes a number, a sequence or array of
        numbers (``"velocity"``) takes a sequence of the template's length.

    Raises
    ------
    ValueError
        A path names no field, or a field that is not numeric; or the layout does not reproduce
        the template's serialised bytes (a message shape these rules do not cover).
    """

    def __init__(self, template, variable: Sequence[str]):
        self.variable = tuple(variable)
        self._codes: list[str] = ["4s"]
        self._values: list = [_HEADER]
        self._slots: dict[str, tuple[int, int | None]] = {}  # path -> (first value index, length or None)
        self._offset = 0  # bytes after the encapsulation header
        self._walk(template, "")
        missing = [p for p in self.variable if p not in self._slots]
        if missing:
            raise ValueError(f"{type(template).__name__}: no numeric field {missing[0]!r} in the template")
        self._struct = struct.Struct("<" + "".join(self._codes))
        self._where = [self._slots[p] for p in self.variable]
        self.size = self._struct.size
        args = [self._values[i] if n is None else self._values[i : i + n] for i, n in self._where]
        from lambda_common.intra import serialize

        try:
            expected = serialize(template)
        except Exception as exc:  # e.g. rosbags refuses a field's Python value: nothing to check against
            raise ValueError(
                f"{type(template).__name__}: cannot serialise the template to check the layout ({exc})"
            ) from exc
        if self.pack(*args) != expected:
            raise ValueError(f"{type(template).__name__}: the fixed CDR layout does not reproduce the template's bytes")

    # -- layout --------------------------------------------------------------------------------
    def _pad(self, size: int) -> None:
        gap = -self._offset % size
        if gap:
            self._codes.append(f"{gap}x")
            self._offset += gap

    def _primitive(self, code: str, size: int, value) -> int:
        self._pad(size)
        self._codes.append(code)
        self._values.append(value)
        self._offset += size
        return len(self._values) - 1

    def _string(self, s) -> None:
        data = s.encode("utf-8") + b"\x00"
        self._primitive("I", 4, len(data))
        self._codes.append(f"{len(data)}s")
        self._values.append(data)
        self._offset += len(data)

    def _walk(self, msg, prefix: str) -> None:
        from rosidl_parser.definition import (
            AbstractNestedType,
            AbstractSequence,
            AbstractString,
            BasicType,
            NamespacedType,
        )

        slots = [s for s in type(msg).__slots__ if s != "_check_fields"]
        for slot, typ in zip(slots, type(msg).SLOT_TYPES, strict=True):
            path = prefix + slot[1:]
            value = getattr(msg, slot)
            if isinstance(typ, BasicType):
                code, size = _BASIC[typ.typename]
                self._slots[path] = (self._primitive(code, size, _number(value)), None)
            elif isinstance(typ, AbstractString):
                self._string(value)
            elif isinstance(typ, NamespacedType):
                self._walk(value, path + ".")
            elif isinstance(typ, AbstractNestedType):
                items = list(value)
                if isinstance(typ, AbstractSequence):
                    self._primitive("I", 4, len(items))
                inner = typ.value_type
                if isinstance(inner, BasicType):
                    code, size = _BASIC[inner.typename]
                    first = len(self._values)
                    for x in items:
                        self._primitive(code, size, _number(x))
                    self._slots[path] = (first, len(items))
                elif isinstance(inner, AbstractString):
                    for x in items:
                        self._string(x)
                else:
                    for k, x in enumerate(items):
                        self._walk(x, f"{path}[{k}].")
            else:  # pragma: no cover - every rosidl type is one of the above
                raise ValueError(f"{path}: field type {typ!r} not supported")

    # -- packing -------------------------------------------------------------------------------
    def pack(self, *values) -> bytes:
        """Return the CDR bytes with ``values`` in the fields of :attr:`variable` (in that order).

        Raises
        ------
        ValueError
            A sequence value's length differs from the template's.
        struct.error
            A value of the wrong type (a float for an integer field) or out of the field's range.
        """
        args = self._values.copy()
        for (i, n), v in zip(self._where, values, strict=True):
            if n is None:
                args[i] = v
            else:
                if len(v) != n:
                    raise ValueError(
                        f"{self.variable[self._where.index((i, n))]}: {len(v)} values, the template has {n}"
                    )
                args[i : i + n] = v
        return self._struct.pack(*args)
