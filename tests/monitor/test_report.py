"""`traction report`: PNG plots and a Markdown summary from a bag."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from traction_monitor.bag import BagWriter
from traction_plant.timebase import split_ns

pytestmark = pytest.mark.ros


def _simulated_bag(path: Path) -> None:
    """A 2.5 s slip-stick run (core plant + test PI), serialised as the plant node does."""
    from rclpy.serialization import serialize_message
    from traction_msgs.msg import DriveTrainState

    from tests.plant.closed_loop import ramp_hold, run_pi
    from tests.plant.test_simulation import _cfg

    rec = run_pi(_cfg(), 2.5, ramp_hold(0.9))
    with BagWriter(path) as bag:
        bag.add_topic("/plant/state", "traction_msgs/msg/DriveTrainState")
        for k in range(rec["t"].size):
            s = DriveTrainState(step=k)
            s.header.stamp.sec, s.header.stamp.nanosec = split_ns(k * 1_000_000)
            s.inertia_speeds_rad_s = [float(rec["w1"][k])] + [1.0] * 9
            s.wheelset_shaft_torque_nm = float(rec["t67"][k])
            s.hollow_shaft_torque_nm = float(rec["t45"][k])
            s.indirect_wheel_slip_m_s = float(rec["dv_i"][k])
            s.electromagnetic_torque_nm = float(rec["te"][k])
            s.indirect_adhesion_gradient_s_m = float(rec["grad_i"][k])
            bag.write("/plant/state", serialize_message(s), k * 1_000_000)


def test_report_writes_readable_plots_and_a_summary(tmp_path: Path) -> None:
    bag = tmp_path / "run.mcap"
    _simulated_bag(bag)
    out = tmp_path / "report"
    res = subprocess.run(
        [str(Path(sys.executable).parent / "traction"), "report", str(bag), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    paths = json.loads(res.stdout.splitlines()[-1])
    assert paths["events"] >= 1
    for key in ("timeseries", "spectra", "load_cycles"):
        data = Path(paths[key]).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, key
    md = Path(paths["markdown"]).read_text()
    assert "vibration events: " in md and "![time series](timeseries.png)" in md
    assert md.count("\n| ") >= 2 + paths["events"]  # header, rule, one row per event
    assert "- duration: 2.499 s, 2500 messages" in md and "nan" not in md  # steps 0..2499


def test_an_unmeasured_value_is_n_a_in_the_table() -> None:
    from traction_monitor.report import format_measured

    assert format_measured(float("nan"), ".2f") == "n/a" and format_measured(-0.0904, "+.3f") == "-0.090"


def test_report_on_a_bag_without_plant_state_is_a_clear_error(tmp_path: Path) -> None:
    from rclpy.serialization import serialize_message
    from traction_msgs.msg import DriveFeedback

    bag = tmp_path / "fb.mcap"
    with BagWriter(bag) as w:
        w.add_topic("/drive/feedback", "traction_msgs/msg/DriveFeedback")
        w.write("/drive/feedback", serialize_message(DriveFeedback()), 0)
    res = subprocess.run(
        [str(Path(sys.executable).parent / "traction"), "report", str(bag), "--out", str(tmp_path / "r")],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert res.returncode == 2 and "has no plant/state messages" in res.stderr
