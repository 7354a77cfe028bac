"""A drive written with rclpy's default QoS connects (issue 16, item 9: the compatible-reader rule).

``create_publisher(DriveFeedback, "drive/feedback", 10)`` offers reliable, volatile, depth 10. The estimator's
reader asks for transient local (it wants the samples a late discovery would miss from the simulated drive);
before :class:`traction_plant.managed.Follower` it was never matched and the estimator received nothing,
silently apart from a DDS warning. Now every node's reader re-subscribes to match what the publishers offer.
"""

from __future__ import annotations

from typing import Any

import pytest

pytestmark = pytest.mark.ros


def test_a_default_qos_drive_is_heard_by_the_estimator_and_the_controller(
    ros_node: Any, ros_env: dict[str, str]
) -> None:
    from traction_msgs.msg import DriveFeedback, TorqueCommand, VirtualSensors

    from traction_bringup.processes import NodeProcess, spin_until
    from traction_contract import COMMAND_SUB_QOS

    estimates: dict[int, int] = {}
    commands: dict[int, float] = {}
    ros_node.create_subscription(
        VirtualSensors, "/estimator/virtual_sensors", lambda m: estimates.__setitem__(m.step, m.status), COMMAND_SUB_QOS
    )
    ros_node.create_subscription(
        TorqueCommand, "/drive/torque_command", lambda m: commands.__setitem__(m.step, m.torque_reference_nm), 10
    )
    drive = ros_node.create_publisher(DriveFeedback, "/drive/feedback", 10)  # rclpy defaults: reliable, volatile
    est = NodeProcess("traction_estimator.node", [], env=ros_env, name="estimator")
    ctrl = NodeProcess("traction_controller.node", ["--ros-args", "-p", "feedback_timeout_s:=0.0"], env=ros_env)
    with est, ctrl:
        spin_until(ros_node, lambda: drive.get_subscription_count() >= 2, 60, "both readers matched", [est, ctrl])
        for k in range(50):
            fb = DriveFeedback(step=k, motor_speed_rad_s=40.0, electromagnetic_torque_nm=2000.0)
            fb.header.stamp.sec, fb.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
            drive.publish(fb)

            def answered(k: int = k) -> bool:
                return k in commands and k in estimates

            spin_until(ros_node, answered, 10, f"step {k} answered", [est, ctrl])
        assert sorted(estimates) == sorted(commands) == list(range(50))
        assert "re-subscribed to match it" in est.output()  # it says what it did
