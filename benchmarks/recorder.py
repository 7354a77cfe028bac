"""Recorder speed: the core writer path, and the recorder node inside a real lockstep run.

* ``writer``: ``BagWriter.write`` of serialised ``DriveTrainState`` messages
  (the largest control-rate type) into a zstd-chunked MCAP: messages per
  second, bytes per message on disk, write-time percentiles per 1000 messages;
  the baseline in the same run is a raw ``mcap`` ``Writer`` without compression
  (the floor of the library itself).
* ``node``: ``traction run`` of a short scenario (five control topics at 1 kHz
  of simulated time plus status and histograms): recorded messages per wall
  second, lost messages, bytes per control step;
* ``realtime_node``: the plant in real time (1 kHz of wall time) with the
  controller and the recorder: recorded messages per second and the plant
  messages lost.

Usage: ``python benchmarks/recorder.py [--json] [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np


def writer_path(n: int) -> dict[str, float]:
    from mcap.writer import CompressionType
    from mcap.writer import Writer as McapWriter
    from rclpy.serialization import serialize_message
    from traction_msgs.msg import DriveTrainState

    from traction_monitor.bag import BagWriter

    msgs = []
    rng = np.random.default_rng(0)
    for k in range(1000):
        s = DriveTrainState(step=k)
        s.inertia_speeds_rad_s = rng.normal(size=10).tolist()
        s.shaft_torques_nm = rng.normal(size=9).tolist()
        s.wheelset_shaft_torque_nm = float(rng.normal())
        msgs.append(serialize_message(s))
    tmp = Path(tempfile.mkdtemp())
    per_k = []
    t0 = time.perf_counter()
    with BagWriter(tmp / "w.mcap") as bag:
        bag.add_topic("/plant/state", "traction_msgs/msg/DriveTrainState")
        for i in range(n):
            if i % 1000 == 0:
                tk = time.perf_counter()
            bag.write("/plant/state", msgs[i % 1000], i * 1_000_000)
            if i % 1000 == 999:
                per_k.append(time.perf_counter() - tk)
    wall = time.perf_counter() - t0
    size = (tmp / "w.mcap").stat().st_size
    # baseline: the bare mcap writer, no compression, one channel
    t1 = time.perf_counter()
    with open(tmp / "b.mcap", "wb") as f:
        w = McapWriter(f, compression=CompressionType.NONE)
        w.start(profile="ros2", library="baseline")
        sid = w.register_schema("traction_msgs/msg/DriveTrainState", "ros2msg", b"")
        cid = w.register_channel("/plant/state", "cdr", sid)
        for i in range(n):
            w.add_message(cid, log_time=i * 1_000_000, data=msgs[i % 1000], publish_time=i * 1_000_000)
        w.finish()
    base = time.perf_counter() - t1
    return {
        "messages": n,
        "msg_per_s": n / wall,
        "baseline_msg_per_s": n / base,
        "ratio_to_baseline": base / wall,
        "bytes_per_message_on_disk": size / n,
        "p50_us_per_1000": float(np.percentile(per_k, 50) * 1e6),
        "p99_us_per_1000": float(np.percentile(per_k, 99) * 1e6),
    }


def node_path(duration_s: float) -> dict[str, object]:
    import yaml

    from traction_bringup.run import run_scenario
    from traction_bringup.scenario import load_scenario, scenario_dir

    tmp = Path(tempfile.mkdtemp())
    data = yaml.safe_load((scenario_dir() / "fig3_5_slip_levels.yaml").read_text())
    data["duration_s"] = duration_s
    (tmp / "s.yaml").write_text(yaml.safe_dump(data))
    bag = tmp / "run.mcap"
    s = run_scenario(load_scenario(tmp / "s.yaml"), out=bag)
    steps = round(duration_s * 1000) + 1
    from traction_monitor.bag import inspect_bag

    gaps = {t: v["step_gaps"] for t, v in inspect_bag(bag)["topics"].items() if v.get("step_gaps")}
    return {
        "control_messages_per_topic": s["messages_recorded_per_topic"].get("/plant/state"),
        "expected_per_topic": steps,
        "step_gaps": gaps,
        "simulated_s": duration_s,
        "wall_s": s["wall_s"],
        "messages_recorded": s["messages_recorded"],
        "recorded_msg_per_wall_s": s["messages_recorded"] / s["wall_s"],
        "messages_lost": s["messages_lost"],
        "bytes_per_control_step": bag.stat().st_size / steps,
    }


def _last_json(text: str) -> dict[str, Any]:
    """The last line of ``text`` that is a JSON object (a node process's summary), ``{}`` if none."""
    for line in reversed(text.splitlines()):
        if line.startswith("{"):
            try:
                return dict(json.loads(line))
            except ValueError:
                continue
    return {}


def realtime_node_path(duration_s: float) -> dict[str, object]:
    """Plant in real time at 1 kHz (wall clock) + controller + recorder: five topics at 1 kHz."""
    import yaml

    from traction_bringup.processes import NodeProcess, ros_isolation_env

    tmp = Path(tempfile.mkdtemp())
    env = ros_isolation_env()
    plant_yaml = tmp / "plant.yaml"
    plant_yaml.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"mode": "realtime", "duration_s": duration_s}}}))
    bag = tmp / "rt.mcap"
    topics = "[/clock,/drive/feedback,/drive/torque_command,/vehicle/speed,/plant/state]"
    rec = NodeProcess(
        "traction_monitor.recorder_node",
        ["--ros-args", "-p", f"output:={bag}", "-p", f"topics:={topics}", "-p", "time_source:=receive"],
        env=env,
    )
    ctrl = NodeProcess("traction_controller.node", [], env=env)
    rec.start()
    ctrl.start()
    time.sleep(3.0)  # both subscribed before the plant starts its clock
    plant = NodeProcess("traction_plant.node", ["--ros-args", "--params-file", str(plant_yaml)], env=env).start()
    t0 = time.monotonic()
    while plant.returncode is None and time.monotonic() - t0 < 60 + 3 * duration_s:
        time.sleep(0.05)
    wall = time.monotonic() - t0
    time.sleep(1.0)
    ctrl.stop()
    rec.stop()
    counts = _last_json(rec.output()).get("counts", {})  # the recorder's summary: its last stdout line
    for p in (plant, ctrl, rec):
        p.close()
    from traction_monitor.bag import inspect_bag

    info = inspect_bag(bag)
    # the first milliseconds pass while DDS matches the new plant's writers, so losses are
    # counted inside the recorded window (gaps in step)
    lost = 0
    for t in ("/drive/feedback", "/vehicle/speed", "/plant/state"):
        ti = info["topics"].get(t, {})
        lost += sum(b - a - 1 for a, b in ti.get("step_gaps", []))
    window = {t: [v.get("first_step"), v.get("last_step")] for t, v in info["topics"].items()}
    return {
        "duration_s": duration_s,
        "plant_wall_s": wall,
        "counts": counts,
        "recorded_step_window": window,
        "recorded_msg_per_s": sum(counts.values()) / duration_s,
        "lost_plant_messages_in_window": lost,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument(
        "--lockstep-seconds",
        type=float,
        default=60.0,
        help="the recorded lockstep run (one process per node), s: 60 s, zero lost, no gap",
    )
    args = ap.parse_args()
    w = writer_path(20_000 if args.quick else 200_000)
    print(
        f"writer: {w['msg_per_s']:.0f} msg/s ({w['ratio_to_baseline']:.2f}x the bare uncompressed mcap writer, "
        f"{w['bytes_per_message_on_disk']:.0f} B/message on disk, p99 {w['p99_us_per_1000']:.0f} us per 1000)"
    )
    n = node_path(2.0 if args.quick else args.lockstep_seconds)
    print(
        f"node in a lockstep run: {n['recorded_msg_per_wall_s']:.0f} msg/s recorded, "
        f"lost {n['messages_lost'] or 'none'}, "
        f"{n['bytes_per_control_step']:.0f} B per control step"
    )
    rt = realtime_node_path(2.0 if args.quick else 5.0)
    print(
        f"node at 1 kHz wall clock (plant in real time): {rt['recorded_msg_per_s']:.0f} msg/s recorded, "
        f"plant messages lost inside the recorded window: {rt['lost_plant_messages_in_window']}"
    )
    if args.json:
        print(json.dumps({"writer": w, "node": n, "realtime_node": rt}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
