"""Recover a bag whose recorder was killed: ``python -m lambda_experiments.bag_recover BAG``.

A recorder stopped by SIGKILL (or a power cut) leaves MCAP files without
summary and footer, and possibly no ``metadata.yaml``.  The recorder writes a
complete, CRC-protected chunk at least once a second, so everything up to
the last complete chunk is on disk.  This command (the counterpart of
``ros2 bag reindex``)

1. keeps every MCAP file that is complete (summary readable) as it is;
2. rewrites every truncated one: it reads records with mcap's stream reader
   (CRCs validated) until the first damaged or incomplete record, and writes
   the schemas, channels and messages found into a new zstd-chunked file of
   the same name (the original is kept as ``<name>.mcap.truncated``);
3. writes a new ``metadata.yaml`` (version 9) from the files' contents.

Exit status: 0 recovered (or nothing to do), 2 on a usage or I/O error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml

from lambda_experiments.bag_writer import merge_metadata, write_metadata

__all__ = ["recover_bag", "main"]


def _type_hash(msgtype: str) -> str:
    from lambda_experiments.msgdefs import message_definition

    try:
        return message_definition(msgtype)[1]
    except Exception:  # unknown type: the hash is optional for readers
        return ""


def _part(file_name: str, channels: dict, schemas: dict, counts: dict, t0, t1) -> dict:
    topics = []
    for cid, ch in channels.items():
        schema = schemas.get(ch.schema_id)
        msgtype = schema.name if schema is not None else ""
        qos = yaml.safe_load(ch.metadata.get("offered_qos_profiles", "") or "[]") or []
        topics.append(
            {
                "topic_metadata": {
                    "name": ch.topic,
                    "type": msgtype,
                    "serialization_format": ch.message_encoding,
                    "offered_qos_profiles": qos,
                    "type_description_hash": _type_hash(msgtype),
                },
                "message_count": int(counts.get(cid, 0)),
            }
        )
    total = int(sum(counts.values()))
    start = int(t0) if total else 0
    duration = int(t1 - t0) if total else 0
    return {
        "version": 9,
        "storage_identifier": "mcap",
        "relative_file_paths": [file_name],
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": total,
        "topics_with_message_count": topics,
        "compression_format": "",
        "compression_mode": "",
        "files": [
            {
                "path": file_name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": total,
            }
        ],
        "custom_data": None,
        "ros_distro": "rosbags",
    }


def _complete_part(path: Path) -> dict | None:
    """Return the metadata part of an intact MCAP file, None if it has no usable summary."""
    from mcap.reader import make_reader

    try:
        with path.open("rb") as fh:
            summary = make_reader(fh).get_summary()
    except Exception:
        return None
    if summary is None or summary.statistics is None:
        return None
    st = summary.statistics
    return _part(
        path.name,
        summary.channels,
        summary.schemas,
        dict(st.channel_message_counts),
        st.message_start_time,
        st.message_end_time,
    )


def _rewrite_truncated(path: Path) -> tuple[dict, int]:
    """Salvage a truncated MCAP file in place; return its metadata part and the salvaged count."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    from mcap.writer import CompressionType, Writer

    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    with path.open("rb") as fh:
        try:
            for record in StreamReader(fh, validate_crcs=True).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    messages.append(record)
        except Exception:  # the first incomplete or damaged record ends the salvage
            pass
    original = path.with_name(path.name + ".truncated")
    path.replace(original)
    tmp = path.with_name(path.name + ".tmp")
    counts: dict[int, int] = {}
    with tmp.open("wb") as out:
        writer = Writer(out, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="lambda_experiments.bag_recover")
        schema_ids = {sid: writer.register_schema(s.name, s.encoding, s.data) for sid, s in schemas.items()}
        channel_ids = {}
        for ch in channels.values():
            channel_ids[ch.id] = writer.register_channel(
                ch.topic, ch.message_encoding, schema_ids.get(ch.schema_id, 0), ch.metadata
            )
        for m in sorted(messages, key=lambda m: m.log_time):
            if m.channel_id not in channel_ids:
                continue
            writer.add_message(channel_ids[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence)
            counts[m.channel_id] = counts.get(m.channel_id, 0) + 1
        writer.finish()
    tmp.replace(path)
    times = [m.log_time for m in messages if m.channel_id in channel_ids]
    part = _part(
        path.name,
        channels,
        schemas,
        counts,
        min(times) if times else None,
        max(times) if times else None,
    )
    return part, sum(counts.values())


def _split_index(path: Path) -> tuple:
    stem = path.stem
    tail = stem.rsplit("_", 1)[-1]
    return (int(tail), stem) if tail.isdigit() else (1 << 30, stem)


def recover_bag(path: Path | str) -> dict:
    """Make a bag of a killed recorder readable again and rewrite its ``metadata.yaml``.

    Parameters
    ----------
    path : path-like
        Bag directory.

    Returns
    -------
    dict
        ``{"files": [...], "rewritten": [...], "message_count": int, "topics": {name: count}}``.

    Raises
    ------
    FileNotFoundError
        If the directory holds no ``.mcap`` file.
    """
    path = Path(path)
    files = sorted(path.glob("*.mcap"), key=_split_index)
    if not files:
        raise FileNotFoundError(f"{path} holds no .mcap file")
    parts = []
    rewritten = []
    for f in files:
        part = _complete_part(f)
        if part is None:
            part, _ = _rewrite_truncated(f)
            rewritten.append(f.name)
        parts.append(part)
    merged = merge_metadata(parts)
    write_metadata(path, merged)
    topics = {e["topic_metadata"]["name"]: e["message_count"] for e in merged["topics_with_message_count"]}
    return {
        "files": [f.name for f in files],
        "rewritten": rewritten,
        "message_count": merged["message_count"],
        "topics": topics,
    }


def main(argv: list[str] | None = None) -> int:
    """Command line: ``bag_recover BAG [BAG ...]``; prints what was recovered."""
    parser = argparse.ArgumentParser(prog="bag_recover", description=__doc__.splitlines()[0])
    parser.add_argument("bags", nargs="+", type=Path, help="bag directories")
    args = parser.parse_args(argv)
    for bag in args.bags:
        try:
            result = recover_bag(bag)
        except (OSError, ValueError) as exc:
            print(f"bag_recover: error: {bag}: {exc}", file=sys.stderr)
            return 2
        print(
            f"{bag}: {result['message_count']} messages in {len(result['files'])} file(s); "
            f"rewritten: {', '.join(result['rewritten']) or 'none'}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
