"""CAN gateway to the test bed: ROS node (skeleton until its issue fills it in)."""

from __future__ import annotations

import sys

from rclpy.node import Node

from lambda_common.diagnostics import OK, DiagnosticsPublisher
from lambda_common.runtime import run_node


class CanGatewayNode(Node):
    """CAN gateway to the test bed.

    Declares its parameters and publishes diagnostics; the behaviour lands with its issue.
    """

    def __init__(self, **kwargs):
        super().__init__("can_gateway", **kwargs)
        self.declare_parameter("interface", "virtual")
        self.declare_parameter("channel", "lambda_testbed")
        self.declare_parameter("bitrate", 250000)
        self.diagnostics = DiagnosticsPublisher(self)
        self.diagnostics.set("node", OK, "started")
        self.get_logger().info("can_gateway started")


def main(args=None) -> int:
    """Entry point of ``ros2 run can_gateway can_gateway``."""
    return run_node(CanGatewayNode, args)


if __name__ == "__main__":
    sys.exit(main())
