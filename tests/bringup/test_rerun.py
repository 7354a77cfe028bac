"""``traction rerun``: a bag's run again from its own scenario and graph with the current code is bit-identical
(a locomotive's bag: every axle); a bag that carries no scenario is refused in one line, exit 2."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from tests._support.runs import EXE, shared_run
from traction_bringup.cli import main as traction_main

pytestmark = pytest.mark.ros


def test_a_rerun_of_a_vehicle_bag_is_bit_identical(tmp_path: Path) -> None:
    bag, _ = shared_run("bobo_wet_rail_standard", "--single-process")
    new = tmp_path / "again.mcap"
    res = subprocess.run(
        [EXE, "rerun", str(bag), "--out", str(new), "--json"], capture_output=True, text=True, timeout=600, check=False
    )
    assert res.returncode == 0, res.stderr[-3000:]
    out = json.loads(res.stdout.splitlines()[-1])
    assert out["rerun_status"] == "ok" and out["rerun_bag"] == str(new) and new.is_file()
    assert out["parameters_changed"] == []
    d = out["diff"]
    assert d["verdict"] == "within tolerance" and len(d["signals"]) == 25
    assert all(s["max_abs"] == 0.0 and s["only_in_a_steps"] == 0 and s["only_in_b_steps"] == 0 for s in d["signals"])


def test_a_bag_without_its_scenario_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from rclpy.serialization import serialize_message

    from tests._support.samples import make_sample
    from traction_monitor.bag import BagWriter

    bag = tmp_path / "recorded.mcap"
    with BagWriter(bag) as w:  # what traction record writes: no provenance
        w.add_topic("/drive/feedback", "traction_msgs/msg/DriveFeedback")
        w.write("/drive/feedback", serialize_message(make_sample("DriveFeedback")), 0)
    assert traction_main(["rerun", str(bag)]) == 2
    assert "carries no scenario" in capsys.readouterr().err
