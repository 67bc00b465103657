"""Time series of message fields from bags: ``topic[:field]`` specifications (pure, no rclpy).

A signal is named ``/topic`` or ``/topic:field``; ``field`` is a dotted path
with optional ``[index]`` after a segment.  An index is an integer, or a joint
name looked up in the message's ``name`` list (``sensor_msgs/JointState``):

* ``/testbed/exhaust/lambda`` -- ``std_msgs/Float64.data`` (the default field);
* ``/testbed/intake/pressure`` -- ``fluid_pressure`` (default for FluidPressure);
* ``/testbed/joint_states:velocity[engine]`` -- N_e [rad/s];
* ``/testbed/joint_states:effort[electric_motor]`` -- EM torque [N*m].

Examples
--------
>>> from lambda_experiments.series import parse_signal
>>> parse_signal("/testbed/joint_states:velocity[engine]").path
(('velocity', 'engine'),)
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lambda_experiments import bag_reader

__all__ = ["Series", "Signal", "parse_signal", "field_value", "read_series"]

#: Field used when a signal names only a topic, in order of preference.
DEFAULT_FIELDS = ("data", "fluid_pressure", "temperature", "relative_humidity", "illuminance", "range")

_SEGMENT = re.compile(r"^([A-Za-z_]\w*)(?:\[([^\]]+)\])?$")


@dataclass(frozen=True)
class Signal:
    """A parsed ``topic[:field]`` specification.

    Parameters
    ----------
    topic : str
        Topic name.
    path : tuple of (str, str or None)
        Field path: (attribute, index or None) per segment; empty for the default field.
    text : str
        The specification as written (used as label).
    """

    topic: str
    path: tuple
    text: str


@dataclass(frozen=True)
class Series:
    """Samples of one signal.

    Parameters
    ----------
    t_ns : numpy.ndarray of int64
        Sample times (log or header time) [ns].
    y : numpy.ndarray of float
        Values, in the message's unit.
    """

    t_ns: np.ndarray
    y: np.ndarray


def parse_signal(text: str) -> Signal:
    """Parse ``/topic[:field.path[index]]``.

    Parameters
    ----------
    text : str
        Specification.

    Returns
    -------
    Signal

    Raises
    ------
    ValueError
        If the topic is not absolute or a field segment is malformed.
    """
    topic, _, field = text.strip().partition(":")
    if not topic.startswith("/"):
        raise ValueError(f"signal {text!r}: the topic must be absolute ('/...')")
    path = []
    if field:
        for seg in field.split("."):
            m = _SEGMENT.match(seg)
            if not m:
                raise ValueError(f"signal {text!r}: bad field segment {seg!r}")
            path.append((m.group(1), m.group(2)))
    return Signal(topic, tuple(path), text.strip())


def field_value(msg, path: Sequence) -> float:
    """Return the float value of a field path in a (rosbags) message.

    Parameters
    ----------
    msg : object
        Deserialized message.
    path : sequence of (str, str or None)
        As in :attr:`Signal.path`; empty means the type's default field.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If the field or index does not exist or the value is not a number.
    """
    if not path:
        for name in DEFAULT_FIELDS:
            if hasattr(msg, name):
                return float(getattr(msg, name))
        raise ValueError(f"{type(msg).__name__} has no default field; name one ('/topic:field')")
    value = msg
    for attr, index in path:
        if not hasattr(value, attr):
            fields = [f for f in getattr(value, "__dataclass_fields__", {}) if not f.startswith("__")]
            raise ValueError(f"no field {attr!r} in {type(value).__name__}; fields: {fields}")
        owner, value = value, getattr(value, attr)
        if index is not None:
            if re.fullmatch(r"-?\d+", index):
                i = int(index)
            else:
                names = list(getattr(owner, "name", []))
                if index not in names:
                    raise ValueError(f"no entry {index!r} in the name list {names}")
                i = names.index(index)
            if i >= len(value):
                raise ValueError(f"index {index} out of range for {attr} of length {len(value)}")
            value = value[i]
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"field value {value!r} is not a number") from None


def read_series(
    bags: Sequence[Path | str] | Path | str,
    signals: Sequence[Signal | str],
    time: str = "log",
) -> dict[str, Series]:
    """Read the samples of several signals from one bag (or a set of bags read together).

    Parameters
    ----------
    bags : path-like or sequence of path-like
        Bag directories.
    signals : sequence of Signal or str
        Signals to extract.
    time : {"log", "header"}
        Sample time: the recorder's log time, or the message's ``header.stamp``
        (falls back to log time for messages without header).

    Returns
    -------
    dict of str to Series
        Keyed by :attr:`Signal.text`.

    Raises
    ------
    KeyError
        If a topic is not in the bags.
    ValueError
        If a field cannot be read from a message.
    """
    if time not in ("log", "header"):
        raise ValueError(f"time must be 'log' or 'header', not {time!r}")
    sigs = [parse_signal(s) if isinstance(s, str) else s for s in signals]
    by_topic: dict[str, list[Signal]] = {}
    for s in sigs:
        by_topic.setdefault(s.topic, []).append(s)
    samples: dict[str, tuple[list, list]] = {s.text: ([], []) for s in sigs}
    with bag_reader.open_bags(bags) as reader:
        present = {c.topic for c in reader.connections}
        missing = sorted(set(by_topic) - present)
        if missing:
            raise KeyError(f"topics {missing} not in {bags}; present: {sorted(present)}")
        conns = [c for c in reader.connections if c.topic in by_topic]
        for conn, t, data in reader.messages(connections=conns):
            msg = bag_reader.deserialize(data, conn.msgtype, reader.typestore)
            stamp = t
            if time == "header" and hasattr(msg, "header"):
                stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            for s in by_topic[conn.topic]:
                ts, ys = samples[s.text]
                ts.append(stamp)
                ys.append(field_value(msg, s.path))
    out = {}
    for key, (ts, ys) in samples.items():
        t = np.asarray(ts, dtype=np.int64)
        order = np.argsort(t, kind="stable")
        out[key] = Series(t[order], np.asarray(ys, dtype=float)[order])
    return out
