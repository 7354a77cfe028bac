"""Managed nodes over the standard lifecycle_msgs services, from another process."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import pytest

from traction_bringup.lifecycle_manager import LifecycleManager, RemoteMember
from traction_bringup.processes import NodeProcess

pytestmark = pytest.mark.ros


def _member(ros_node: Any, proc: NodeProcess, fqn: str) -> RemoteMember:
    """A lifecycle client of ``fqn``; its ``spin`` is the only executor of ``ros_node`` in the test (a node
    moved into another executor and back lost its service responses here)."""
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=ros_node.context)
    executor.add_node(ros_node)
    m = RemoteMember(
        fqn.rsplit("/", 1)[1], ros_node, lambda t: executor.spin_once(timeout_sec=t), fqn, proc.check_alive
    )
    m.wait_for_services(60.0)
    return m


def _wait(m: RemoteMember, predicate: Callable[[], bool], timeout_s: float, what: str) -> None:
    """Spin the member's executor until ``predicate()``."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        m.alive()
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        m.spin(0.02)


def _spin_for(m: RemoteMember, seconds: float) -> None:
    end = time.monotonic() + seconds
    _wait(m, lambda: time.monotonic() > end, seconds + 5, "")


def test_estimator_through_every_transition(ros_node: Any, ros_env: dict[str, str]) -> None:
    """configure creates the entities, activate publishes, deactivate stops, cleanup releases, shutdown exits."""
    from traction_msgs.msg import DriveFeedback, ReducedModel, VirtualSensors

    from traction_contract import CONTROL_QOS, LATCHED_QOS

    models: list[Any] = []
    sensors: list[Any] = []
    ros_node.create_subscription(ReducedModel, "/estimator/reduced_model", models.append, LATCHED_QOS)
    ros_node.create_subscription(VirtualSensors, "/estimator/virtual_sensors", sensors.append, CONTROL_QOS)
    fb = ros_node.create_publisher(DriveFeedback, "/drive/feedback", CONTROL_QOS)
    with NodeProcess("traction_estimator.node", ["--ros-args", "-p", "autostart:=false"], env=ros_env) as proc:
        est = _member(ros_node, proc, "/estimator")
        mgr = LifecycleManager({"estimator": est})
        assert est.get_state() == "unconfigured"
        assert ros_node.count_publishers("/estimator/virtual_sensors") == 0  # nothing before configure
        mgr.change("estimator", "configure")
        assert est.get_state() == "inactive"
        _wait(est, lambda: ros_node.count_publishers("/estimator/virtual_sensors") == 1, 20, "publisher")
        _wait(est, lambda: fb.get_subscription_count() >= 1, 20, "estimator on drive/feedback")
        for k in range(5):  # inactive: fed, but silent
            fb.publish(DriveFeedback(step=k, motor_speed_rad_s=40.0, electromagnetic_torque_nm=1000.0))
        mgr.change("estimator", "activate")
        assert est.get_state() == "active"
        _wait(est, lambda: len(models) >= 1, 20, "the start-up reduced model")
        assert not sensors
        for k in range(5, 25):
            fb.publish(DriveFeedback(step=k, motor_speed_rad_s=40.0, electromagnetic_torque_nm=1000.0))
        _wait(est, lambda: len(sensors) >= 20, 20, "virtual sensors while active")
        assert [m.step for m in sensors] == list(range(5, 25))
        mgr.change("estimator", "deactivate")
        n = len(sensors)
        for k in range(25, 30):
            fb.publish(DriveFeedback(step=k, motor_speed_rad_s=40.0, electromagnetic_torque_nm=1000.0))
        _spin_for(est, 1.0)
        assert est.get_state() == "inactive"
        mgr.change("estimator", "cleanup")
        assert est.get_state() == "unconfigured"
        _wait(est, lambda: ros_node.count_publishers("/estimator/virtual_sensors") == 0, 20, "released")
        assert len(sensors) == n  # nothing published while inactive
        mgr.change("estimator", "configure")  # configure again after cleanup
        assert est.get_state() == "inactive"
        mgr.change("estimator", "shutdown")  # finalized: the process exits by itself
        proc.popen.wait(timeout=30)  # type: ignore[union-attr]
        assert proc.returncode == 0, proc.output()
    assert [(r["transition"], r["success"]) for r in mgr.as_list()] == [
        ("configure", True),
        ("activate", True),
        ("deactivate", True),
        ("cleanup", True),
        ("configure", True),
        ("shutdown", True),
    ]


def test_a_bad_parameter_fails_configure_and_names_it(ros_node: Any, ros_env: dict[str, str]) -> None:
    args = ["--ros-args", "-p", "autostart:=false", "-p", "identification.window_s:=-3.0"]
    with NodeProcess("traction_estimator.node", args, env=ros_env) as proc:
        est = _member(ros_node, proc, "/estimator")
        ok, reason = est.change_state("configure")
        assert not ok and "refused" in reason
        assert est.get_state() == "unconfigured"  # a failed configure leaves it unconfigured, alive
        _wait(est, lambda: "identification.window_s" in proc.output(), 20, "the log naming it")
        assert "-3.0" in proc.output()
        est.change_state("shutdown")


def test_plant_deactivation_ramps_the_torque_to_zero(ros_node: Any, ros_env: dict[str, str]) -> None:
    """Deactivating the drive mid-run ramps T* to zero at watchdog.ramp_nm_per_s, publishing every ramp step."""
    from traction_msgs.msg import DriveFeedback, DriveTrainState, TorqueCommand

    from traction_contract import COMMAND_SUB_QOS, CONTROL_QOS

    states: list[Any] = []
    cmd = ros_node.create_publisher(TorqueCommand, "/drive/torque_command", CONTROL_QOS)

    def answer(m: Any) -> None:
        cmd.publish(TorqueCommand(header=m.header, step=m.step, torque_reference_nm=5000.0))

    ros_node.create_subscription(DriveFeedback, "/drive/feedback", answer, COMMAND_SUB_QOS)
    ros_node.create_subscription(DriveTrainState, "/plant/state", states.append, CONTROL_QOS)
    args = ["--ros-args", "-p", "autostart:=false", "-p", "duration_s:=0.0", "-p", "lockstep.start_delay_s:=0.1"]
    with NodeProcess("traction_plant.node", args, env=ros_env) as proc:
        plant = _member(ros_node, proc, "/plant")
        plant.change_state("configure")
        plant.change_state("activate")
        _wait(plant, lambda: len(states) >= 300, 60, "300 lockstep steps")
        ok, _ = plant.change_state("deactivate")
        assert ok and plant.get_state() == "inactive"
        _spin_for(plant, 1.0)  # the ramp steps (some may have arrived while the request was answered)
        plant.change_state("shutdown")
        proc.popen.wait(timeout=30)  # type: ignore[union-attr]
    steps = [m.step for m in states]
    assert steps == list(range(len(steps)))  # every step, in order, ramp included
    # the ramp: 5000 N*m at 50 kN*m/s and 1 ms = the last 100 steps (the actuator lags the reference a little)
    torques = [m.electromagnetic_torque_nm for m in states]
    assert torques[-101] == pytest.approx(5000.0, rel=0.05)
    assert all(b <= a + 1.0 for a, b in zip(torques[-95:], torques[-94:], strict=False))  # falling
    assert torques[-50] == pytest.approx(2500.0, abs=300.0)
    assert abs(torques[-1]) < 300.0


class _RacingMember:
    """A member that leaves ``active`` by itself just before the manager's deactivate arrives (a finished run),
    or refuses and stays (a real failure)."""

    def __init__(self, name: str, deactivates_itself: bool) -> None:
        self.name, self.state, self.itself = name, "active", deactivates_itself

    def change_state(self, transition: str) -> tuple[bool, str]:
        if self.itself:
            self.state = "inactive"
        return False, f"{transition} refused in state {self.state}"

    def get_state(self) -> str:
        return self.state


def test_a_node_that_deactivated_itself_first_is_no_failed_transition() -> None:
    racing, stuck = _RacingMember("plant", True), _RacingMember("controller", False)
    manager = LifecycleManager({"plant": racing, "controller": stuck})
    manager.deactivate("plant")
    manager.deactivate("controller")
    plant, controller = manager.as_list()
    assert plant["success"] and plant["reason"].startswith("the node deactivated itself first")
    assert not controller["success"] and controller["reason"] == "deactivate refused in state active"
