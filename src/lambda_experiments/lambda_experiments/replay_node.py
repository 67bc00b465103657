"""Replay of recorded test-bed bags: ROS node (skeleton until its issue fills it in)."""

from __future__ import annotations

import sys

from rclpy.node import Node

from lambda_common.diagnostics import OK, DiagnosticsPublisher
from lambda_common.runtime import run_node


class ReplayNode(Node):
    """Replay of recorded test-bed bags.

    Declares its parameters and publishes diagnostics; the behaviour lands with its issue.
    """

    def __init__(self, **kwargs):
        super().__init__("replay", **kwargs)
        self.declare_parameter("bags", [""])
        self.declare_parameter("rate", 1.0)
        self.diagnostics = DiagnosticsPublisher(self)
        self.diagnostics.set("node", OK, "started")
        self.get_logger().info("replay started")


def main(args=None) -> int:
    """Entry point of ``ros2 run lambda_experiments replay``."""
    return run_node(ReplayNode, args)


if __name__ == "__main__":
    sys.exit(main())
