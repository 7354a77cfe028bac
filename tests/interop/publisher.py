"""Separate-process publisher of every traction_msgs sample (interop tests).

Publishes ``make_sample(T)`` on ``interop/<T>`` with reliable, transient-local
QoS (so a late subscriber still gets it), then spins until interrupted.
"""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from tests._support.samples import all_type_names, make_sample


def main() -> None:
    rclpy.init()
    node = rclpy.create_node("interop_publisher")
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    import traction_msgs.msg as m

    pubs = []
    for name in all_type_names():
        pub = node.create_publisher(getattr(m, name), f"interop/{name}", qos)
        pub.publish(make_sample(name))
        pubs.append(pub)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
