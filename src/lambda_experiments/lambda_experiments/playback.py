"""Playback schedule of recorded messages (pure: no rclpy, no sleeping).

The replay node asks :class:`Schedule` when each message is due on the wall
clock and which bag time ``/clock`` shows at a given wall instant.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Schedule", "parse_remap"]


@dataclass(frozen=True)
class Schedule:
    """Map bag log time to wall time for one pass over a recording.

    Parameters
    ----------
    bag_start_ns : int
        Bag time at which playback starts (first message time + start offset) [ns].
    wall_start_s : float
        Monotonic wall time of the start of the pass [s].
    rate : float
        Playback rate factor (2.0: twice as fast as recorded), > 0.
    """

    bag_start_ns: int
    wall_start_s: float
    rate: float

    def __post_init__(self):
        if not self.rate > 0.0:
            raise ValueError(f"rate must be > 0, got {self.rate}")

    def due(self, bag_time_ns: int) -> float:
        """Wall time [s] at which a message logged at ``bag_time_ns`` is published."""
        return self.wall_start_s + (bag_time_ns - self.bag_start_ns) * 1e-9 / self.rate

    def bag_time(self, wall_s: float) -> int:
        """Bag time [ns] shown on ``/clock`` at wall time ``wall_s``."""
        return self.bag_start_ns + int(round((wall_s - self.wall_start_s) * self.rate * 1e9))


def parse_remap(rules) -> dict[str, str]:
    """Parse remapping rules ``"/from:=/to"``.

    Parameters
    ----------
    rules : iterable of str
        Rules; empty strings are ignored.

    Returns
    -------
    dict of str to str

    Raises
    ------
    ValueError
        On a rule without ``:=`` or with a relative name.
    """
    out: dict[str, str] = {}
    for rule in rules:
        if not rule:
            continue
        src, sep, dst = rule.partition(":=")
        if not sep or not src.startswith("/") or not dst.startswith("/"):
            raise ValueError(f"remap rule {rule!r} is not '/from:=/to'")
        out[src] = dst
    return out
