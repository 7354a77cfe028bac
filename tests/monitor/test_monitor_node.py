"""The monitor node over DDS: spectra and damage equal the offline analysis of the same samples."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests._support.nodes import PiAnswer, Probe, params_file
from traction_monitor.analysis import VibrationEventDetector, amplitude_spectrum
from traction_monitor.fatigue import LoadCycleCounter

pytestmark = pytest.mark.ros


def test_monitor_histograms_equal_offline_analysis(ros_node: Any, ros_env: dict[str, str], tmp_path: Path) -> None:
    from traction_bringup.processes import NodeProcess, spin_until

    damage_file = tmp_path / "axle1-damage.json"
    # the probe and the monitor are both on plant/state before step 0
    params = params_file(tmp_path, **{"duration_s": 3.0, "lockstep.wait_for_state_subscribers": 2})
    speeds: list[Any] = []
    probe = Probe(ros_node, PiAnswer(speeds))
    probe.speeds = speeds  # the PI reads the ground speed the probe records
    mon_args = [
        "--ros-args",
        "-p",
        f"damage_state_file:={damage_file}",
        "-p",
        "publish_period_s:=0.2",
        "-p",
        # the summary comes after the run's end: on a loaded machine more than the default 2 s of no input
        # once made it WARN "no plant/state for 2.x s" (staleness is tested in test_session)
        "stale_after_s:=60.0",
    ]
    mon = NodeProcess("traction_monitor.node", mon_args, env=ros_env, name="monitor")
    plant = NodeProcess(
        "traction_plant.node",
        ["--ros-args", "--params-file", str(params)],
        env=ros_env,
        name="plant",
    )
    with mon, plant:
        mon.wait_for_topics(ros_node, publishers={"/monitor/load_spectrum": 1})
        spin_until(ros_node, lambda: plant.returncode is not None, 120, "the run", [mon])
        assert plant.returncode == 0, plant.output()
        spin_until(ros_node, lambda: True, 1.5, "late messages")
        assert mon.stop() == 0, mon.output()
        out = mon.output()
    summary = json.loads([line for line in out.splitlines() if line.startswith("{")][-1])
    states = probe.states
    span = (summary["first_step"], summary["last_step"], summary["samples"], summary["step_gaps"])
    assert span == (0, 3000, len(states), 0)
    assert len(states) == 3001
    # offline: the same samples through the same core, in one chunk
    t67 = np.array([s.wheelset_shaft_torque_nm for s in states])
    slip = np.array([s.indirect_wheel_slip_m_s for s in states])
    grad = np.array([s.indirect_adhesion_gradient_s_m for s in states])
    det = VibrationEventDetector()
    det.feed(t67, slip, grad)
    det.finish()
    cyc = LoadCycleCounter()
    cyc.feed(t67)
    cyc.finish()
    assert summary["events"] == len(det.events) >= 1
    assert summary["max_t67_amplitude_nm"] == pytest.approx(max(e.peak_amplitude_nm for e in det.events))
    amp = amplitude_spectrum(det.events)
    assert summary["load_spectrum"] == list(np.round(amp.occurrence_percent * amp.events / 100.0))
    assert summary["t67_cycles"] == cyc.cycles
    assert summary["t67_damage"] == pytest.approx(cyc.damage, rel=1e-12)
    # the damage went into the axle's state file, and maintenance was assessed
    saved = json.loads(damage_file.read_text())
    assert saved["runs"] == 1 and saved["wheelset_shaft_damage"] == pytest.approx(cyc.damage, rel=1e-12)
    names = {f["name"]: f for f in summary["findings"]}
    assert names["wheels"]["level"] == "WARN" and "no estimate" in names["wheels"]["message"]
    assert names["monitor"]["level"] == "OK", names["monitor"]
