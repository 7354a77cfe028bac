"""The live Foxglove bridge's cost to the control loop, and what it delivers, in one run on this machine.

Rounds interleaved (``--rounds``, default 3; this machine's speed drifts 2x from day to day, so only ratios from
one run count), each with and without ``traction run --bridge PORT`` and one viewer
(``_foxglove_viewer.py``: subscribed to every channel, a process in the run's tree):

* ``lockstep``: the ``embedded`` graph (one process) in lockstep, the scenario stretched to
  ``--lockstep-seconds``: the loop's real-time factor (``stepping_realtime_factor``) and the CPU per step
  summed over every process (run, bridge, viewer), sampled at the plant's ``/diagnostics`` between its
  1000th step and 1000 steps before its end;
* ``realtime``: the ``onboard`` graph in real time for ``--realtime-seconds``: the drive's own feedback ->
  command latency p50 / p99, the steps answered within 2 ms, the watchdog's trips, and the CPU per step;
* per run with the bridge, what the viewer got: messages per topic, control steps missed, and the bridge's and
  the viewer's own CPU per step (where the bridge's time goes).

``layout``: as ``with``, the viewer subscribed to the shipped axle layout's topics only (what the app subscribes to
with it open: the bridge reads only those). ``floor``: the same runs beside ``_raw_reader.py`` instead (a raw rclpy
reader of every topic, the bridge's QoS and executor, niced, forwarding nothing): what any rclpy bridge costs before
it serves a byte.

Then ``fanout``: one real-time ``onboard`` run with three viewers: the messages per second each receives, and
the control steps any of them missed. Targets (medians over the rounds): no control step lost at 1 kHz, the
lockstep loop >= 0.9x its speed without the bridge, the real-time p99 <= 1.1x without. Usage:
``python benchmarks/bridge.py [--json] [--rounds N] [--scenario NAME] [--lockstep-seconds S] [--realtime-seconds S]
[--fanout-only]``.
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from _timing import machine_times_s, process_cpu_s, steal_percent
from graph import _children, _long_scenario, _tree_cpu_s

from traction_contract import CONTROL_TOPICS

HERE = Path(__file__).resolve().parent
TRACTION = str(Path(sys.executable).parent / "traction")
VIEWER = str(HERE / "_foxglove_viewer.py")
#: the shipped axle layout: a viewer with it open subscribes to the topics its panels name
LAYOUT = HERE.parent / "src" / "traction_bringup" / "foxglove" / "traction_axle.json"
#: the contract's control-rate topics at the root namespace
CONTROL = tuple(t.resolve("") for t in CONTROL_TOPICS)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _roles(root: int) -> dict[str, float]:
    """CPU seconds so far of the whole tree under ``root``, of its bridge (or the floor's raw reader) and of its
    viewers."""
    out = {"all": _tree_cpu_s(root), "bridge": 0.0, "viewers": 0.0}
    for pid, cmdline in _children(root).items():
        role = "bridge" if "traction_bringup.cli" in cmdline and "bridge" in cmdline else None
        role = "bridge" if "_raw_reader.py" in cmdline else role
        role = "viewers" if "_foxglove_viewer.py" in cmdline else role
        if role is not None:
            try:
                out[role] += process_cpu_s(pid)
            except (OSError, ValueError, IndexError):
                continue
    return out


def measured_run(
    scenario: Path,
    args: list[str],
    env: dict[str, str],
    viewers: int,
    directory: Path,
    floor: bool = False,
    layout: bool = False,
) -> dict[str, Any]:
    """``traction run SCENARIO ARGS`` (with ``--bridge`` and ``viewers`` viewers if ``viewers`` > 0; with
    ``floor`` and no viewer, beside ``_raw_reader.py``): its summary's loop speed and latency, the CPU per step
    by role, and what each viewer received; ``layout``: the viewers subscribe to the axle layout's topics only."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    from traction_bringup.scenario import load_scenario
    from traction_contract import DIAGNOSTICS, STATUS_QOS
    from traction_runtime.executor import make_executor

    steps = round(load_scenario(str(scenario)).duration_s / 1e-3)
    marks = (1000, max(1001, steps - 1000))
    run_cmd = [
        TRACTION,
        "run",
        str(scenario),
        *args,
        "--out",
        str(directory / f"run-{time.monotonic_ns()}.mcap"),
        "--json",
    ]
    outputs = [directory / f"viewer-{i}-{time.monotonic_ns()}.json" for i in range(viewers)]
    if viewers:
        port = free_port()
        run_cmd += ["--bridge", str(port)]
        url = f"ws://127.0.0.1:{port}"
        extra = f"foxglove.sdk.v1 {LAYOUT}" if layout else ""
        starts = " ".join(f"{sys.executable} {VIEWER} {url} {extra} > {o} &" for o in outputs)
        cmd = ["sh", "-c", f"{starts} exec {' '.join(run_cmd)}"]  # the viewers are children of the run
    elif floor:
        cmd = ["sh", "-c", f"{sys.executable} {HERE / '_raw_reader.py'} > /dev/null & exec {' '.join(run_cmd)}"]
    else:
        cmd = run_cmd
    rclpy.init()
    node = rclpy.create_node("bench_bridge_probe")
    ex = make_executor()
    ex.add_node(node)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
    seen: list[tuple[int, dict[str, float]]] = []

    def on_diagnostics(m: Any) -> None:
        for status in m.status:
            values = {kv.key: kv.value for kv in status.values}
            if "published_steps" in values and "step" in values:
                seen.append((int(values["step"]), _roles(proc.pid)))

    node.create_subscription(DiagnosticArray, DIAGNOSTICS.name, on_diagnostics, STATUS_QOS)
    machine_before = machine_times_s()
    try:
        while proc.poll() is None:
            ex.spin_once(timeout_sec=0.01)
        stolen = steal_percent(machine_before, machine_times_s())
        stdout = proc.stdout.read() if proc.stdout else ""
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    summary = json.loads(stdout.splitlines()[-1])
    window = [(k, c) for k, c in seen if marks[0] <= k <= marks[1]]
    (k0, c0), (k1, c1) = window[0], window[-1]
    per_step = {role: 1e3 * (c1[role] - c0[role]) / (k1 - k0) for role in c0}
    end = time.monotonic() + 30
    while viewers and time.monotonic() < end and not all(o.exists() and o.read_text().strip() for o in outputs):
        time.sleep(0.1)
    received = [json.loads(o.read_text()) for o in outputs]
    drive = summary.get("command_latency_ms") or {}
    return {
        "status": summary.get("status"),
        "stepping_realtime_factor": summary.get("stepping_realtime_factor"),
        "p50_ms": drive.get("p50_ms"),
        "p99_ms": drive.get("p99_ms"),
        "answered_within_2_ms_percent": drive.get("within_limit_percent"),
        "watchdog_trips": (summary.get("watchdog") or {}).get("trips"),
        "cpu_ms_per_step": per_step,
        "steps": steps,
        "steal_percent": stolen,
        "viewers": [
            {
                "control_messages": {t: r["counts"].get(t, 0) for t in CONTROL},
                "missed_steps": r["missed_steps"],
                # the control-rate topics' messages over the feedback's span (from its first to its last arrival)
                "messages_per_s": sum(r["counts"].get(t, 0) for t in CONTROL)
                / max(1e-9, r["span_s"].get("/drive/feedback", 0.0)),
            }
            for r in received
        ],
        "bridge": summary.get("bridge", {}),
    }


def _median(rows: list[dict[str, Any]], key: str) -> float:
    return float(np.median([float(r[key]) for r in rows]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--scenario", default="fig6_8_kappa_switching")
    ap.add_argument("--lockstep-seconds", type=float, default=10.0)
    ap.add_argument("--realtime-seconds", type=float, default=20.0)
    ap.add_argument("--fanout-only", action="store_true", help="the three-viewer run alone")
    args = ap.parse_args()
    from traction_bringup.processes import ros_isolation_env

    env = ros_isolation_env()
    import os

    os.environ.update(env)
    out: dict[str, Any] = {"scenario": args.scenario, "rounds": []}
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        lock_scenario = _long_scenario(args.scenario, args.lockstep_seconds, t)
        rt_scenario = _long_scenario(args.scenario, args.realtime_seconds, t)
        for r in range(0 if args.fanout_only else args.rounds):
            row: dict[str, Any] = {}
            order = ("without", "floor", "layout", "with")  # interleaved, the order reversed every other round
            for key in order if r % 2 == 0 else order[::-1]:
                viewers, floor, layout = (1 if key in ("with", "layout") else 0), key == "floor", key == "layout"
                row[f"lockstep_{key}"] = lock = measured_run(
                    lock_scenario, ["--single-process"], env, viewers, t, floor, layout
                )
                row[f"realtime_{key}"] = rt = measured_run(
                    rt_scenario, ["--graph", "onboard", "--realtime"], env, viewers, t, floor, layout
                )
                print(
                    f"round {r + 1} {key:7s}: lockstep x{lock['stepping_realtime_factor']:.2f} real time, "
                    f"CPU {lock['cpu_ms_per_step']['all']:.3f} ms a step (bridge or raw reader "
                    f"{lock['cpu_ms_per_step']['bridge']:.3f}, viewer {lock['cpu_ms_per_step']['viewers']:.3f}); "
                    f"real time p50 {rt['p50_ms']:.2f} ms, p99 {rt['p99_ms']:.2f} ms, "
                    f"{rt['answered_within_2_ms_percent']:.2f} % within 2 ms, {rt['watchdog_trips']} trips, CPU "
                    f"{rt['cpu_ms_per_step']['all']:.3f} ms a step (bridge or raw reader "
                    f"{rt['cpu_ms_per_step']['bridge']:.3f}, viewer {rt['cpu_ms_per_step']['viewers']:.3f})"
                    + "".join(
                        f"; viewer ({name}) missed {sum(v['missed_steps'].values())} control steps, "
                        f"{v['messages_per_s']:.0f} msg/s"
                        for name, run in (("lockstep", lock), ("real time", rt))
                        for v in run["viewers"]
                    )
                )
            out["rounds"].append(row)
        out["fanout"] = fan = measured_run(rt_scenario, ["--graph", "onboard", "--realtime"], env, 3, t)
    print(
        f"fan-out, 3 viewers, real time {args.realtime_seconds:g} s: "
        + ", ".join(
            f"{v['messages_per_s']:.0f} msg/s, {sum(v['missed_steps'].values())} steps missed" for v in fan["viewers"]
        )
        + f"; p99 {fan['p99_ms']:.2f} ms, bridge CPU {fan['cpu_ms_per_step']['bridge']:.3f} ms a step"
    )
    rounds = out["rounds"]
    if not rounds:
        if args.json:
            print(json.dumps(out))
        return 0
    lock_ratio = [
        r["lockstep_with"]["stepping_realtime_factor"] / r["lockstep_without"]["stepping_realtime_factor"]
        for r in rounds
    ]
    p99_ratio = [r["realtime_with"]["p99_ms"] / r["realtime_without"]["p99_ms"] for r in rounds]
    floor_lock = [
        r["lockstep_floor"]["stepping_realtime_factor"] / r["lockstep_without"]["stepping_realtime_factor"]
        for r in rounds
    ]
    layout_lock = [
        r["lockstep_layout"]["stepping_realtime_factor"] / r["lockstep_without"]["stepping_realtime_factor"]
        for r in rounds
    ]
    layout_p99 = [r["realtime_layout"]["p99_ms"] / r["realtime_without"]["p99_ms"] for r in rounds]
    floor_p99 = [r["realtime_floor"]["p99_ms"] / r["realtime_without"]["p99_ms"] for r in rounds]
    cpu_ratio = [
        r["lockstep_with"]["cpu_ms_per_step"]["all"] / r["lockstep_without"]["cpu_ms_per_step"]["all"] for r in rounds
    ]
    runs_with = [r[k] for r in rounds for k in ("lockstep_with", "realtime_with", "lockstep_layout", "realtime_layout")]
    runs_with.append(fan)
    missed = sum(sum(v["missed_steps"].values()) for run in runs_with for v in run["viewers"])
    out["ratios"] = ratios = {
        "lockstep_speed_with_over_without": float(np.median(lock_ratio)),
        "lockstep_cpu_with_over_without": float(np.median(cpu_ratio)),
        "realtime_p99_with_over_without": float(np.median(p99_ratio)),
        "layout_lockstep_speed_over_without": float(np.median(layout_lock)),
        "layout_realtime_p99_over_without": float(np.median(layout_p99)),
        "bridge_cpu_ms_per_step_lockstep_layout": float(
            np.median([r["lockstep_layout"]["cpu_ms_per_step"]["bridge"] for r in rounds])
        ),
        "floor_lockstep_speed_over_without": float(np.median(floor_lock)),
        "floor_realtime_p99_over_without": float(np.median(floor_p99)),
        "floor_reader_cpu_ms_per_step_lockstep": float(
            np.median([r["lockstep_floor"]["cpu_ms_per_step"]["bridge"] for r in rounds])
        ),
        "realtime_p50_with_ms": _median([r["realtime_with"] for r in rounds], "p50_ms"),
        "realtime_p50_without_ms": _median([r["realtime_without"] for r in rounds], "p50_ms"),
        "control_steps_missed_by_viewers": missed,
        "fanout_messages_per_s": [v["messages_per_s"] for v in fan["viewers"]],
        "bridge_cpu_ms_per_step_lockstep": float(
            np.median([r["lockstep_with"]["cpu_ms_per_step"]["bridge"] for r in rounds])
        ),
        "viewer_cpu_ms_per_step_lockstep": float(
            np.median([r["lockstep_with"]["cpu_ms_per_step"]["viewers"] for r in rounds])
        ),
    }
    out["targets"] = targets = {
        "no_control_step_lost": missed == 0,
        "lockstep_ge_0_9x": ratios["lockstep_speed_with_over_without"] >= 0.9,
        "realtime_p99_le_1_1x": ratios["realtime_p99_with_over_without"] <= 1.1,
        "floor_allows_lockstep_0_9x": ratios["floor_lockstep_speed_over_without"] >= 0.9,
        "floor_allows_realtime_p99_1_1x": ratios["floor_realtime_p99_over_without"] <= 1.1,
    }
    q = ratios
    print(
        f"medians of {len(rounds)} rounds: lockstep loop with the bridge "
        f"{q['lockstep_speed_with_over_without']:.2f}x without (CPU a step {q['lockstep_cpu_with_over_without']:.2f}x;"
        f" the bridge {q['bridge_cpu_ms_per_step_lockstep']:.3f} ms, the viewer "
        f"{q['viewer_cpu_ms_per_step_lockstep']:.3f} ms a step); real-time p99 "
        f"{q['realtime_p99_with_over_without']:.2f}x without (p50 {q['realtime_p50_with_ms']:.2f} against "
        f"{q['realtime_p50_without_ms']:.2f} ms); control steps missed by any viewer {missed}; floor (a raw rclpy "
        f"reader of the same topics, no forwarding): lockstep {q['floor_lockstep_speed_over_without']:.2f}x, "
        f"real-time p99 {q['floor_realtime_p99_over_without']:.2f}x, the reader "
        f"{q['floor_reader_cpu_ms_per_step_lockstep']:.3f} ms a step; a viewer with the axle layout open (its "
        f"topics only): lockstep {q['layout_lockstep_speed_over_without']:.2f}x, real-time p99 "
        f"{q['layout_realtime_p99_over_without']:.2f}x, the bridge {q['bridge_cpu_ms_per_step_lockstep_layout']:.3f} "
        "ms a step"
    )
    print("bridge targets: " + ", ".join(f"{k} {'met' if v else 'NOT met'}" for k, v in targets.items()))
    if args.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
