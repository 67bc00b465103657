"""Virtual lambda sensor (thesis Ch. 2, Sec. 4.5): ROS node (skeleton until its issue fills it in)."""

from __future__ import annotations

import sys

from rclpy.node import Node

from lambda_common.diagnostics import OK, DiagnosticsPublisher
from lambda_common.runtime import run_node


class VirtualSensorNode(Node):
    """Virtual lambda sensor (thesis Ch. 2, Sec. 4.5).

    Declares its parameters and publishes diagnostics; the behaviour lands with its issue.
    """

    def __init__(self, **kwargs):
        super().__init__("virtual_sensor", **kwargs)
        self.declare_parameter("estimator", "four_input")
        self.declare_parameter("publish_rate_hz", 100.0)
        self.diagnostics = DiagnosticsPublisher(self)
        self.diagnostics.set("node", OK, "started")
        self.get_logger().info("virtual_sensor started")


def main(args=None) -> int:
    """Entry point of ``ros2 run lambda_virtual_sensor virtual_sensor``."""
    return run_node(VirtualSensorNode, args)


if __name__ == "__main__":
    sys.exit(main())
