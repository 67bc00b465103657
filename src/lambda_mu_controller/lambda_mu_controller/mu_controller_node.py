"""mu-controller driving the EM inverter command: ROS node (skeleton until its issue fills it in)."""

from __future__ import annotations

import sys

from rclpy.node import Node

from lambda_common.diagnostics import OK, DiagnosticsPublisher
from lambda_common.runtime import run_node


class MuControllerNode(Node):
    """mu-controller driving the EM inverter command.

    Declares its parameters and publishes diagnostics; the behaviour lands with its issue.
    """

    def __init__(self, **kwargs):
        super().__init__("mu_controller", **kwargs)
        self.declare_parameter("period_s", 0.01)
        self.declare_parameter("command_min_v", -0.1)
        self.declare_parameter("command_max_v", 0.1)
        self.diagnostics = DiagnosticsPublisher(self)
        self.diagnostics.set("node", OK, "started")
        self.get_logger().info("mu_controller started")


def main(args=None) -> int:
    """Entry point of ``ros2 run lambda_mu_controller mu_controller``."""
    return run_node(MuControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
