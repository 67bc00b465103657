"""Rosbag2-layout MCAP bag writer: splitting, zstd chunks with CRCs, periodic flush.

A pure core (no rclpy): the recorder node hands it serialized CDR bytes.  It
writes with :class:`rosbags.rosbag2.Writer` (metadata.yaml version 9,
storage ``mcap``, ``ros2msg`` schemas, ``cdr``, offered QoS per topic) and adds
what rosbags does not do itself:

* **splitting** by duration or size into ``<bag>_<k>.mcap`` files of one bag
  directory with one ``metadata.yaml`` listing every file (rosbag2's layout);
* **zstd chunk compression** (rosbags' ``CompressionMode.STORAGE``: the MCAP
  chunks are zstd-compressed, the metadata's ``compression_mode`` is empty as
  in rosbag2's own ``mcap`` plugin);
* **chunk CRCs** (rosbags writes 0 = "no CRC"; here the CRC-32 of every
  uncompressed chunk is filled in, so CRC-validating readers check real data);
* :meth:`BagWriter.flush` closes the pending chunk and flushes the file, so a
  process killed with SIGKILL loses only what arrived since the last flush;
  :mod:`lambda_experiments.bag_recover` rebuilds such a bag.

Examples
--------
>>> from lambda_experiments.bag_writer import BagWriter
>>> w = BagWriter("/tmp/demo_bag")  # doctest: +SKIP
>>> w.add_topic("/x", "std_msgs/msg/Float64")  # doctest: +SKIP
>>> w.write("/x", 1_000_000_000, cdr_bytes)  # doctest: +SKIP
>>> w.close()  # doctest: +SKIP
"""

from __future__ import annotations

import threading
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from rosbags.interfaces import Qos
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2.storage_mcap import McapWriter

from lambda_experiments.msgdefs import message_definition

__all__ = ["BagWriter", "TopicSpec", "merge_metadata", "write_metadata"]

_CRC_OFFSET = 1 + 8 + 8 + 8 + 8  # opcode, record length, start time, end time, uncompressed size


class _McapSplitStorage(McapWriter):
    """rosbags' MCAP storage writing to a chosen file name and filling in chunk CRCs."""

    file_name = ""  # set on a per-instance subclass by _SplitWriter

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        super().__init__(path, compression)  # writes the header to <dir>/<dir>.mcap
        self.bio.close()
        target = path / self.file_name
        self.path = self.path.rename(target)
        self.bio = target.open("r+b")
        self.bio.seek(0, 2)

    def close_chunk(self) -> None:
        """Close the pending chunk (as rosbags does) and patch its uncompressed CRC-32."""
        crc = zlib.crc32(self.chunk.bio.getbuffer())
        start = self.bio.tell()
        super().close_chunk()
        end = self.bio.tell()
        self.bio.seek(start + _CRC_OFFSET)
        self.bio.write(crc.to_bytes(4, "little"))
        self.bio.seek(end)

    def pending_bytes(self) -> int:
        """Uncompressed size of the chunk not yet written [B]."""
        return self.chunk.bio.tell()


class _SplitWriter(Writer):
    """A rosbags Writer for one split file inside an existing bag directory."""

    def __init__(self, path: Path, file_name: str) -> None:
        # rosbags refuses an existing directory; the bag directory holds earlier splits
        super().__init__(path / f".{file_name}", version=9, storage_plugin=StoragePlugin.MCAP)
        self.path = path
        self.metapath = path / "metadata.yaml"
        self._file_name = file_name

    def open(self) -> None:
        """Create the directory if needed and open the split's MCAP file."""
        self.path.mkdir(mode=0o755, parents=True, exist_ok=True)
        storage = type("_McapFile", (_McapSplitStorage,), {"file_name": self._file_name})
        self.storage = storage(self.path, self.compression_mode)


@dataclass
class TopicSpec:
    """A topic registered with a :class:`BagWriter`.

    Parameters
    ----------
    name : str
        Topic name.
    msgtype : str
        Interface name, ``pkg/msg/Type``.
    offered_qos : list of rosbags.interfaces.Qos
        QoS profiles offered by the topic's publishers (metadata only).
    msgdef : str
        ``ros2msg`` definition text (with dependencies).
    rihs01 : str
        Type description hash.
    """

    name: str
    msgtype: str
    offered_qos: list[Qos] = field(default_factory=list)
    msgdef: str = ""
    rihs01: str = ""


def merge_metadata(parts: Sequence[dict]) -> dict:
    """Merge the per-file rosbag2 metadata of a split bag into one.

    Parameters
    ----------
    parts : sequence of dict
        ``rosbag2_bagfile_information`` dictionaries of the files, in order.

    Returns
    -------
    dict
        One ``rosbag2_bagfile_information`` dictionary (files, counts and times merged).
    """
    if not parts:
        raise ValueError("no bag files to merge")
    topics: dict[tuple[str, str], dict] = {}
    files: list[dict] = []
    paths: list[str] = []
    start = None
    end = None
    for part in parts:
        paths += list(part["relative_file_paths"])
        files += list(part["files"])
        for entry in part["topics_with_message_count"]:
            meta = entry["topic_metadata"]
            key = (meta["name"], meta["type"])
            if key in topics:
                topics[key]["message_count"] += entry["message_count"]
            else:
                topics[key] = {"topic_metadata": dict(meta), "message_count": entry["message_count"]}
        if part["message_count"]:
            s = part["starting_time"]["nanoseconds_since_epoch"]
            e = s + part["duration"]["nanoseconds"]
            start = s if start is None else min(start, s)
            end = e if end is None else max(end, e)
    merged = dict(parts[0])
    merged.update(
        relative_file_paths=paths,
        files=files,
        topics_with_message_count=list(topics.values()),
        message_count=sum(p["message_count"] for p in parts),
        starting_time={"nanoseconds_since_epoch": start or 0},
        duration={"nanoseconds": (end - start) if start is not None else 0},
    )
    return merged


def write_metadata(bag_dir: Path | str, info: dict) -> Path:
    """Write ``metadata.yaml`` of a bag atomically.

    Parameters
    ----------
    bag_dir : path-like
        Bag directory.
    info : dict
        ``rosbag2_bagfile_information`` dictionary.

    Returns
    -------
    pathlib.Path
        Path of the written file.
    """
    path = Path(bag_dir) / "metadata.yaml"
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False), "utf8")
    tmp.replace(path)
    return path


class BagWriter:
    """Write a rosbag2 bag (MCAP storage) from serialized messages.

    Parameters
    ----------
    path : path-like
        Bag directory; must not exist yet.
    compression : {"zstd", "none"}
        MCAP chunk compression.
    max_duration_s : float
        Start a new file when a message is this much later than the file's first one
        (0: never split by duration) [s].
    max_bytes : int
        Start a new file when the current one reaches this size (0: never) [B].
    custom_data : dict, optional
        String key/value pairs stored in ``metadata.yaml``'s ``custom_data``.

    Notes
    -----
    Thread-safe: :meth:`write`, :meth:`flush` and :meth:`close` take one lock.
    Topics are registered with :meth:`add_topic`; each file gets a connection for
    a topic when its first message in that file is written, so ``metadata.yaml``
    lists the topics that have messages.
    """

    def __init__(
        self,
        path: Path | str,
        *,
        compression: str = "zstd",
        max_duration_s: float = 0.0,
        max_bytes: int = 0,
        custom_data: dict[str, str] | None = None,
    ) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"bag {self.path} exists already; not overwriting")
        if compression not in ("zstd", "none"):
            raise ValueError(f"compression must be 'zstd' or 'none', not {compression!r}")
        if max_duration_s < 0 or max_bytes < 0:
            raise ValueError("max_duration_s and max_bytes must be >= 0")
        self.compression = compression
        self.max_duration_ns = int(max_duration_s * 1e9)
        self.max_bytes = int(max_bytes)
        self.custom_data = dict(custom_data or {})
        self.topics: dict[str, TopicSpec] = {}
        self.counts: dict[str, int] = {}
        self._lock = threading.RLock()
        self._parts: list[dict] = []
        self._writer: _SplitWriter | None = None
        self._connections: dict = {}
        self._split_start_ns: int | None = None
        self._closed = False
        self.path.mkdir(parents=True)

    # -- registration
    def add_topic(
        self,
        name: str,
        msgtype: str,
        offered_qos: Sequence[Qos] = (),
        msgdef: str | None = None,
        rihs01: str | None = None,
    ) -> TopicSpec:
        """Register a topic (idempotent for the same type).

        Parameters
        ----------
        name : str
            Topic name.
        msgtype : str
            Interface name, ``pkg/msg/Type``.
        offered_qos : sequence of rosbags.interfaces.Qos
            Offered QoS profiles of its publishers.
        msgdef, rihs01 : str, optional
            Definition and hash; looked up (rosbags' typestore, then the installed
            ``.msg`` files) when omitted.

        Returns
        -------
        TopicSpec

        Raises
        ------
        ValueError
            If the topic is already registered with another type.
        """
        with self._lock:
            old = self.topics.get(name)
            if old is not None:
                if old.msgtype != msgtype:
                    raise ValueError(f"topic {name} registered as {old.msgtype}, not {msgtype}")
                if offered_qos and not old.offered_qos:
                    old.offered_qos = list(offered_qos)
                return old
            if msgdef is None or rihs01 is None:
                msgdef, rihs01 = message_definition(msgtype)
            spec = TopicSpec(name, msgtype, list(offered_qos), msgdef, rihs01)
            self.topics[name] = spec
            self.counts[name] = 0
            return spec

    # -- writing
    @property
    def written(self) -> int:
        """Messages written so far (all files)."""
        return sum(self.counts.values())

    @property
    def files(self) -> list[Path]:
        """MCAP files of the bag so far."""
        return sorted(self.path.glob("*.mcap"))

    def _open_split(self, timestamp_ns: int) -> None:
        name = f"{self.path.name}_{len(self._parts)}.mcap"
        writer = _SplitWriter(self.path, name)
        if self.compression == "zstd":
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        for key, value in self.custom_data.items():
            writer.set_custom_data(key, str(value))
        writer.open()
        self._writer = writer
        self._connections = {}
        self._split_start_ns = timestamp_ns

    def _close_split(self) -> None:
        writer, self._writer = self._writer, None
        if writer is None:
            return
        writer.close()  # writes the split's own metadata.yaml, replaced below
        info = yaml.safe_load((self.path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        self._parts.append(info)
        write_metadata(self.path, merge_metadata(self._parts))

    def _file_bytes(self) -> int:
        storage = self._writer.storage
        return storage.bio.tell() + storage.pending_bytes()

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Write one serialized message.

        Parameters
        ----------
        topic : str
            A registered topic.
        timestamp_ns : int
            Receive (log) time [ns since the epoch of the recording clock].
        data : bytes
            CDR-serialized message.

        Raises
        ------
        KeyError
            If the topic was not registered.
        RuntimeError
            If the writer is closed.
        """
        with self._lock:
            if self._closed:
                raise RuntimeError(f"bag {self.path} is closed")
            spec = self.topics[topic]
            if self._writer is not None and (
                (self.max_duration_ns and timestamp_ns - self._split_start_ns >= self.max_duration_ns)
                or (self.max_bytes and self._file_bytes() >= self.max_bytes)
            ):
                self._close_split()
            if self._writer is None:
                self._open_split(timestamp_ns)
            conn = self._connections.get(topic)
            if conn is None:
                conn = self._writer.add_connection(
                    spec.name,
                    spec.msgtype,
                    msgdef=spec.msgdef,
                    rihs01=spec.rihs01,
                    offered_qos_profiles=spec.offered_qos,
                )
                self._connections[topic] = conn
            self._writer.write(conn, int(timestamp_ns), data)
            self.counts[topic] += 1

    def flush(self) -> None:
        """Write the pending chunk and flush the file (call at >= 1 Hz for crash safety)."""
        with self._lock:
            if self._writer is None or self._closed:
                return
            storage = self._writer.storage
            if storage.pending_bytes():
                storage.close_chunk()
            storage.bio.flush()

    def close(self) -> dict:
        """Finish the current file and write the final ``metadata.yaml`` (idempotent).

        Returns
        -------
        dict
            The bag's ``rosbag2_bagfile_information``.
        """
        with self._lock:
            if not self._closed:
                self._close_split()
                self._closed = True
                if not self._parts:  # nothing written: an empty but valid bag
                    self._open_split(0)
                    self._close_split()
            return merge_metadata(self._parts)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
