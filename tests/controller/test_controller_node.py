"""The controller node in its own process, over DDS: the core's commands, status, FAULT and bad parameters."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any

import pytest

from tests._support.nodes import run_to_exit
from traction_controller.controller_design import build_core
from traction_controller.core import Scheme, State
from traction_controller.speed import PIParameters, SlipReference

pytestmark = pytest.mark.ros

N = 400
NAN_STEP = 300
#: how long the far ends get to match after this side's have, s (the test's step 0)
SETTLE_S = 1.0


def _all_matched(endpoints: Any) -> bool:
    """Every publisher has a matched subscription and every subscription a matched publisher."""
    return all(
        (e.get_subscription_count() if hasattr(e, "get_subscription_count") else e.get_publisher_count()) >= 1
        for e in endpoints
    )


def _answered(got: dict[int, float], step: int) -> Callable[[], bool]:
    return lambda: step in got


def test_controller_node_answers_like_the_core(ros_node: Any, ros_env: dict[str, str]) -> None:
    from traction_msgs.msg import ControllerStatus, DriveFeedback, TorqueCommand, VehicleSpeed

    from traction_bringup.processes import NodeProcess, spin_until
    from traction_contract import COMMAND_SUB_QOS, CONTROL_QOS, LATCHED_QOS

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
    cmd_sub = ros_node.create_subscription(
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
        # graph entries are not matched endpoints: a volatile step 0 sent before the match is lost
        matched = (pub_fb, pub_v, cmd_sub)
        spin_until(ros_node, lambda: _all_matched(matched), 20, "matched endpoints", [proc])
        # and this side sees only its own ends matched: the controller's readers and writer match on their own
        # schedule (a speed of step 0 lost there holds feedback 0 until a feedback 1 that never comes), so wait
        # as the plant waits lockstep.start_delay_s once it sees its ends matched
        settled = time.monotonic() + SETTLE_S
        spin_until(ros_node, lambda: time.monotonic() > settled, SETTLE_S + 20, "the settling", [proc])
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
        ("scheme:=virtual_absorber_case3", "is an analysis-only scheme (traction damping-limit)"),
        ("scheme:=telepathy", "unknown"),
        ("drivetrain:=nope", "nope"),
    ],
)
def test_bad_parameters_stop_the_node_with_a_message(ros_env: dict[str, str], arg: str, message: str) -> None:
    res = run_to_exit([sys.executable, "-m", "traction_controller.node", "--ros-args", "-p", arg], ros_env)
    assert res.returncode == 2 and message in res.stderr, res.stderr


def test_scheme_and_gains_change_at_run_time_bumplessly(ros_node: Any, ros_env: dict[str, str]) -> None:
    """set_parameters on the running node: standard -> modal_state and a new K_p, no torque step; bad -> refused."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from traction_msgs.msg import DriveFeedback, ReducedModel, TorqueCommand

    from traction_bringup.processes import GraphTimeoutError, NodeProcess, spin_until
    from traction_contract import COMMAND_SUB_QOS, CONTROL_QOS, LATCHED_QOS

    got: dict[int, float] = {}
    cmd_sub = ros_node.create_subscription(
        TorqueCommand,
        "/drive/torque_command",
        lambda m: got.__setitem__(m.step, m.torque_reference_nm),
        COMMAND_SUB_QOS,
    )
    pub_fb = ros_node.create_publisher(DriveFeedback, "/drive/feedback", CONTROL_QOS)
    client = ros_node.create_client(SetParameters, "/controller/set_parameters")

    def feed(k: int) -> None:
        fb = DriveFeedback(step=k, motor_speed_rad_s=40.0 + 0.002 * k, electromagnetic_torque_nm=4000.0)
        fb.header.stamp.sec, fb.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
        pub_fb.publish(fb)
        if k == 0:
            # the node's publisher shows before it is active (its configure builds the scheme: slow on a loaded
            # machine), and an inactive node drops what comes: offer step 0 again until it is answered
            for _ in range(30):
                try:
                    return spin_until(ros_node, _answered(got, 0), 2, "the command of step 0", [proc])
                except GraphTimeoutError:
                    pub_fb.publish(fb)
        spin_until(ros_node, _answered(got, k), 10, f"the command of step {k}", [proc])

    def set_params(**values: object) -> Any:
        req = SetParameters.Request()
        for name, v in values.items():
            pv = (
                ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)
                if isinstance(v, str)
                else ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(v))  # type: ignore[arg-type]
            )
            req.parameters.append(Parameter(name=name.replace("__", "."), value=pv))
        fut = client.call_async(req)
        spin_until(ros_node, fut.done, 20, "set_parameters", [proc])
        return fut.result().results[0]

    args = ["--ros-args", "-p", "scheme:=standard", "-p", "slip_reference.slips_m_s:=[0.0, 0.01]"]  # unsaturated
    proc = NodeProcess("traction_controller.node", args, env=ros_env, name="controller")
    with proc:
        proc.wait_for_topics(ros_node, publishers={"/drive/torque_command": 1}, subscribers={"/drive/feedback": 1})
        spin_until(ros_node, lambda: _all_matched((pub_fb, cmd_sub)), 20, "matched endpoints", [proc])
        spin_until(ros_node, client.service_is_ready, 20, "the parameter service", [proc])
        for k in range(200):
            feed(k)
        res = set_params(scheme="modal_state", kp_nms_per_rad=1500.0)
        assert res.successful, res.reason
        for k in range(200, 260):
            feed(k)
        bad = set_params(scheme="telepathy")
        assert not bad.successful and "parameter scheme 'telepathy' is unknown; available: standard" in bad.reason
        fixed = set_params(dt_s=0.002)
        assert not fixed.successful and "Trying to set a read-only parameter: dt_s" in fixed.reason
        # a wear estimate, then a scheme change: the rebuilt core re-adapts to it (not to the design stage)
        pub_model = ros_node.create_publisher(ReducedModel, "/estimator/reduced_model", LATCHED_QOS)
        pub_model.publish(ReducedModel(revision=7, wheel_radius_ratio=0.95, rubber_stiffness_ratio=1.0))
        spin_until(ros_node, lambda: "revision 7 (r_w' 0.9500" in proc.output(100_000), 60, "the wear estimate", [proc])
        assert set_params(scheme="virtual_absorber").successful
        feed(260)
        assert proc.stop() == 0, proc.output()
        log = proc.output(100_000)
    assert "reconfigured at step 199" in log and "kp_nms_per_rad = 1500.0" in log, log[-2000:]
    assert "revision 7 (r_w' 0.9500, c_r' 1.000): modal_state: design stage kept" in log, log[-2000:]
    assert "scheme = 'virtual_absorber'; virtual absorber re-tuned" in log, log[-2000:]
    steady = max(abs(got[k + 1] - got[k]) for k in range(150, 199))
    jump = abs(got[200] - got[199])
    print(f"\nlargest step-to-step change before {steady:.1f} N*m, at the switch {jump:.1f} N*m")
    assert jump < 5 * steady + 50.0  # bumpless: no step beyond the ordinary change
