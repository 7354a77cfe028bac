"""`traction report`: PNG plots and a Markdown summary from a bag."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests._support.plots import assert_drawn_png
from tests._support.runs import shared_run
from traction_monitor.bag import BagWriter
from traction_runtime.timebase import split_ns

pytestmark = pytest.mark.ros


def _simulated_bag(path: Path) -> None:
    """A 2.5 s slip-stick run (core plant + test PI), serialised as the plant node does."""
    from rclpy.serialization import serialize_message
    from traction_msgs.msg import DriveTrainState

    from tests._support.closed_loop import ramp_hold, run_pi
    from tests._support.plant import plant_config

    rec = run_pi(plant_config(), 2.5, ramp_hold(0.9))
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
        assert_drawn_png(paths[key])
    md = Path(paths["markdown"]).read_text()
    assert "vibration events: " in md and "![time series](timeseries.png)" in md
    g = paths["gradient_spectrum"]
    assert g["events"] == paths["events"] and f"- gradient spectrum: {g['events']} events, " in md
    assert f"{g['underflow']} below, {g['overflow']} above" in md
    assert md.count("\n| ") >= 2 + paths["events"]  # header, rule, one row per event
    assert "- duration: 2.499 s, 2500 messages" in md and "nan" not in md  # steps 0..2499


def test_a_curve_from_a_parameter_file_is_named_by_its_gradient() -> None:
    """The -0.15 s/m segment of Fig. 6.9 was labelled "custom": it is named by the gradient the plant reported."""
    import numpy as np

    from traction_monitor.report import _condition_label

    t = np.arange(1000) * 1e-3
    grad = np.where(t < 0.5, -0.06, -0.15)
    assert _condition_label(255, t, grad, 0.6, 0.99) == "dμ/dΔv -0.150 s/m"
    assert _condition_label(3, t, grad, 0.6, 0.99) == "curve III"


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


def test_slip_segments_split_at_slip_levels_and_condition_changes_with_their_amplitudes() -> None:
    """Per-segment amplitudes. Three slip levels (0.6, 0.75, 0.9 m/s, 0.2 s ramps)
    with 60 Hz T67 vibrations of 50 / 70 / 90 kN*m, the adhesion condition changing at 5 s inside the
    second level: four segments, each with its level, condition and amplitude."""
    import numpy as np

    from traction_monitor.analysis import slip_segments

    dt = 1e-3
    t = np.arange(0, 10.0, dt)
    knots = [0, 0.4, 3.0, 3.2, 7.0, 7.2, 10.0]
    slip = np.interp(t, knots, [0, 0.6, 0.6, 0.75, 0.75, 0.9, 0.9])
    amp = np.interp(t, knots, [0, 50e3, 50e3, 70e3, 70e3, 90e3, 90e3])
    osc = np.sin(2 * np.pi * 60 * t)
    t67 = 12e3 + amp * osc
    dv = slip + 0.4 * osc  # the slip oscillates with the vibration (slip-stick); its level is the mean
    cond = np.where(t < 5.0, 3, 1)
    segs = slip_segments(t, dv, t67, cond)
    assert [s.condition for s in segs] == [3, 3, 1, 1]
    assert [round(s.mean_slip_m_s, 2) for s in segs] == [0.6, 0.75, 0.75, 0.9]
    assert [s.amplitude_nm for s in segs] == pytest.approx([50e3, 70e3, 70e3, 90e3], rel=0.02)
    assert segs[1].end_s == pytest.approx(5.0, abs=0.002) and segs[2].start_s == pytest.approx(5.5, abs=0.01)
    assert segs[0].mean_t67_nm == pytest.approx(12e3, rel=0.05)


def test_the_report_of_fig3_5_has_three_segments_whose_amplitude_grows_with_the_slip(tmp_path: Path) -> None:
    """On the seed's Fig. 3.5 (slips 0.6, 0.75, 0.9 m/s on curve III, one vibration
    event): three segments, the saturated amplitude growing with the slip; the state transitions with
    their causes from ``controller/status``; no condition change."""
    exe = str(Path(sys.executable).parent / "traction")
    bag, _ = shared_run("fig3_5_slip_levels", "--single-process")
    res = subprocess.run(
        [exe, "report", str(bag), "--out", str(tmp_path / "r")],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout.splitlines()[-1])
    assert out["events"] == 1
    segs = out["segments"]
    assert [round(s["mean_slip_m_s"], 2) for s in segs] == [0.6, 0.75, 0.9]
    amps = [s["amplitude_nm"] for s in segs]
    assert amps[0] < amps[1] < amps[2] and amps[0] > 20e3
    assert out["condition_changes"] == [] and all(s["condition"] == 3 for s in segs)
    transitions = out["transitions"]
    assert [x["state"] for x in transitions][:1] == [0] and transitions[-1]["state"] == 2
    assert "T_r reduction" in transitions[-1]["cause"]
    md = Path(out["markdown"]).read_text()
    assert "## Segments" in md and "| curve III | 0.750 |" in md
    assert "## State transitions" in md and transitions[-1]["cause"] in md
    assert "- none: curve III throughout" in md
