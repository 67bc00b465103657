"""Plant simulator of the hybrid test bed (thesis Ch. 2-3).

ROS node (skeleton until its issue fills it in).
"""

from __future__ import annotations

import sys

from rclpy.node import Node

from lambda_common.diagnostics import OK, DiagnosticsPublisher
from lambda_common.runtime import run_node


class PlantSimNode(Node):
    """Plant simulator of the hybrid test bed (thesis Ch. 2-3).

    Declares its parameters and publishes diagnostics; the behaviour lands with its issue.
    """

    def __init__(self, **kwargs):
        super().__init__("plant_sim", **kwargs)
        self.declare_parameter("parameter_file", "")
        self.declare_parameter("publish_rate_hz", 100.0)
        self.declare_parameter("accelerated", False)
        self.declare_parameter("seed", 0)
        self.diagnostics = DiagnosticsPublisher(self)
        self.diagnostics.set("node", OK, "started")
        self.get_logger().info("plant_sim started")


def main(args=None) -> int:
    """Entry point of ``ros2 run lambda_plant_sim plant_sim``."""
    return run_node(PlantSimNode, args)


if __name__ == "__main__":
    sys.exit(main())
