"""Live view: stream the graph's contract topics to Foxglove over WebSocket (ROS node).

Test-bed engineers watch a run as it happens: this node subscribes to the contract topics and
logs every sample as JSON on a Foxglove WebSocket server (foxglove-sdk). Open Foxglove (desktop
or web), "Open connection" → "Foxglove WebSocket" → ``ws://127.0.0.1:8765``, and import the
shipped layout ``share/lambda_experiments/config/foxglove/lambda_testbed_layout.json`` (λ
virtual / physical / reference and in-cylinder truth, EM command, torques, p_im, N_tc, N_e,
diagnostics). Payloads are described in :mod:`lambda_experiments.live_view`.

The live view never slows the graph: it subscribes best-effort (a reliable publisher does not
wait for it), keeps only the newest samples, and forwards at most ``max_rate_hz`` samples per
topic and wall second (a viewer needs no more than the screen shows).

Parameters
----------
host : str
    Address the WebSocket server binds to; ``127.0.0.1`` by default. Any other address needs
    ``allow_remote:=true`` (the server has no authentication: only on a trusted lab network).
port : int
    TCP port (``8765``, Foxglove's default); 0 picks a free port (logged, and in diagnostics).
topics : string array
    Topics to stream; empty (default): every contract topic except ``/clock``.
max_rate_hz : float
    Samples per topic per wall second forwarded (1 ... 1000; default 50).
allow_remote : bool
    Allow ``host`` other than a loopback address.

All parameters are read at start; changing them at run time is refused (restart the node).
Diagnostics component ``live_view``: URL, forwarded and dropped (rate-limited) sample counts.
Started by ``ros2 run lambda_experiments live_view`` or the ``live_view:=true`` argument of the
launch files.
"""

from __future__ import annotations

import ipaddress
import sys
import time

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from lambda_common import contract
from lambda_common.diagnostics import ERROR, OK, DiagnosticsPublisher
from lambda_common.node_lifetime import explicit_lifetime
from lambda_common.runtime import run_node
from lambda_experiments import live_view

__all__ = ["PARAMETERS", "LiveViewNode", "check_parameters", "main"]

PARAMETERS = {
    "host": "127.0.0.1",
    "port": 8765,
    "topics": [""],
    "max_rate_hz": 50.0,
    "allow_remote": False,
}


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_parameters(values: dict) -> list[str]:
    """Return the reasons why a set of live-view parameters is not acceptable (empty: fine)."""
    out = []
    host, port, rate = values["host"], values["port"], values["max_rate_hz"]
    if not isinstance(host, str) or not host:
        out.append("host: must be a non-empty address")
    elif not _is_loopback(host) and not values["allow_remote"]:
        out.append(
            f"host: {host!r} is not a loopback address; the server has no authentication: "
            "set allow_remote:=true to bind it to a lab network on purpose"
        )
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        out.append(f"port: must be an integer in [0, 65535], got {port!r}")
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not 1.0 <= float(rate) <= 1000.0:
        out.append(f"max_rate_hz: must be in [1, 1000] Hz, got {rate!r}")
    for name in values["topics"]:
        if name and name not in contract.TOPICS:
            out.append(f"topics: {name!r} is not a contract topic")
    return out


@explicit_lifetime
class LiveViewNode(Node):
    """Subscribe to contract topics and log them on a Foxglove WebSocket server."""

    def __init__(self, **kwargs):
        super().__init__("live_view", **kwargs)
        for k, v in PARAMETERS.items():
            self.declare_parameter(k, v)
        self.diagnostics = DiagnosticsPublisher(self)
        values = {k: self.get_parameter(k).value for k in PARAMETERS}
        values["topics"] = [t for t in (values["topics"] or []) if t]
        self._server = None
        self._channels = {}
        self._forwarded = 0
        self._dropped = 0
        self.add_on_set_parameters_callback(self._on_set_parameters)
        problems = check_parameters(values)
        if problems:
            for p in problems:
                self.get_logger().error(p)
            self.diagnostics.set("live_view", ERROR, "; ".join(problems))
            return
        import foxglove  # only when the node really serves

        self._min_interval = 1.0 / float(values["max_rate_hz"])
        self._fox = foxglove.Context()
        try:
            self._server = foxglove.start_server(
                name="lambda-testbed", host=values["host"], port=int(values["port"]), context=self._fox
            )
        except Exception as exc:  # a port in use, an address not on this host
            reason = f"cannot start the WebSocket server on {values['host']}:{values['port']}: {exc}"
            self.get_logger().error(reason)
            self.diagnostics.set("live_view", ERROR, reason)
            return
        self.url = f"ws://{values['host']}:{self._server.port}"
        names = values["topics"] or list(live_view.DEFAULT_TOPICS)
        for name in names:
            topic = contract.by_name(name)
            ch = foxglove.Channel(name, schema=live_view.json_schema(topic), message_encoding="json", context=self._fox)
            qos = contract.qos_profile(topic)
            view_qos = QoSProfile(
                history=qos.history, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT, durability=qos.durability
            )
            state = {"channel": ch, "topic": topic, "last": -1e18}
            self._channels[name] = state
            self.create_subscription(
                contract.msg_class(topic), name, lambda msg, s=state: self._on_message(s, msg), view_qos
            )
        self.get_logger().info(
            f"live view on {self.url}: {len(names)} topics; in Foxglove: Open connection -> Foxglove WebSocket"
        )
        self._timer = self.create_timer(1.0, self._report)
        self._report()

    @property
    def port(self) -> int | None:
        """The TCP port the server listens on (None if it is not running)."""
        return None if self._server is None else int(self._server.port)

    def _on_set_parameters(self, params) -> SetParametersResult:
        names = ", ".join(p.name for p in params)
        return SetParametersResult(
            successful=False, reason=f"{names}: live-view parameters are read at start; restart the node"
        )

    def _on_message(self, state: dict, msg) -> None:
        now = time.monotonic()
        if now - state["last"] < self._min_interval:
            self._dropped += 1
            return
        state["last"] = now
        try:
            payload = live_view.to_json(state["topic"], msg)
        except (KeyError, ValueError, TypeError, OverflowError) as exc:
            self._dropped += 1
            self.get_logger().warn(f"{state['topic'].name}: not forwarded: {exc}", throttle_duration_sec=5.0)
            return
        log_time = live_view.stamp_ns(msg)
        if log_time is None:
            log_time = self.get_clock().now().nanoseconds
        state["channel"].log(payload, log_time=int(log_time))
        self._forwarded += 1

    def _report(self) -> None:
        self.diagnostics.set(
            "live_view",
            OK,
            f"serving {self.url}",
            url=self.url,
            topics=len(self._channels),
            forwarded=self._forwarded,
            rate_limited=self._dropped,
        )

    def destroy_node(self):
        """Stop the WebSocket server, then destroy the node."""
        if getattr(self, "_server", None) is not None:  # None: also a half-built node
            self._server.stop()
            self._server = None
        return super().destroy_node()


def main(args=None) -> int:
    """Console entry point ``live_view``."""
    return run_node(LiveViewNode, args)


if __name__ == "__main__":
    sys.exit(main())
