"""MCAP recorder of experiment topics: ROS node (skeleton until its issue fills it in)."""

from __future__ import annotations

import sys

from rclpy.node import Node

from lambda_common.diagnostics import OK, DiagnosticsPublisher
from lambda_common.runtime import run_node


class RecorderNode(Node):
    """MCAP recorder of experiment topics.

    Declares its parameters and publishes diagnostics; the behaviour lands with its issue.
    """

    def __init__(self, **kwargs):
        super().__init__("recorder", **kwargs)
        self.declare_parameter("output_dir", "bags/recording")
        self.declare_parameter("topics", [""])
        self.diagnostics = DiagnosticsPublisher(self)
        self.diagnostics.set("node", OK, "started")
        self.get_logger().info("recorder started")


def main(args=None) -> int:
    """Entry point of ``ros2 run lambda_experiments recorder``."""
    return run_node(RecorderNode, args)


if __name__ == "__main__":
    sys.exit(main())
