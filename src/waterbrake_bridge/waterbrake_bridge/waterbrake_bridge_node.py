"""Water-brake load-profile bridge: ROS node (skeleton until its issue fills it in)."""

from __future__ import annotations

import sys

from rclpy.node import Node

from lambda_common.diagnostics import OK, DiagnosticsPublisher
from lambda_common.runtime import run_node


class WaterbrakeBridgeNode(Node):
    """Water-brake load-profile bridge.

    Declares its parameters and publishes diagnostics; the behaviour lands with its issue.
    """

    def __init__(self, **kwargs):
        super().__init__("waterbrake_bridge", **kwargs)
        self.declare_parameter("profile_file", "")
        self.declare_parameter("publish_rate_hz", 50.0)
        self.diagnostics = DiagnosticsPublisher(self)
        self.diagnostics.set("node", OK, "started")
        self.get_logger().info("waterbrake_bridge started")


def main(args=None) -> int:
    """Entry point of ``ros2 run waterbrake_bridge waterbrake_bridge``."""
    return run_node(WaterbrakeBridgeNode, args)


if __name__ == "__main__":
    sys.exit(main())
