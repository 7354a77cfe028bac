"""The estimator node in its own process, over DDS: virtual sensors equal the core, bad feedback, identify service."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from tests._support.closed_loop import ramp_hold, run_pi
from tests._support.nodes import run_to_exit
from traction_estimator.core import VirtualSensorCore
from traction_estimator.estimation import load_design_stage
from traction_plant.adhesion import AdhesionCondition
from traction_plant.components import AdhesionProfile
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import PlantConfig

pytestmark = pytest.mark.ros

N = 17_000
NAN_STEP = 3000
GAP = range(5000, 5004)  # never sent


def _feedback_run() -> dict[str, np.ndarray]:
    segs = AdhesionProfile.constant(AdhesionCondition.CURVE_I).segments
    profile = AdhesionProfile(segs, fluctuation_std=0.1, fluctuation_time_constant_s=0.002)
    params = load_drivetrain("branched", 0.949, 1.625)
    return run_pi(PlantConfig(params, adhesion=profile, seed=1), N * 1e-3, ramp_hold(0.75), kp=700.0)


def _at_least(received: dict[int, Any], count: int) -> Callable[[], bool]:
    return lambda: len(received) >= count


def test_estimator_node_over_dds(ros_node: Any, ros_env: dict[str, str]) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from std_srvs.srv import Trigger
    from traction_msgs.msg import DriveFeedback, ReducedModel, VirtualSensors

    from traction_bringup.processes import NodeProcess, spin_until
    from traction_contract import CONTROL_QOS, LATCHED_QOS

    run = _feedback_run()
    speed = run["w1_meas"].copy()
    speed[NAN_STEP] = float("nan")
    sent = [k for k in range(N) if k not in GAP]
    # the offline truth: the same samples through the same core
    core = VirtualSensorCore(load_design_stage("branched"), window_s=16.0)
    want = {}
    for k in sent:
        core.step(k, float(speed[k]), float(run["te_est"][k]))
        want[k] = (int(core.status), core.reading.wheelset_shaft_torque_nm, core.reading.adhesion_torque_nm)
    offline_record = core.identify()

    got: dict[int, Any] = {}
    models: list[Any] = []
    diags: list[Any] = []
    ros_node.create_subscription(
        VirtualSensors, "/estimator/virtual_sensors", lambda m: got.__setitem__(m.step, m), CONTROL_QOS
    )
    ros_node.create_subscription(ReducedModel, "/estimator/reduced_model", models.append, LATCHED_QOS)
    ros_node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, CONTROL_QOS)
    pub = ros_node.create_publisher(DriveFeedback, "/drive/feedback", CONTROL_QOS)
    client = ros_node.create_client(Trigger, "/estimator/identify")
    args = ["--ros-args", "-p", "identification.window_s:=16.0", "-p", "diagnostics_period_s:=0.2"]
    proc = NodeProcess("traction_estimator.node", args, env=ros_env, name="estimator")
    with proc:
        proc.wait_for_topics(ros_node, publishers={"/estimator/reduced_model": 1}, subscribers={"/drive/feedback": 1})
        spin_until(ros_node, lambda: len(models) >= 1, 10, "the start-up reduced model", [proc])
        assert models[0].revision == 1 and models[0].method == ReducedModel.METHOD_PARAMETER_ESTIMATION

        def call() -> Any:
            fut = client.call_async(Trigger.Request())
            spin_until(ros_node, fut.done, 30, "the identify service", [proc])
            return fut.result()

        assert client.wait_for_service(timeout_sec=10.0)
        early = call()  # nothing buffered yet: fails, keeps the model
        assert not early.success and "buffered" in early.message and "revision 1 kept" in early.message
        for i, k in enumerate(sent):
            msg = DriveFeedback(
                step=k, motor_speed_rad_s=float(speed[k]), electromagnetic_torque_nm=float(run["te_est"][k])
            )
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
            pub.publish(msg)
            if i % 200 == 199:  # let the estimator keep up (its reader queue is 5000 deep)
                spin_until(ros_node, _at_least(got, i - 1000), 30, "virtual sensors to keep up", [proc])
        spin_until(ros_node, lambda: len(got) >= len(sent), 60, "all virtual sensors", [proc])
        ok = call()
        assert ok.success, ok.message
        spin_until(ros_node, lambda: len(models) >= 2, 10, "the identified reduced model", [proc])
        spin_until(ros_node, lambda: len(diags) >= 2, 10, "diagnostics", [proc])
        assert proc.stop() == 0, proc.output()
        out = proc.output()

    assert sorted(got) == sent  # every sample answered, rejected ones included
    for k in sent:
        status, t67, z = want[k]
        m = got[k]
        assert m.status == status, k
        assert m.wheelset_shaft_torque_nm == pytest.approx(t67, rel=1e-9, abs=1e-6), k
        assert m.adhesion_torque_nm == pytest.approx(z, rel=1e-9, abs=1e-6), k
    assert got[NAN_STEP].status == VirtualSensors.STATUS_INPUT_REJECTED
    assert got[GAP.stop].status == VirtualSensors.STATUS_CONVERGING
    new = models[-1]
    assert new.revision == 2 and new.method == ReducedModel.METHOD_NATURAL_IDENTIFICATION
    assert new.omega2_rad_s == pytest.approx(offline_record.omega2_rad_s, rel=1e-9)
    assert new.wheel_radius_ratio == pytest.approx(offline_record.estimate.rw_ratio, rel=1e-9)
    assert new.gear_ratio == pytest.approx(4.0)
    summary = json.loads([line for line in out.splitlines() if line.startswith("{")][-1])
    assert summary["non_finite"] == 1 and summary["step_gaps"] == 1
    assert summary["identification_attempts"] == 2 and summary["identification_successes"] == 1
    assert any(st.name == "/estimator: estimator" for d in diags for st in d.status)


def test_estimator_node_rejects_bad_parameters(ros_env: dict[str, str]) -> None:
    import sys

    for arg, field in (("observer.zeta:=2.0", "observer.zeta"), ("drivetrain:=nope", "nope")):
        res = run_to_exit([sys.executable, "-m", "traction_estimator.node", "--ros-args", "-p", arg], ros_env)
        assert res.returncode == 2, res.stderr
        assert field in res.stderr
