"""Diagnostics for lambda-testbed nodes (a small diagnostic_updater).

Each node owns one :class:`DiagnosticsPublisher`; it keeps the current status
(level, message, key/value pairs) per named component and publishes all of
them on ``/diagnostics`` at a fixed period and on every level change.
"""

from __future__ import annotations

import threading

from lambda_common import contract

__all__ = ["OK", "WARN", "ERROR", "STALE", "DiagnosticsPublisher", "level_name"]

# diagnostic_msgs/DiagnosticStatus levels (bytes in the message).
OK, WARN, ERROR, STALE = 0, 1, 2, 3
_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}


def level_name(level: int) -> str:
    """Return the name of a diagnostic level (``OK``, ``WARN``, ``ERROR``, ``STALE``)."""
    return _NAMES.get(int(level), str(level))


class DiagnosticsPublisher:
    """Publish node health on the contract's ``/diagnostics`` topic.

    Parameters
    ----------
    node : rclpy.node.Node
        Owning node; its name prefixes every status name.
    period_s : float
        Publication period of the full status array [s].
    hardware_id : str
        ``hardware_id`` field of every status.
    """

    def __init__(self, node, period_s: float = 1.0, hardware_id: str = "lambda-testbed"):
        self._node = node
        self._hardware_id = hardware_id
        self._lock = threading.Lock()
        self._status: dict[str, tuple[int, str, dict[str, str]]] = {}
        self._pub = node.create_publisher(
            contract.msg_class(contract.DIAGNOSTICS),
            contract.DIAGNOSTICS.name,
            contract.qos_profile(contract.DIAGNOSTICS),
        )
        self._timer = node.create_timer(period_s, self.publish)

    def set(self, component: str, level: int, message: str, **values) -> None:
        """Set the status of one component; publish at once if its level changed.

        Parameters
        ----------
        component : str
            Short name, e.g. ``"controller"`` or ``"feedback"``.
        level : int
            ``OK``, ``WARN``, ``ERROR`` or ``STALE``.
        message : str
            Human-readable reason.
        **values
            Key/value pairs (converted with ``str``).
        """
        with self._lock:
            old = self._status.get(component)
            self._status[component] = (int(level), message, {k: str(v) for k, v in values.items()})
        if old is None or old[0] != int(level):
            self.publish()

    def get(self, component: str) -> tuple[int, str, dict[str, str]] | None:
        """Return ``(level, message, values)`` of a component, or None."""
        with self._lock:
            return self._status.get(component)

    def worst_level(self) -> int:
        """Return the highest level over all components (OK if none)."""
        with self._lock:
            return max((s[0] for s in self._status.values()), default=OK)

    def publish(self) -> None:
        """Publish every component's status now."""
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        with self._lock:
            items = list(self._status.items())
        for component, (level, message, values) in items:
            st = DiagnosticStatus()
            st.level = bytes([level])
            st.name = f"{self._node.get_name()}: {component}"
            st.message = message
            st.hardware_id = self._hardware_id
            st.values = [KeyValue(key=k, value=v) for k, v in values.items()]
            msg.status.append(st)
        self._pub.publish(msg)
