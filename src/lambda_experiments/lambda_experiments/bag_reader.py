"""Reading rosbag2 bags (MCAP or SQLite3) with rosbags, without rclpy.

Small functional helpers the replay node, the comparison and the experiment
runner share: time-ordered raw messages of one or several bags, a bag's
summary from its ``metadata.yaml``, CDR deserialization that tolerates the
trailing bytes some serializers leave, and a CRC-validating MCAP check.

Examples
--------
>>> from lambda_experiments import bag_reader as br
>>> info = br.bag_info("bags/exp1")  # doctest: +SKIP
>>> from lambda_common.contract import LAMBDA_VIRTUAL
>>> info.topics[LAMBDA_VIRTUAL.name].count  # doctest: +SKIP
>>> for m in br.iter_messages(["bags/exp1"], topics=[LAMBDA_VIRTUAL.name]):  # doctest: +SKIP
...     print(m.timestamp_ns, m.topic)
"""

from __future__ import annotations

import struct
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from rosbags.highlevel import AnyReader

__all__ = [
    "BagInfo",
    "BagMessage",
    "TopicInfo",
    "bag_info",
    "deserialize",
    "iter_messages",
    "open_bags",
    "validate_mcap",
]


@dataclass(frozen=True)
class BagMessage:
    """One raw message of a bag.

    Parameters
    ----------
    topic : str
        Topic name.
    msgtype : str
        Interface name, ``pkg/msg/Type``.
    timestamp_ns : int
        Log (receive) time [ns].
    data : bytes
        CDR-serialized message.
    """

    topic: str
    msgtype: str
    timestamp_ns: int
    data: bytes


@dataclass(frozen=True)
class TopicInfo:
    """Summary of one topic of a bag (from ``metadata.yaml``).

    Parameters
    ----------
    name : str
        Topic name.
    msgtype : str
        Interface name.
    count : int
        Number of messages.
    offered_qos : list of dict
        Offered QoS profiles as stored in the metadata (version 9 layout).
    """

    name: str
    msgtype: str
    count: int
    offered_qos: list = field(default_factory=list)


@dataclass(frozen=True)
class BagInfo:
    """Summary of a bag (from ``metadata.yaml``).

    Parameters
    ----------
    path : pathlib.Path
        Bag directory.
    version : int
        rosbag2 metadata version.
    storage : str
        Storage identifier (``mcap``).
    files : list of str
        Relative file paths.
    start_ns, duration_ns : int
        First log time and span of the messages [ns].
    message_count : int
        Messages in all files.
    topics : dict of str to TopicInfo
        Per-topic summary.
    """

    path: Path
    version: int
    storage: str
    files: list
    start_ns: int
    duration_ns: int
    message_count: int
    topics: dict


def bag_info(path: Path | str) -> BagInfo:
    """Read a bag's ``metadata.yaml``.

    Parameters
    ----------
    path : path-like
        Bag directory (or its ``metadata.yaml``).

    Returns
    -------
    BagInfo

    Raises
    ------
    FileNotFoundError
        If there is no ``metadata.yaml`` (run ``bag_recover`` on a bag of a killed recorder).
    """
    path = Path(path)
    if path.name == "metadata.yaml":
        path = path.parent
    meta = path / "metadata.yaml"
    if not meta.is_file():
        raise FileNotFoundError(
            f"{meta} does not exist; if the recorder was killed, recover the bag with: "
            f"python -m lambda_experiments.bag_recover {path}"
        )
    info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
    topics = {}
    for entry in info.get("topics_with_message_count", []):
        tm = entry["topic_metadata"]
        qos = tm.get("offered_qos_profiles") or []
        if isinstance(qos, str):  # version <= 8 stores a YAML string
            qos = yaml.safe_load(qos) or []
        topics[tm["name"]] = TopicInfo(tm["name"], tm["type"], int(entry["message_count"]), list(qos))
    return BagInfo(
        path=path,
        version=int(info["version"]),
        storage=info.get("storage_identifier", ""),
        files=list(info.get("relative_file_paths", [])),
        start_ns=int(info["starting_time"]["nanoseconds_since_epoch"]),
        duration_ns=int(info["duration"]["nanoseconds"]),
        message_count=int(info["message_count"]),
        topics=topics,
    )


def open_bags(paths: Sequence[Path | str] | Path | str) -> AnyReader:
    """Return an (unopened) rosbags ``AnyReader`` over one or several bags.

    Parameters
    ----------
    paths : path-like or sequence of path-like
        Bag directories.

    Returns
    -------
    rosbags.highlevel.AnyReader
        Use it as a context manager; its typestore is built from the bags' own schemas.
    """
    if isinstance(paths, (str, Path)):
        paths = [paths]
    return AnyReader([Path(p) for p in paths])


def iter_messages(
    paths: Sequence[Path | str] | Path | str,
    topics: Sequence[str] | None = None,
    start_ns: int | None = None,
    stop_ns: int | None = None,
) -> Iterator[BagMessage]:
    """Yield the raw messages of one or several bags in log-time order.

    Parameters
    ----------
    paths : path-like or sequence of path-like
        Bag directories.
    topics : sequence of str, optional
        Only these topics (all by default).
    start_ns, stop_ns : int, optional
        Only messages with ``start_ns <= t < stop_ns`` (absolute log time) [ns].

    Yields
    ------
    BagMessage
    """
    with open_bags(paths) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        if not conns:
            return
        for conn, t, data in reader.messages(connections=conns, start=start_ns, stop=stop_ns):
            yield BagMessage(conn.topic, conn.msgtype, int(t), bytes(data))


def deserialize(data: bytes, msgtype: str, typestore) -> object:
    """Deserialize CDR bytes, ignoring trailing bytes after the message.

    ``rclpy.serialization.serialize_message`` may return a buffer longer than the
    message; rosbags' own ``deserialize_cdr`` rejects those.  Messages received
    from DDS have the exact length and deserialize either way.

    Parameters
    ----------
    data : bytes
        CDR with its 4-byte encapsulation header.
    msgtype : str
        Interface name.
    typestore : rosbags.typesys.store.Typestore
        A typestore knowing ``msgtype`` (e.g. ``AnyReader.typestore``).

    Returns
    -------
    object
        The rosbags message (a dataclass; arrays of numbers as numpy arrays).
    """
    if len(data) < 4 or bytes(data[:2]) not in (b"\x00\x00", b"\x00\x01"):
        raise ValueError(f"invalid CDR encapsulation in a {msgtype} message")
    msgdef = typestore.get_msgdef(msgtype)
    func = msgdef.deserialize_cdr_le if data[1] else msgdef.deserialize_cdr_be
    try:
        message, _ = func(memoryview(data)[4:], 0, msgdef.cls, typestore)
    except (struct.error, UnicodeDecodeError, ValueError) as exc:
        raise ValueError(f"cannot deserialize {msgtype}: {exc}") from exc
    return message


def validate_mcap(path: Path | str) -> dict[str, int]:
    """Read every MCAP file of a bag with mcap's CRC-validating reader.

    Parameters
    ----------
    path : path-like
        Bag directory or one ``.mcap`` file.

    Returns
    -------
    dict of str to int
        Messages per topic over all files.

    Raises
    ------
    mcap.exceptions.McapError
        On a CRC mismatch or a damaged file.
    """
    from mcap.reader import make_reader

    path = Path(path)
    files = [path] if path.is_file() else sorted(path.glob("*.mcap"))
    counts: dict[str, int] = {}
    for f in files:
        with f.open("rb") as fh:
            reader = make_reader(fh, validate_crcs=True)
            for _schema, channel, _message in reader.iter_messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts
