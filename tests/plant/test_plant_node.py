"""The plant node in its own process, over DDS: lockstep protocol, errors, real-time watchdog."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus

from tests._support.nodes import Probe, params_file, run_to_exit
from traction_plant.config import plant_config_from_parameters
from traction_plant.simulation import Simulator

pytestmark = pytest.mark.ros


def _command(step: int) -> float:
    return 3000.0 + 1500.0 * math.sin(step / 7.0)


def _run(ros_node: Any, ros_env: dict[str, str], params: Path, probe: Probe, timeout_s: float = 60.0) -> Any:
    from traction_bringup.processes import GraphTimeoutError, NodeProcess, spin_until

    proc = NodeProcess("traction_plant.node", ["--ros-args", "--params-file", str(params)], env=ros_env)
    with proc:
        try:
            proc.wait_for_topics(ros_node, publishers={"/plant/state": 1}, subscribers={"/drive/torque_command": 1})
        except GraphTimeoutError:
            # a 2 s real-time run once finished (exit 0) before this node's graph showed its topics, under
            # load: that is no failure; anything else is
            if proc.returncode != 0:
                raise
        spin_until(ros_node, lambda: proc.returncode is not None, timeout_s, "the plant to finish")
        spin_until(ros_node, lambda: True, 0.5, "late messages")
        return proc.returncode, proc.output()


def test_lockstep_run_equals_the_core(ros_node: Any, ros_env: dict[str, str], tmp_path: Path) -> None:
    params = {"duration_s": 0.3, "adhesion.conditions": ["I", "III"], "adhesion.starts": [0.0, 0.1]}
    path = params_file(tmp_path, **params)
    probe = Probe(ros_node, lambda m: (m.step, _command(m.step)))
    code, out = _run(ros_node, ros_env, path, probe)
    assert code == 0, out
    steps = [m.step for m in probe.feedback]
    assert steps == list(range(301))
    assert [m.step for m in probe.states] == steps
    assert [m.step for m in probe.speeds] == steps
    assert len(probe.clocks) == 301
    # stamps are simulation time in integer nanoseconds
    assert probe.states[123].header.stamp.sec == 0 and probe.states[123].header.stamp.nanosec == 123_000_000
    # the numbers the node publishes are the core's
    cfg, _ = plant_config_from_parameters(params)
    sim = Simulator(cfg)
    t67 = []
    for k in range(301):
        t67.append(sim.outputs().wheelset_shaft_torque_nm)
        if k < 300:
            sim.advance(_command(k))
    np.testing.assert_allclose([m.wheelset_shaft_torque_nm for m in probe.states], t67, rtol=1e-12, atol=1e-9)
    assert probe.states[-1].adhesion_condition == 3 and probe.states[50].adhesion_condition == 1


@pytest.mark.parametrize(
    ("answer", "message"),
    [
        (lambda m: (m.step + 1, 1000.0), "drive/torque_command for step 1 while at step 0"),
        (
            lambda m: (m.step, float("nan") if m.step == 5 else 1000.0),
            "step 5: torque_reference_nm = nan is not finite",
        ),
        (lambda m: None, "no drive/torque_command for step 0 within 0.5 s"),
    ],
    ids=["future-step", "nan-torque", "timeout"],
)
def test_lockstep_violations_stop_the_run(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path, answer: Any, message: str
) -> None:
    # a generous timeout where the probe answers, 0.5 s where the test is the timeout
    timeout = 0.5 if "within" in message else 5.0
    path = params_file(tmp_path, **{"duration_s": 1.0, "lockstep.timeout_s": timeout})
    probe = Probe(ros_node, answer)
    code, out = _run(ros_node, ros_env, path, probe)
    assert code == 1
    assert message in out
    assert probe.states, "a final plant/state is published"
    errors = [s for d in probe.diags for s in d.status if s.level == DiagnosticStatus.ERROR]
    assert errors and message in errors[-1].message


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"drivetrain": "tram"}, "parameter drivetrain: unknown drive-train 'tram'"),
        ({"adhesion.conditions": ["soapy"]}, "adhesion.conditions[0] = 'soapy'"),
        (
            {"actuator.bandwidth_hz": -5.0},
            "parameter actuator.bandwidth_hz must be in [1.0, 5000.0], got -5.0",
        ),
        ({"mode": "turbo"}, "parameter mode must be 'lockstep' or 'realtime', got 'turbo'"),
    ],
)
def test_bad_parameter_file_is_refused_by_name(
    ros_env: dict[str, str], tmp_path: Path, params: dict[str, Any], message: str
) -> None:
    import sys

    path = params_file(tmp_path, **params)
    res = run_to_exit([sys.executable, "-m", "traction_plant.node", "--ros-args", "--params-file", str(path)], ros_env)
    assert res.returncode == 2
    assert message in res.stderr
    assert "Traceback" not in res.stderr


@pytest.mark.serial
def test_realtime_watchdog_ramps_torque_to_zero(ros_node: Any, ros_env: dict[str, str], tmp_path: Path) -> None:
    import signal

    from traction_bringup.processes import NodeProcess, spin_until

    # the plant runs until stopped, and is stopped (SIGINT) once it has published the step the ramp must have
    # ended by: the steps checked follow the plant's own published steps, not a share of a fixed-length run
    # (a fixed 4 s run once left the probe, matched late on a loaded machine, too few steps to see the ramp)
    path = params_file(
        tmp_path,
        **{"mode": "realtime", "duration_s": 0.0, "watchdog.timeout_s": 0.05, "watchdog.ramp_nm_per_s": 20000.0},
    )
    # the controller "dies" 800 steps after the first feedback the probe sees: answering by step, not by a count
    # of answers, counted from the probe's first feedback (a real-time drive does not wait for its readers); the
    # ramp (50 ms timeout + 4000 N*m at 20000 N*m/s) ends 250 steps after the last answer; the last 100 of the
    # 500 steps after that are checked (a loaded probe may send its last answers late)
    answered, ramp_steps, margin_steps, checked_steps = 800, 250, 500, 100
    first_seen: list[int] = []

    def answer(m: Any) -> tuple[int, float] | None:
        if not first_seen:
            first_seen.append(m.step)
        return None if m.step >= first_seen[0] + answered else (m.step, 4000.0)

    def past_the_ramp() -> bool:
        return bool(first_seen and probe.states) and (
            probe.states[-1].step > first_seen[0] + answered + ramp_steps + margin_steps
        )

    probe = Probe(ros_node, answer)
    for _attempt in range(3):
        # a run in which the plant matched the probe's publisher only after its last answer (nothing applied) is
        # run again
        for seen in (probe.feedback, probe.states, probe.speeds, probe.clocks, probe.diags, first_seen):
            seen.clear()
        proc = NodeProcess("traction_plant.node", ["--ros-args", "--params-file", str(path)], env=ros_env)
        with proc:
            spin_until(ros_node, past_the_ramp, 120, "the plant to publish the step after the ramp", [proc])
            assert proc.popen is not None
            proc.popen.send_signal(signal.SIGINT)

            def stopped(p: NodeProcess = proc) -> bool:
                return p.returncode is not None

            spin_until(ros_node, stopped, 30, "the plant to stop")
            out = proc.output()
        assert proc.returncode == 0, out
        if max(s.electromagnetic_torque_nm for s in probe.states) > 3000.0:
            break
    # /clock paces lockstep only; a real-time drive publishes none (its headers keep the step's time)
    assert probe.clocks == [] and probe.states[-1].header.stamp.nanosec == (probe.states[-1].step % 1000) * 1_000_000
    te = {s.step: s.electromagnetic_torque_nm for s in probe.states}
    assert max(te.values()) > 3000.0, "commands were applied while they came"
    ramp_end = first_seen[0] + answered + ramp_steps
    after = [t for k, t in te.items() if k > ramp_end + margin_steps - checked_steps]
    assert after and max(abs(t) for t in after) < 50.0, "the torque ramped to zero after the answers stopped"
    errors = [s for d in probe.diags for s in d.status if s.level == DiagnosticStatus.ERROR]
    assert any("watchdog" in e.message for e in errors), [e.message for e in errors]


@pytest.mark.parametrize("attempt", range(3))
def test_sigint_mid_run_ramps_down_and_prints_the_summary(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path, attempt: int
) -> None:
    """SIGINT to a plant mid-run once raised an uncaught ``RCLError: Failed to publish:
    publisher's context is invalid`` and printed no summary. Now the stop deactivates it (the torque ramps to
    zero, every ramp step published while the context is valid), shuts it down and prints the summary."""
    import json
    import signal

    from traction_bringup.processes import NodeProcess, spin_until

    path = params_file(tmp_path, duration_s=0.0)  # runs until stopped
    probe = Probe(ros_node, lambda m: (m.step, 6000.0))
    proc = NodeProcess("traction_plant.node", ["--ros-args", "--params-file", str(path)], env=ros_env)
    with proc:
        spin_until(ros_node, lambda: len(probe.feedback) >= 300 + 200 * attempt, 60, "the run under way", [proc])
        assert proc.popen is not None
        proc.popen.send_signal(signal.SIGINT)
        spin_until(ros_node, lambda: proc.returncode is not None, 30, "the plant to stop")
        out = proc.output()
    assert proc.returncode == 0, out
    assert "Traceback" not in out and "RCLError" not in out, out
    summary = json.loads([line for line in out.splitlines() if line.startswith("{")][-1])
    assert summary["steps"] >= 300 and summary["error"] == "" and summary["published_steps"] == summary["steps"] + 1
    assert "torque ramped to zero in" in out  # 6 kN*m at 50 kN*m/s: 120 ramp steps, each published


def test_a_real_time_drive_whose_command_source_stays_silent_faults(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """A hand-started real-time plant that no controller commands (here: a matched publisher that never sends)
    answered 0 of 12001 steps, said OK and exited 0. After its start-up grace it reports ERROR "no command
    source" and its summary says 0 answered."""
    import json

    path = params_file(tmp_path, **{"mode": "realtime", "duration_s": 4.0, "watchdog.start_grace_s": 0.5})
    probe = Probe(ros_node, lambda m: None)
    code, out = _run(ros_node, ros_env, path, probe)
    summary = json.loads([line for line in out.splitlines() if line.startswith("{")][-1])
    assert code == 0 and summary["error"].startswith("no command source: no drive/torque_command 0.5 s"), out
    assert summary["command_latency"]["steps_answered"] == 0
    errors = [s for d in probe.diags for s in d.status if s.level == DiagnosticStatus.ERROR]
    assert errors and errors[-1].message == summary["error"]
    assert max(abs(s.electromagnetic_torque_nm) for s in probe.states) == 0.0
