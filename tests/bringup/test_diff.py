"""``traction diff``: two recordings aligned by step. The two vehicle shapes are the same, bit for bit, on every
axle's signals and transitions; two schemes on one scenario differ from the step the schemes part; bad input is
one line and exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests._support.runs import shared_run
from traction_bringup.cli import main as traction_main

pytestmark = pytest.mark.ros


def _diff(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, dict[str, object]]:
    code = traction_main(["diff", *args, "--json"])
    out = capsys.readouterr().out
    return code, json.loads(out) if out.strip() else {}


def test_the_two_vehicle_shapes_are_the_same_on_every_axle(capsys: pytest.CaptureFixture[str]) -> None:
    embedded, _ = shared_run("bobo_wet_rail_standard", "--single-process")
    onboard, _ = shared_run("bobo_wet_rail_standard")
    code, out = _diff(capsys, str(embedded), str(onboard))
    assert code == 0 and out["verdict"] == "within tolerance", out
    signals = out["signals"]
    assert isinstance(signals, list)
    assert len(signals) == 4 * 6 + 1  # six signals of each axle, the vehicle's tractive effort
    assert all(s["max_abs"] == 0.0 and s["steps_compared"] == 3001 for s in signals)
    transitions = out["transitions"]
    assert isinstance(transitions, dict)
    assert sorted(transitions) == [f"/axle{i}/controller/status" for i in range(1, 5)]
    assert not any(t["differ"] for t in transitions.values())


def test_two_schemes_on_one_scenario_differ_from_the_step_they_part(capsys: pytest.CaptureFixture[str]) -> None:
    """bobo_wet_rail_standard against bobo_wet_rail_passive: the same until the passive readhesion first takes
    torque off (its STOP, some hundreds of steps in); T* differs from there, the feedback a step later."""
    standard, _ = shared_run("bobo_wet_rail_standard", "--single-process")
    passive, _ = shared_run("bobo_wet_rail_passive", "--single-process")
    code, out = _diff(capsys, str(standard), str(passive))
    assert code == 1 and out["verdict"] == "different"
    signals = out["signals"]
    assert isinstance(signals, list)
    by_name = {s["signal"]: s for s in signals}
    torque = by_name["/axle1/drive/torque_command.torque_reference_nm"]
    feedback = by_name["/axle1/drive/feedback.motor_speed_rad_s"]
    assert torque["first_step_beyond"] is not None and torque["first_step_beyond"] > 100
    assert feedback["first_step_beyond"] > torque["first_step_beyond"]
    assert torque["max_abs"] > 1000.0
    # per signal: everything loosened but the commanded T*, which alone then makes the difference
    loose = ("--tolerance", "1e12", "--tolerance", "torque_reference_nm=0")
    code, out = _diff(capsys, str(standard), str(passive), *loose)
    signals = out["signals"]
    assert isinstance(signals, list) and code == 1
    beyond = {s["signal"] for s in signals if s["first_step_beyond"] is not None}
    assert beyond and all(name.endswith("/drive/torque_command.torque_reference_nm") for name in beyond), beyond
    assert {s["tolerance"] for s in signals if s["signal"] not in beyond} == {1e12}


def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag, _ = shared_run("bobo_wet_rail_standard", "--single-process")
    assert traction_main(["diff", str(bag), str(tmp_path / "missing.mcap")]) == 2
    assert "missing.mcap" in capsys.readouterr().err
    assert traction_main(["diff", str(bag), str(bag), "--tolerance", "nan"]) == 2
    assert "--tolerance must be a finite number >= 0" in capsys.readouterr().err
    from rclpy.serialization import serialize_message

    from tests._support.samples import make_sample
    from traction_monitor.bag import BagWriter

    other = tmp_path / "speed_only.mcap"
    with BagWriter(other) as w:
        w.add_topic("/vehicle/speed", "traction_msgs/msg/VehicleSpeed")
        w.write("/vehicle/speed", serialize_message(make_sample("VehicleSpeed")), 0)
    assert traction_main(["diff", str(bag), str(other)]) == 2
    assert "share none of the compared topics" in capsys.readouterr().err


def test_plot_draws_every_shared_signal_and_state(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--plot DIR: one PNG per shared signal and per controller's state; the series drawn are A and B by step,
    within the tolerance before the first step beyond it and apart at it."""
    import numpy as np

    from traction_bringup.diff import diff

    standard, _ = shared_run("bobo_wet_rail_standard", "--single-process")
    passive, _ = shared_run("bobo_wet_rail_passive", "--single-process")
    code, out = _diff(capsys, str(standard), str(passive), "--plot", str(tmp_path / "plots"))
    plots, signals, transitions = out["plots"], out["signals"], out["transitions"]
    assert isinstance(plots, list) and isinstance(signals, list) and isinstance(transitions, dict)
    assert code == 1 and len(plots) == len(signals) + len(transitions) == 25 + 4
    assert all(Path(p).read_bytes()[:4] == b"\x89PNG" for p in plots)
    assert "axle1_drive_torque_command_torque_reference_nm.png" in {Path(p).name for p in plots}
    result = diff(standard, passive)
    steps, a, b = result.series["/axle1/drive/torque_command.torque_reference_nm"]
    first = next(d for n, _, d in result.signals if n == "/axle1/drive/torque_command.torque_reference_nm")
    assert first.first_step_beyond is not None
    gap = np.abs(b - a)
    assert np.all(gap[steps < first.first_step_beyond] <= first.tolerance)
    assert gap[steps == first.first_step_beyond] > first.tolerance
    # the states drawn change exactly at the transitions the table lists, in each bag
    at, state_a, state_b = result.series["/axle1/controller/status.state"]
    table_a, table_b = result.transitions["/axle1/controller/status"]
    for state, table in ((state_a, table_a), (state_b, table_b)):
        changed = at[1:][np.diff(state) != 0]
        assert changed.tolist() == [t["step"] for t in table] and len(table) > 0
    assert table_a != table_b
