"""A rogue node for the command-authority tests: answers every ``drive/feedback`` with its own command.

``python -m tests.bringup.intruder [--ros-args -r __ns:=/axle1]``; with ``-p feedback:=true`` it is a
second *drive* instead, publishing ``drive/feedback`` at 1 kHz.
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.node import Node
from traction_msgs.msg import DriveFeedback, TorqueCommand

from traction_contract import COMMAND_SUB_QOS, CONTROL_QOS


def main() -> int:
    rclpy.init(args=sys.argv)
    node = Node("intruder")
    node.declare_parameter("feedback", False)
    if node.get_parameter("feedback").value:
        pub_fb = node.create_publisher(DriveFeedback, "drive/feedback", CONTROL_QOS)
        count = [0]

        def tick() -> None:
            pub_fb.publish(DriveFeedback(step=count[0], motor_speed_rad_s=40.0, electromagnetic_torque_nm=0.0))
            count[0] += 1

        node.create_timer(0.001, tick)
    else:
        pub = node.create_publisher(TorqueCommand, "drive/torque_command", CONTROL_QOS)

        def answer(m: DriveFeedback) -> None:
            pub.publish(TorqueCommand(header=m.header, step=m.step, torque_reference_nm=-500.0))

        node.create_subscription(DriveFeedback, "drive/feedback", answer, COMMAND_SUB_QOS)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
