"""The control unit against an external drive (README, *Connecting a real drive*): ``traction run --graph
control_unit`` with ``examples/minimal_drive.py``, a drive written from the README and docs/drive_interface.md
alone (plain rclpy, no import of the project's plant, 1 kHz on the wall clock, the documented QoS). Both of
the section's blocks run as written, with ``BAGS`` set to a scratch directory.

Real time on the wall clock: ``serial``. Nothing here asserts a latency (the benchmark measures it,
``benchmarks/graph.py``'s ``external drive`` row); what is asserted holds on any machine: every step answered
or counted, the bag's time range inside the run's wall time, no QoS warning on either side, the FAULTs and
the recovery with one command publisher throughout.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.serial, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[2]


def _block(name: str) -> str:
    text = (ROOT / "README.md").read_text()
    match = re.search(rf"<!-- {name} -->\n```sh\n(.*?)```", text, re.S)
    assert match, f"README.md lost its {name} block"
    return match.group(1)


def _run(script: str, tmp_path: Path, ros_env: dict[str, str]) -> tuple[subprocess.CompletedProcess[str], float, float]:
    env = {**ros_env, "BAGS": str(tmp_path)}
    t0 = time.time()
    res = subprocess.run(
        ["bash", "-c", script], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300, check=False
    )
    return res, t0, time.time()


def _drive_report(stdout: str) -> dict[str, Any]:
    lines = [x for x in stdout.splitlines() if x.startswith("MINIMAL_DRIVE ")]
    assert len(lines) == 1, stdout[-3000:]
    return dict(json.loads(lines[0].removeprefix("MINIMAL_DRIVE ")))


def _commands(bag: Path) -> dict[int, float]:
    from traction_contract import TORQUE_COMMAND
    from traction_monitor.bag import decoded

    return {int(m.step): float(m.torque_reference_nm) for _, _, m in decoded(bag, TORQUE_COMMAND)}


def test_the_control_unit_runs_against_a_minimal_external_drive_as_the_readme_says(
    tmp_path: Path, ros_env: dict[str, str]
) -> None:
    res, t0, t1 = _run("set -e\n" + _block("external-drive"), tmp_path, ros_env)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-4000:]
    summary = json.loads((tmp_path / "hil.summary.json").read_text())
    assert summary["status"] == "ok" and summary["exit_code"] == 0 and summary["messages_lost"] == {}, summary
    assert summary["mode"] == "graph control_unit, external drive"
    d = summary["drive_steps"]
    # every step answered or counted: the drive published each (none missing), the control unit answered
    # every one between its first and last answer, the rest (before activation, after) counted
    assert d["feedback_steps"] > 1000 and d["missing_steps"] == 0
    assert d["answered_steps"] + d["unanswered_steps"] == d["feedback_steps"]
    # a step left unanswered while commanding is one the controller counted as stale (a feedback older than
    # max_feedback_age_s, 0.05 s here: a loaded machine can delay one that long)
    assert d["unanswered_while_commanding"] <= summary["stale_feedback_skipped"], (d, summary["stale_feedback_skipped"])
    drive = _drive_report(res.stdout)
    assert drive["steps_answered"] == d["answered_steps"]  # every command reached the drive and the bag
    assert drive["unanswered_in_window"] == d["unanswered_while_commanding"]
    # its own publish calls, timed inside its latency: a share of it, never more
    assert 0.0 < drive["publish_p99_ms"] <= drive["publish_max_ms"] <= drive["max_ms"]
    assert 0 <= drive["publish_over_1ms_steps"] <= drive["window_steps"]
    # one command publisher, the controller's; no fault at the drive
    assert drive["command_publishers_seen"] == ["/axle1/controller"] and drive["authority_fault"] is None
    # the bag's time range lies within the run's wall time (nothing logged at t = 0)
    lo, hi = summary["bag_time_range_s"]
    assert t0 <= lo <= hi <= t1, (t0, lo, hi, t1)
    # no QoS warning on either side (the drive's own log; the control unit's host processes' WARN lines), and
    # the graph's Fast DDS profile found by the drive and the processes alike
    assert "incompatible" not in out.lower(), out[-4000:]
    assert "XMLPARSER" not in out, out[-4000:]
    assert not [w for w in summary["log_warnings"] if "incompatible" in w.lower() or "re-subscribed" in w]
    # the drive's slip reference (0.75 m/s) lies beyond its curve's maximum (0.4 m/s): on that falling branch the
    # state machine may call for attention or reduce the torque in a real-time run, whose late commands on a
    # loaded machine excite the loop (PROCEED_WITH_CAUTION and STOP, each seen in the serial phase of a loaded
    # fresh-clone run); a FAULT (lost feedback, a second drive, a changed drive/info) fails
    assert summary["controller_state"] in ("GO", "PROCEED_WITH_CAUTION", "STOP"), summary["controller_state"]
    assert summary["virtual_sensors"]["samples_published"] > 1000
    # the bag opens in rosbags with the drive's topics and the control unit's
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "hil.mcap"]) as reader:
        names = {c.topic for c in reader.connections}
    assert {"/axle1/drive/feedback", "/axle1/drive/torque_command", "/axle1/estimator/virtual_sensors"} <= names
    assert "/axle1/plant/state" not in names and "/clock" not in names


def test_a_fault_is_recovered_on_the_same_publisher_and_a_changed_period_faults_naming_both(
    tmp_path: Path, ros_env: dict[str, str]
) -> None:
    setup = _block("external-drive").splitlines()[0]  # export PATH ... BAGS=...
    res, _, _ = _run("set -e\n" + setup + "\n" + _block("fault-recovery"), tmp_path, ros_env)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-4000:]
    assert "traction run: exit 2" in res.stdout, out[-4000:]
    summary = json.loads((tmp_path / "fault.summary.json").read_text())
    period = "drive/info: control_period_s 0.002 s, but the controller's dt_s is 0.001 s"
    stepped = [(t["step"], t["to"], t["cause"]) for t in summary["state_transitions"]]
    assert summary["exit_code"] == 2 and summary["error"] == f"the controller ended in FAULT: {period}", (
        stepped,
        summary.get("fault_resets"),
        summary.get("drive_steps"),
        _drive_report(res.stdout),
    )
    moves = [(t["to"], t["cause"]) for t in summary["state_transitions"]]
    faults = [i for i, (to, _) in enumerate(moves) if to == "FAULT"]
    assert len(faults) == 2, moves
    first, last = moves[faults[0]][1], moves[faults[1]][1]
    assert first.startswith("feedback timeout: no drive/feedback for "), moves
    assert last == period
    # the documented recovery: the one reset, FAULT -> GO, between the two
    assert moves[faults[0] + 1][0] == "GO" and moves[faults[0] + 1][1].startswith("fault reset at step ")
    (reset,) = summary["fault_resets"]
    assert reset["cleared"] == first and f"ok: {moves[faults[0] + 1][1]}" in res.stdout
    # ... brings the commands back, and the drive saw one command publisher throughout
    commands = _commands(tmp_path / "fault.mcap")
    fault_at = summary["state_transitions"][faults[1]]["step"]
    after = [abs(t) for k, t in commands.items() if reset["step"] < k < fault_at]
    assert after and max(after) > 500.0, max(after, default=None)
    assert all(t == 0.0 for k, t in commands.items() if k > fault_at + 2000)  # the FAULT ramp ended at zero
    drive = _drive_report(res.stdout)
    assert drive["command_publishers_seen"] == ["/axle1/controller"] and drive["authority_fault"] is None
    assert drive["watchdog_trips_recovered"] >= 1  # the silence: no command, the ramp; then commands again
    assert summary["drive_steps"]["missing_steps"] >= 700  # the 0.8 s the drive was silent, counted
    assert "incompatible" not in out.lower()


def test_a_control_unit_that_no_drive_reaches_fails_naming_the_namespace_and_domain(
    tmp_path: Path, ros_env: dict[str, str]
) -> None:
    exe = str(Path(sys.executable).parent / "traction")
    bag = tmp_path / "nodrive.mcap"
    unit = ["--graph", "control_unit", "--namespace", "/axle9", "--duration", "1"]
    res = subprocess.run(
        [exe, "run", "fig6_21_virtual_absorber", *unit, "--out", str(bag), "--json"],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert res.returncode == 2, res.stderr[-3000:]
    summary = json.loads(res.stdout.splitlines()[-1])
    domain = ros_env["ROS_DOMAIN_ID"]
    assert summary["error"].startswith("no drive/feedback arrived in ")
    assert f"in namespace /axle9 on ROS_DOMAIN_ID {domain}?" in summary["error"]
    assert summary["drive_steps"]["feedback_steps"] == 0 and bag.is_file()  # the bag is finished, empty of steps
