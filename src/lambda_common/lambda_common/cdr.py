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

__all__ = ["CDR_LE_HEADER", "FixedEncoder", "scalar_value"]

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
#: CDR encapsulation header of every message: little-endian CDR (``CDR_LE``), options 0.
CDR_LE_HEADER = b"\x00\x01\x00\x00"
_PAD = object()  # an alignment gap: no value


def scalar_value(v):
    """Return a scalar field's value as a number (what struct packs and rosbags serialises).

    rclpy holds ``byte`` as bytes of length 1 and ``char`` as a str of length 1; numpy scalars
    become Python numbers.
    """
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

    Attributes
    ----------
    pack : callable
        ``pack(*values) -> bytes``: the CDR bytes with ``values`` in the fields of ``variable`` (in
        that order).  A function generated for this shape: a sequence value of the wrong length
        raises :class:`ValueError` naming the field, a wrong number of values :class:`TypeError`,
        a value of the wrong type or range (a float for an integer field) :class:`struct.error`.
    size : int
        Bytes of every message.

    Raises
    ------
    ValueError
        A path names no field, or a field that is not numeric; or the layout does not reproduce
        the template's serialised bytes (a message shape these rules do not cover).
    """

    def __init__(self, template, variable: Sequence[str]):
        self.variable = tuple(variable)
        self._items: list[tuple[str, object]] = [("4s", CDR_LE_HEADER)]  # (struct code, value or _PAD)
        self._slots: dict[str, tuple[int, int | None]] = {}  # path -> (first item index, length or None)
        self._offset = 0  # bytes after the encapsulation header
        self._walk(template, "")
        missing = [p for p in self.variable if p not in self._slots]
        if missing:
            raise ValueError(f"{type(template).__name__}: no numeric field {missing[0]!r} in the template")
        self._where = [self._slots[p] for p in self.variable]
        self._struct = struct.Struct("<" + "".join(code for code, _ in self._items))
        self.size = self._struct.size
        self.pack = self._compile()  # the generated function itself: no extra call per message
        from lambda_common.intra import serialize

        try:
            expected = serialize(template)
        except Exception as exc:  # e.g. rosbags refuses a field's Python value: nothing to check against
            raise ValueError(
                f"{type(template).__name__}: cannot serialise the template to check the layout ({exc})"
            ) from exc
        args = [self._items[i][1] if n is None else [v for _, v in self._items[i : i + n]] for i, n in self._where]
        if self._slow(*args) != expected or self.pack(*args) != expected:
            raise ValueError(f"{type(template).__name__}: the fixed CDR layout does not reproduce the template's bytes")

    # -- layout --------------------------------------------------------------------------------
    def _pad(self, size: int) -> None:
        gap = -self._offset % size
        if gap:
            self._items.append((f"{gap}x", _PAD))
            self._offset += gap

    def _primitive(self, code: str, size: int, value) -> int:
        self._pad(size)
        self._items.append((code, value))
        self._offset += size
        return len(self._items) - 1

    def _string(self, s) -> None:
        data = s.encode("utf-8") + b"\x00"
        self._primitive("I", 4, len(data))
        self._items.append((f"{len(data)}s", data))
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
                self._slots[path] = (self._primitive(code, size, scalar_value(value)), None)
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
                    at = [self._primitive(code, size, scalar_value(x)) for x in items]  # contiguous: one size
                    self._slots[path] = (at[0] if at else len(self._items), len(items))
                elif isinstance(inner, AbstractString):
                    for x in items:
                        self._string(x)
                else:
                    for k, x in enumerate(items):
                        self._walk(x, f"{path}[{k}].")
            else:  # pragma: no cover - every rosidl type is one of the above
                raise ValueError(f"{path}: field type {typ!r} not supported")

    # -- packing -------------------------------------------------------------------------------
    def _compile(self):
        """Build the packing function: constant runs pre-packed into one byte string each.

        The function is generated source (as :mod:`dataclasses` does) so that a call is one
        :meth:`struct.Struct.pack` of the arguments with no loop in Python.
        """
        var = {}  # item index -> argument expression
        checks = []
        for k, (i, n) in enumerate(self._where):
            if n is None:
                var[i] = f"a{k}"
            else:
                checks.append(f"len(a{k}) != {n}")
                for j in range(n):
                    var[i + j] = f"a{k}[{j}]"
        codes, exprs, consts, run = [], [], {}, []

        def flush():
            if run:
                data = struct.pack("<" + "".join(c for c, _ in run), *[v for _, v in run if v is not _PAD])
                name = f"c{len(consts)}"
                consts[name] = data
                codes.append(f"{len(data)}s")
                exprs.append(name)
                run.clear()

        for idx, (code, value) in enumerate(self._items):
            if idx in var:
                flush()
                codes.append(code)
                exprs.append(var[idx])
            else:
                run.append((code, value))
        flush()
        params = ", ".join(f"a{k}" for k in range(len(self._where)))
        guard = f"    if {' or '.join(checks)}:\n        return slow({params})\n" if checks else ""
        src = f"def pack({params}):\n{guard}    return packer({', '.join(exprs)})\n"
        scope = {"packer": struct.Struct("<" + "".join(codes)).pack, "slow": self._slow, **consts}
        exec(compile(src, f"<FixedEncoder {', '.join(self.variable)}>", "exec"), scope)
        return scope["pack"]

    def _slow(self, *values) -> bytes:
        """Pack field by field, naming a field whose value has the wrong length."""
        args = [v for _, v in self._items]
        for (i, n), v, path in zip(self._where, values, self.variable, strict=True):
            if n is None:
                args[i] = v
            else:
                if len(v) != n:
                    raise ValueError(f"{path}: {len(v)} values, the template has {n}")
                args[i : i + n] = v
        return self._struct.pack(*[a for a in args if a is not _PAD])
