"""The controller node in its own process, over DDS: the core's commands, status, FAULT and bad parameters."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable
from typing import Any

import pytest

from traction_controller.core import Scheme, State, build_core
from traction_controller.speed import PIParameters, SlipReference

pytestmark = pytest.mark.ros

N = 400
NAN_STEP = 300


def _answered(got: dict[int, float], step: int) -> Callable[[], bool]:
    return lambda: step in got


def test_controller_node_answers_like_the_core(ros_node: Any, ros_env: dict[str, str]) -> None:
    from traction_msgs.msg import ControllerStatus, DriveFeedback, TorqueCommand, VehicleSpeed

    from traction_bringup.processes import NodeProcess, spin_until
    from traction_plant.node import COMMAND_SUB_QOS, CONTROL_QOS, LATCHED_QOS

    speeds = [40.0 + 0.01 * k + (0.5 if k % 7 == 0 else 0.0) for k in range(N)]
    speeds[NAN_STEP] = float("nan")
    torques = [3000.0 + 5.0 * k for k in range(N)]
    ground = [5.0 + 0.001 * k for k in range(N)]
    # offline: the same core, the same inputs
    core = build_core(Scheme.MODAL_STATE, PIParameters(), "branched")
    ref = SlipReference((0.0, 0.4), (0.0, 0.75))
    want = []
    for k in range(N):
        w_ref = ref.motor_speed_reference(k * 1e-3, ground[k], 0.575, 4.0) if speeds[k] == speeds[k] else float("nan")
        want.append(core.step(k, w_ref, speeds[k], torques[k]))
    assert core.state is State.FAULT

    got: dict[int, float] = {}
    status: list[Any] = []
    ros_node.create_subscription(
        TorqueCommand,
        "/drive/torque_command",
        lambda m: got.__setitem__(m.step, m.torque_reference_nm),
        COMMAND_SUB_QOS,
    )
    ros_node.create_subscription(ControllerStatus, "/controller/status", status.append, LATCHED_QOS)
    pub_fb = ros_node.create_publisher(DriveFeedback, "/drive/feedback", CONTROL_QOS)
    pub_v = ros_node.create_publisher(VehicleSpeed, "/vehicle/speed", CONTROL_QOS)
    args = ["--ros-args", "-p", "scheme:=modal_state", "-p", "status_period_s:=0.05"]
    proc = NodeProcess("traction_controller.node", args, env=ros_env, name="controller")
    with proc:
        proc.wait_for_topics(
            ros_node, publishers={"/drive/torque_command": 1}, subscribers={"/drive/feedback": 1, "/vehicle/speed": 1}
        )
        for k in range(N):
            stamp = divmod(k * 1_000_000, 1_000_000_000)
            v = VehicleSpeed(step=k, speed_m_s=ground[k])
            v.header.stamp.sec, v.header.stamp.nanosec = stamp
            pub_v.publish(v)
            fb = DriveFeedback(step=k, motor_speed_rad_s=speeds[k], electromagnetic_torque_nm=torques[k])
            fb.header.stamp.sec, fb.header.stamp.nanosec = stamp
            pub_fb.publish(fb)
            spin_until(ros_node, _answered(got, k), 10, f"the command of step {k}", [proc])
        spin_until(ros_node, lambda: any(s.state == ControllerStatus.STATE_FAULT for s in status), 5, "FAULT", [proc])
        assert proc.stop() == 0, proc.output()
    for k in range(N):
        assert got[k] == pytest.approx(want[k], rel=1e-9, abs=1e-6), k
    fault = next(s for s in status if s.state == ControllerStatus.STATE_FAULT)
    assert "motor_speed_rad_s = nan" in fault.transition_cause
    assert fault.scheme == ControllerStatus.SCHEME_MODAL_STATE


@pytest.mark.parametrize(
    ("arg", "message"),
    [
        ("scheme:=virtual_absorber_case3", "not implemented yet"),
        ("scheme:=telepathy", "unknown"),
        ("drivetrain:=nope", "nope"),
    ],
)
def test_bad_parameters_stop_the_node_with_a_message(ros_env: dict[str, str], arg: str, message: str) -> None:
    res = subprocess.run(
        [sys.executable, "-m", "traction_controller.node", "--ros-args", "-p", arg],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert res.returncode == 2 and message in res.stderr, res.stderr
