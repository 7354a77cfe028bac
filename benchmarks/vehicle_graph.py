"""A locomotive's lockstep graph against one axle's, in the same run: CPU per axle-step.

Three ``traction run``s of the same physics, each stretched to ``--seconds`` of simulated time:

* ``one_axle``: the leading axle of ``bobo_wet_rail_standard`` alone (curve III, branched drive, standard PI),
  ``--graph embedded``: the baseline;
* ``vehicle_embedded``: the Bo'Bo' of ``bobo_wet_rail_standard`` (4 axles) on ``vehicle_embedded``;
* ``vehicle_onboard``: the same on ``vehicle_onboard`` (a control-unit process per axle, niced diagnostics);
* ``vehicle_group_embedded``: the Bo'Bo'Bo' of ``bobobo_group_control`` (6 axle-hung axles, three inverter
  groups, a controller per group and a monitor per axle, no estimator) on ``vehicle_group_embedded``.

Beside them, their message skeletons (``_skeleton_node.py``: the same topics, types and QoS, no work) in the
same run: the one-axle ``embedded`` skeleton, the ``vehicle`` skeleton of 4 axles and the ``vehicle_group``
skeleton of 6 axles in 3 groups, each on one executor - the floor of each ratio (what the contract's messages
alone cost per axle-step).

Each row: the lockstep loop's real-time factor and the CPU of every process of the run per control step,
sampled at the plant's 1 Hz ``/diagnostics`` between its 1000th step and 1000 steps before the end
(``benchmarks/graph.py``'s ``realtime_latency`` without a probe), and per axle-step. Printed: each vehicle
shape's CPU per axle-step over the one-axle graph's (target for ``vehicle_embedded``: <= 0.9x; the plant,
the recorder and ``/clock`` are shared), and each embedded vehicle graph's CPU a step over its own skeleton's
(target <= 2.5x). Usage: ``python benchmarks/vehicle_graph.py [--json] [--seconds S]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from graph import realtime_latency

SCENARIO = "bobo_wet_rail_standard"
GROUP_SCENARIO = "bobobo_group_control"
HERE = Path(__file__).resolve().parent


def skeleton_cpu_ms(roles: list[str], env: dict[str, str], repeats: int = 3) -> float:
    """The skeleton ``_skeleton_node.py ROLES...`` (one process): its CPU per lockstep step, ms (the least of
    ``repeats`` runs: the floor)."""
    best = float("inf")
    for _ in range(repeats):
        res = subprocess.run(
            [sys.executable, str(HERE / "_skeleton_node.py"), *roles],
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
            check=True,
        )
        got = json.loads(res.stdout.splitlines()[-1])
        best = min(best, 1e3 * float(got["cpu_s"]) / float(got["steps"]))
    return best


def _stretched(directory: Path, name: str, seconds: float) -> tuple[Path, dict[str, Any]]:
    """The shipped scenario ``name`` stretched to ``seconds``: its file and its data."""
    from traction_bringup.scenario import scenario_dir

    data = yaml.safe_load((scenario_dir() / f"{name}.yaml").read_text())
    data["duration_s"] = seconds
    path = directory / f"{name}_{seconds:g}s.yaml"
    path.write_text(yaml.safe_dump(data))
    return path, data


def _scenarios(directory: Path, seconds: float) -> tuple[Path, Path]:
    """The vehicle scenario stretched to ``seconds``, and its leading axle alone (no ``vehicle:``)."""
    vehicle, data = _stretched(directory, SCENARIO, seconds)
    single = dict(data, name=f"{SCENARIO}_one_axle", drivetrain="branched")
    single.pop("vehicle")
    one = directory / f"{SCENARIO}_one_axle.yaml"
    one.write_text(yaml.safe_dump(single))
    return vehicle, one


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--seconds", type=float, default=8.0, help="simulated time of each run, s")
    args = ap.parse_args()
    from traction_bringup.processes import ros_isolation_env

    env = ros_isolation_env()
    os.environ.update(env)  # this process reads the runs' /diagnostics on their isolated graph
    out: dict[str, Any] = {"scenario": SCENARIO, "seconds": args.seconds}
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        vehicle, one = _scenarios(t, args.seconds)
        group, _ = _stretched(t, GROUP_SCENARIO, args.seconds)
        runs: list[tuple[str, Path, str, int]] = [
            ("one_axle", one, "embedded", 1),
            ("vehicle_embedded", vehicle, "vehicle_embedded", 4),
            ("vehicle_onboard", vehicle, "vehicle_onboard", 4),
            ("vehicle_group_embedded", group, "vehicle_group_embedded", 6),
        ]
        for key, scenario, graph, axles in runs:
            row = realtime_latency(str(scenario), ["--graph", graph], t / f"{key}.mcap", env, False, False)
            row["axles"] = axles
            row["cpu_ms_per_axle_step"] = row["cpu_ms_per_step"] / axles
            out[key] = row
            print(
                f"{key:18s} {axles} axle(s): lockstep loop x{row['stepping_realtime_factor']:.2f} real time, CPU "
                f"{row['cpu_ms_per_step']:.3f} ms a step, {row['cpu_ms_per_axle_step']:.3f} ms an axle-step, "
                f"{row['status']}"
            )
    steps = "5000"
    one_skeleton = skeleton_cpu_ms(["plant+controller+estimator+monitor+recorder", steps], env)
    vehicle_skeleton = skeleton_cpu_ms(["vehicle", steps, "4"], env)
    group_skeleton = skeleton_cpu_ms(["vehicle_group", steps, "6", "3"], env)
    out["skeleton"] = sk = {
        "one_axle_ms_per_step": one_skeleton,
        "vehicle_4_ms_per_step": vehicle_skeleton,
        "vehicle_group_6_ms_per_step": group_skeleton,
        "vehicle_4_ms_per_axle_step": vehicle_skeleton / 4,
        "per_axle_over_one_axle": vehicle_skeleton / 4 / one_skeleton,
    }
    print(
        f"skeletons: one axle {one_skeleton:.3f} ms a step, 4-axle vehicle {vehicle_skeleton:.3f} ms "
        f"({sk['vehicle_4_ms_per_axle_step']:.3f} ms an axle-step, {sk['per_axle_over_one_axle']:.2f}x one axle's)"
    )
    out["vehicle_embedded"]["over_own_skeleton"] = own = out["vehicle_embedded"]["cpu_ms_per_step"] / vehicle_skeleton
    out["one_axle"]["over_own_skeleton"] = out["one_axle"]["cpu_ms_per_step"] / one_skeleton
    out["vehicle_group_embedded"]["over_own_skeleton"] = g_own = (
        out["vehicle_group_embedded"]["cpu_ms_per_step"] / group_skeleton
    )
    print(
        f"vehicle_embedded: {own:.2f}x its skeleton's CPU a step; vehicle_group_embedded {g_own:.2f}x its own "
        f"({group_skeleton:.3f} ms a step); one axle: {out['one_axle']['over_own_skeleton']:.2f}x its own"
    )
    base = out["one_axle"]["cpu_ms_per_axle_step"]
    for key in ("vehicle_embedded", "vehicle_onboard", "vehicle_group_embedded"):
        out[key]["per_axle_over_one_axle"] = ratio = out[key]["cpu_ms_per_axle_step"] / base
        print(f"{key}: CPU per axle-step {ratio:.2f}x the one-axle embedded graph's")
    if args.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
