"""Echo node for benchmarks/graph.py: answers every ``bench/ping`` DriveFeedback with a ``bench/pong`` TorqueCommand.

The smallest node that does what the controller does on the lockstep contract (one command per
feedback, same ``step``), so the ping-pong round trip through it is the middleware floor.
"""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from traction_msgs.msg import DriveFeedback, TorqueCommand

from traction_plant.node import COMMAND_SUB_QOS, CONTROL_QOS
from traction_plant.node_runner import make_executor


class Echo(Node):
    """bench/ping -> bench/pong."""

    def __init__(self) -> None:
        super().__init__("bench_echo")
        self.pub = self.create_publisher(TorqueCommand, "bench/pong", CONTROL_QOS)
        self.create_subscription(DriveFeedback, "bench/ping", self._on_ping, COMMAND_SUB_QOS)

    def _on_ping(self, m: DriveFeedback) -> None:
        self.pub.publish(TorqueCommand(header=m.header, step=m.step, torque_reference_nm=m.motor_speed_rad_s))


def main() -> None:
    rclpy.init()
    node = Echo()
    executor = make_executor(default="events")  # $TRACTION_EXECUTOR, as every node
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
