"""The README's hand-started graph starts whatever the discovery order, under CPU load, and its bag is complete.

A plant could stop with ``lockstep: no drive/torque_command for step 0 within 5 s`` although the bag held
that step's command: its command reader was volatile, so a command published before the reader's side of
discovery completed was never delivered, and step 0 is never resent. The plant's command reader keeps
history (transient local, as the controller's writer offers): a late-matched reader still gets it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.serial
@pytest.mark.parametrize("order", ["plant_first", "controller_first"])
def test_a_hand_started_namespaced_graph_runs_to_its_end_under_cpu_load(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path, order: str
) -> None:
    from traction_bringup.processes import GraphTimeoutError, NodeProcess, spin_until

    plant_file = yaml.safe_load((ROOT / "src/traction_plant/config/plant.yaml").read_text())
    plant_file["/**"]["ros__parameters"]["duration_s"] = 2.0
    plant_yaml = tmp_path / "plant.yaml"
    plant_yaml.write_text(yaml.safe_dump(plant_file))
    ns = ["--ros-args", "-r", "__ns:=/axle1", "--params-file"]
    plant = NodeProcess("traction_plant.node", [*ns, str(plant_yaml)], env=ros_env, name="plant")
    others = [
        NodeProcess(
            "traction_controller.node",
            [*ns, str(ROOT / "src/traction_controller/config/controller.yaml"), "-p", "feedback_timeout_s:=0.0"],
            env=ros_env,
            name="controller",
        ),
        NodeProcess(
            "traction_estimator.node",
            [*ns, str(ROOT / "src/traction_estimator/config/estimator.yaml")],
            env=ros_env,
            name="estimator",
        ),
        NodeProcess(
            "traction_monitor.node", [*ns, str(ROOT / "src/traction_monitor/config/monitor.yaml")], env=ros_env
        ),
    ]
    bag = tmp_path / "run.mcap"
    recorder = NodeProcess(
        "traction_bringup.cli", ["record", "--out", str(bag), "--namespace", "/axle1"], env=ros_env, name="record"
    )
    others.append(recorder)
    procs = [plant, *others] if order == "plant_first" else [*others, plant]
    from tests._support.nodes import follow_recorder_counts

    counts = follow_recorder_counts(ros_node, "/axle1")
    control = ["/clock", *(f"/axle1/{t}" for t in ("drive/feedback", "vehicle/speed", "plant/state"))]
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        for p in procs:
            p.start()
        spin_until(ros_node, lambda: plant.returncode is not None, 120, "the plant's 2 s run", others)
        out = plant.output()
        written = lambda: all(counts.get(t, 0) >= 2001 for t in control)  # noqa: E731
        try:
            spin_until(ros_node, written, 60, "the recorder writing every step", [recorder])
        except GraphTimeoutError as exc:
            raise GraphTimeoutError(f"{exc}; the recorder's counts: {counts}; the plant said:\n{out}") from None
        assert recorder.stop() == 130
    finally:
        for h in hogs:
            h.kill()
            h.wait()
        for p in procs:
            p.stop()
    assert plant.returncode == 0, out
    summary = json.loads([line for line in out.splitlines() if line.startswith("{")][-1])
    assert summary["steps"] == 2000 and summary["error"] == "", summary
    from traction_monitor.bag import inspect_bag

    info = inspect_bag(bag)["topics"]
    assert info["/axle1/drive/info"]["count"] == 1  # latched, published before the recorder may have matched
    for topic in [*control[1:], "/axle1/drive/torque_command"]:
        assert info[topic]["count"] == 2001 and info[topic]["first_step"] == 0, (topic, info[topic])
    assert info["/clock"]["count"] == 2001 and not any(t.startswith("/axle2") for t in info)
