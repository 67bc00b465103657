"""QoS conversions between rclpy, rosbags and rosbag2 metadata (rclpy imported lazily)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

__all__ = ["to_rosbags_qos", "playback_qos", "recording_qos"]


def _time(duration) -> QosTime:
    ns = int(duration.nanoseconds)
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def to_rosbags_qos(profile) -> Qos:
    """Convert an ``rclpy.qos.QoSProfile`` (e.g. an offered profile) to ``rosbags.interfaces.Qos``.

    Parameters
    ----------
    profile : rclpy.qos.QoSProfile

    Returns
    -------
    rosbags.interfaces.Qos
    """
    return Qos(
        history=QosHistory(int(profile.history)),
        depth=int(profile.depth),
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=_time(profile.deadline),
        lifespan=_time(profile.lifespan),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def recording_qos(offered: Sequence, fallback, depth: int):
    """QoS a recorder subscribes with: compatible with every offered profile, deep queue.

    Reliable only if every publisher offers reliable, transient-local only if every
    publisher offers it (rosbag2's rule); without publishers the fallback (the
    contract's profile) decides.

    Parameters
    ----------
    offered : sequence of rclpy.qos.QoSProfile
        Profiles offered by the current publishers.
    fallback : rclpy.qos.QoSProfile
        Profile to follow when there is no publisher.
    depth : int
        Queue depth (keep last).

    Returns
    -------
    rclpy.qos.QoSProfile
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    if offered:
        reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
        latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    else:
        reliable = fallback.reliability == ReliabilityPolicy.RELIABLE
        latched = fallback.durability == DurabilityPolicy.TRANSIENT_LOCAL
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=int(depth),
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def playback_qos(offered: Sequence[Mapping], depth: int):
    """QoS a replay publisher offers, from the offered profiles stored in a bag's metadata.

    Parameters
    ----------
    offered : sequence of dict
        ``offered_qos_profiles`` of the topic (metadata version 9 layout); may be empty.
    depth : int
        History depth (keep last), large enough for bursts.

    Returns
    -------
    rclpy.qos.QoSProfile
        Reliable unless every recorded publisher was best effort; transient local if
        every recorded publisher was.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    rel = [str(p.get("reliability", "")).lower() for p in offered]
    dur = [str(p.get("durability", "")).lower() for p in offered]
    best_effort = bool(rel) and all(r in ("best_effort", "2") for r in rel)
    latched = bool(dur) and all(d in ("transient_local", "1") for d in dur)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=int(depth),
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )
