"""Message definitions (``ros2msg`` text and RIHS01 hash) for bag schemas, without rclpy.

rosbags' Jazzy typestore knows the standard interfaces (std_msgs, sensor_msgs,
diagnostic_msgs, rosgraph_msgs, ...).  Types it does not know are loaded from
the ``.msg`` files installed under an ament prefix (``AMENT_PREFIX_PATH``),
with their dependencies, into a private copy of that typestore.
"""

from __future__ import annotations

import functools
import os
import re
import threading
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

__all__ = ["message_definition", "typestore"]

_lock = threading.Lock()


@functools.cache
def typestore():
    """Return the (shared, extensible) rosbags typestore used for bag schemas."""
    return get_typestore(Stores.ROS2_JAZZY)


def _find_msg_file(msgtype: str) -> Path:
    pkg, _, name = msgtype.split("/")
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        path = Path(prefix) / "share" / pkg / "msg" / f"{name}.msg"
        if path.is_file():
            return path
    raise LookupError(f"no definition of {msgtype}: not in rosbags' typestore and no {pkg}/msg/{name}.msg")


_FIELD_TYPE = re.compile(r"^\s*([A-Za-z][\w/]*)(?:\[[^\]]*\])?\s+\w+")
_BUILTIN = {
    "bool",
    "byte",
    "char",
    "float32",
    "float64",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "string",
    "wstring",
}


def _register(msgtype: str, store, seen: set[str]) -> None:
    if msgtype in store.fielddefs or msgtype in seen:
        return
    seen.add(msgtype)
    text = _find_msg_file(msgtype).read_text()
    pkg = msgtype.split("/")[0]
    for line in text.splitlines():
        line = line.split("#", 1)[0]
        m = _FIELD_TYPE.match(line)
        if not m or "=" in line:
            continue
        ftype = m.group(1).split("<=")[0]
        if ftype in _BUILTIN or ftype.startswith(("string", "wstring")):
            continue
        if ftype == "Header":
            dep = "std_msgs/msg/Header"
        elif "/" in ftype:
            dep = ftype if ftype.count("/") == 2 else ftype.replace("/", "/msg/")
        else:
            dep = f"{pkg}/msg/{ftype}"
        _register(dep, store, seen)
    store.register(get_types_from_msg(text, msgtype))


def message_definition(msgtype: str) -> tuple[str, str]:
    """Return the ``ros2msg`` definition (with dependencies) and RIHS01 hash of a type.

    Parameters
    ----------
    msgtype : str
        Interface name, ``pkg/msg/Type``.

    Returns
    -------
    msgdef : str
        Definition text as rosbag2 stores it in an MCAP schema record.
    rihs01 : str
        Type description hash (``RIHS01_...``).

    Raises
    ------
    LookupError
        If the type is neither in rosbags' typestore nor installed.
    """
    store = typestore()
    with _lock:
        if msgtype not in store.fielddefs:
            _register(msgtype, store, set())
        msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
        return msgdef, store.hash_rihs01(msgtype)
