"""The vehicle plant node in its own process, over DDS: every axle on its /axle<i>/ contract, one /clock, a
lockstep that waits for every axle, vehicle/traction, and the refusals."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests._support.nodes import Probe, params_file, run_to_exit
from traction_plant.config import plant_config_from_parameters
from traction_plant.vehicle import RailConditions, VehicleSimulator, load_vehicle

pytestmark = pytest.mark.ros

AXLES = 4


def _command(axle: int, step: int) -> float:
    return (3000.0 + 400.0 * axle) * min(1.0, step / 100) + 500.0 * math.sin(step / (5.0 + axle))


def _process(ros_env: dict[str, str], params: Path) -> Any:
    from traction_bringup.processes import NodeProcess

    return NodeProcess("traction_plant.vehicle_node", ["--ros-args", "--params-file", str(params)], env=ros_env)


def _run(ros_node: Any, ros_env: dict[str, str], params: Path) -> str:
    """The vehicle node run to its end (exit 0) with the test's probes answering; its output."""
    from traction_bringup.processes import spin_until

    proc = _process(ros_env, params)
    with proc:
        spin_until(ros_node, lambda: proc.returncode is not None, 90, "the vehicle to finish", [proc])
        spin_until(ros_node, lambda: True, 0.5, "late messages")
        out = proc.output()
    assert proc.returncode == 0, out
    return out


def _traction(ros_node: Any) -> list[Any]:
    from traction_msgs.msg import VehicleTraction

    from traction_contract import CONTROL_QOS

    got: list[Any] = []
    ros_node.create_subscription(VehicleTraction, "/vehicle/traction", got.append, CONTROL_QOS)
    return got


def _clocks(ros_node: Any) -> list[Any]:
    from rosgraph_msgs.msg import Clock

    from traction_contract import CONTROL_QOS

    got: list[Any] = []
    ros_node.create_subscription(Clock, "/clock", got.append, CONTROL_QOS)
    return got


def test_a_vehicle_run_is_every_axle_on_its_contract_and_equals_the_core(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """Four probes, one per axle, answer different torques: each axle's topics carry every step, one /clock
    paces them all, and what is published is the vehicle core's (T67, axle loads, the tractive efforts)."""

    params = {
        "vehicle": "bobo_eurosprinter",
        "duration_s": 0.25,
        "adhesion.conditions": ["III"],
        "lockstep.discovery_settle_s": 0.5,
        "lockstep.min_subscribers": [0, 1, 0, 1],
    }
    probes = [Probe(ros_node, lambda m, a=a: (m.step, _command(a, m.step)), f"/axle{a}") for a in range(1, 5)]
    traction, clocks = _traction(ros_node), _clocks(ros_node)
    out = _run(ros_node, ros_env, params_file(tmp_path, **params))
    steps = list(range(251))
    for probe in probes:
        assert [m.step for m in probe.feedback] == steps
        assert [m.step for m in probe.states] == steps
    assert len(clocks) == 251 and [m.step for m in traction] == steps
    plant = {k: v for k, v in params.items() if k != "vehicle"}
    vehicle = load_vehicle("bobo_eurosprinter")
    cfg, _ = plant_config_from_parameters({**plant, "drivetrain": vehicle.drivetrains[0]})
    sim = VehicleSimulator(vehicle, cfg, RailConditions(0.02), load_shift=True)
    for k in steps:
        for a, probe in enumerate(probes, start=1):
            got = probe.states[k]
            assert got.wheelset_shaft_torque_nm == pytest.approx(sim.outputs(a).wheelset_shaft_torque_nm, abs=1e-6)
            assert probe.feedback[k].motor_speed_rad_s == sim.outputs(a).measured_motor_speed_rad_s
        np.testing.assert_allclose(traction[k].axle_loads_n, sim.axle_loads_n, rtol=1e-12)
        np.testing.assert_allclose(traction[k].axle_tractive_forces_n, sim.tractive_forces_n(), rtol=1e-12)
        assert traction[k].tractive_effort_applied_n == pytest.approx(sim.tractive_forces_n().sum(), rel=1e-12)
        assert traction[k].tractive_effort_available_n == pytest.approx(sim.available_forces_n().sum(), rel=1e-12)
        demanded = sum(_command(a, k - 1) for a in range(1, AXLES + 1)) if k else 0.0
        lever = sim.model.dt.gear_ratio() / sim.model.rw  # T* i_g / r_w
        assert traction[k].tractive_effort_demanded_n == pytest.approx(demanded * lever, rel=1e-12, abs=1e-9)
        if k < steps[-1]:
            sim.advance(np.array([_command(a, k) for a in range(1, AXLES + 1)]))
    # under traction the load shift unloads the leading axle most
    assert int(np.argmin(traction[-1].axle_loads_n)) == 0 and traction[-1].tractive_effort_demanded_n > 0
    assert "4 axles of bobo_eurosprinter" in out


def test_group_control_is_one_command_per_inverter_shared_by_the_machines_slope(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """The Bo'Bo'Bo' under group control: three probes, one per inverter in /group<g>, each answer one torque
    for two axles. Each group's feedback is the mean of its machines' measured speeds and torques; each axle's
    plant/state is the core advanced with T*_i = T*_c - k_s (omega_m,i - the group's mean), k_s = T_max p /
    (2 pi f_slip) written out here (T_max = 400 kN * 0.575 m / (6 * 4), two pole pairs, 1.5 Hz)."""
    from traction_msgs.msg import DriveTrainState

    from traction_contract import CONTROL_QOS

    params = {
        "vehicle": "bobobo_japanese",
        "duration_s": 0.2,
        "adhesion.conditions": ["III"],
        "lockstep.discovery_settle_s": 0.5,
        "lockstep.min_subscribers": [0, 1, 0, 1],
    }
    vehicle = load_vehicle("bobobo_japanese")
    groups = vehicle.groups
    probes = [Probe(ros_node, lambda m, g=g: (m.step, _command(g, m.step)), f"/group{g}") for g in (1, 2, 3)]
    states: dict[int, list[Any]] = {a: [] for a in range(1, 7)}
    for a, got in states.items():
        ros_node.create_subscription(DriveTrainState, f"/axle{a}/plant/state", got.append, CONTROL_QOS)
    out = _run(ros_node, ros_env, params_file(tmp_path, **params))
    steps = list(range(201))
    assert all([m.step for m in probe.feedback] == steps for probe in probes)
    assert all([m.step for m in states[a]] == steps for a in states)
    plant = {k: v for k, v in params.items() if k != "vehicle"}
    cfg, _ = plant_config_from_parameters({**plant, "drivetrain": vehicle.drivetrains[0]})
    sim = VehicleSimulator(vehicle, cfg, RailConditions(0.02), load_shift=True)
    k_s = (400e3 * 0.575 / 24.0) * 2 / (2 * math.pi * 1.5)
    motor = cfg.drivetrain.motor - 1
    split_seen = 0.0
    for k in steps:
        for g, (probe, members) in enumerate(zip(probes, groups, strict=True), start=1):
            one, two = (sim.outputs(m) for m in members)
            fb = probe.feedback[k]  # the mean (the core here rounds its split in another order: 1e-9)
            mean_speed = (one.measured_motor_speed_rad_s + two.measured_motor_speed_rad_s) / 2
            assert fb.motor_speed_rad_s == pytest.approx(mean_speed, rel=1e-9, abs=1e-9)
            assert fb.electromagnetic_torque_nm == pytest.approx(
                (one.estimated_torque_nm + two.estimated_torque_nm) / 2, rel=1e-9
            )
            for m in members:
                got = states[m][k].wheelset_shaft_torque_nm
                assert got == pytest.approx(sim.outputs(m).wheelset_shaft_torque_nm, abs=1e-6), (k, g, m)
        torques = np.zeros(6)
        for g, members in enumerate(groups, start=1):
            mean = sum(sim.z[m - 1, motor] for m in members) / len(members)
            for m in members:
                torques[m - 1] = _command(g, k) - k_s * (sim.z[m - 1, motor] - mean)
            split_seen = max(split_seen, abs(torques[members[0] - 1] - torques[members[1] - 1]))
        if k < steps[-1]:
            sim.advance(torques)
    assert split_seen > 1.0  # the machines of a group did not get the same torque
    assert "6 axles of bobobo_japanese, group control" in out


def test_an_axle_that_does_not_answer_holds_the_whole_vehicle(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """Axle 3's control unit stops answering at step 40: no axle gets step 41 (one lockstep for the vehicle);
    the command timeout (3 s: a loaded machine's probes answer within it) names the step, every axle's torque
    ramps to zero, the run exits 1."""
    from traction_bringup.processes import spin_until

    params = {
        "vehicle": "bobo_eurosprinter",
        "duration_s": 1.0,
        "lockstep.timeout_s": 3.0,
        "lockstep.discovery_settle_s": 0.5,
        "lockstep.min_subscribers": [0, 1, 0, 1],
        "watchdog.ramp_nm_per_s": 500_000.0,
    }

    def answer(axle: int) -> Any:
        def reply(m: Any) -> tuple[int, float] | None:
            if axle == 3 and m.step >= 40:
                return None
            return m.step, _command(axle, m.step)

        return reply

    probes = [Probe(ros_node, answer(a), f"/axle{a}") for a in range(1, 5)]
    proc = _process(ros_env, params_file(tmp_path, **params))
    with proc:
        spin_until(ros_node, lambda: proc.returncode is not None, 90, "the vehicle to stop", [proc])
        spin_until(ros_node, lambda: True, 0.5, "late messages")
        out = proc.output()
    assert proc.returncode == 1, out
    assert "no drive/torque_command for step 40 within 3 s" in out
    for probe in probes:
        steps = [m.step for m in probe.feedback]
        ramp = steps[41:]
        assert steps[:41] == list(range(41)), steps[:45]
        # after the fault: only the ramp, whose last state has every axle's torque at zero
        assert ramp == list(range(41, 41 + len(ramp))) and len(ramp) >= 1
        assert abs(probe.states[-1].electromagnetic_torque_nm) < abs(probe.states[40].electromagnetic_torque_nm)


@pytest.mark.parametrize(
    ("arg", "message"),
    [
        ("mode:=realtime", "a vehicle's drives run in lockstep only"),
        ("vehicle:=tram", "tram"),
        ("rail.gradient_improvement_s_m_per_axle:=0.5", "rail.gradient_improvement_s_m_per_axle"),
        ("rail.axle_conditions:=7=II", "rail.axle_conditions names axle 7; bobo_eurosprinter has axles 1-4"),
    ],
)
def test_a_vehicle_it_cannot_run_is_refused_naming_the_field(ros_env: dict[str, str], arg: str, message: str) -> None:
    res = run_to_exit([sys.executable, "-m", "traction_plant.vehicle_node", "--ros-args", "-p", arg], ros_env)
    assert res.returncode == 2 and message in res.stderr, res.stderr
    assert "Traceback" not in res.stderr
