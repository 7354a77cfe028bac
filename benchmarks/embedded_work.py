"""What the ``embedded`` lockstep loop runs at with parts of the nodes' work taken out.

The ``embedded`` graph file (every node on one executor in one process) is asked to run its lockstep loop at
x3 real time; its message skeleton (the contract's topics, types and QoS, no work: ``benchmarks/graph.py``'s
``skeleton_embedded``) is the floor. This measures, in one command and against that floor, how much of the
gap each part of the nodes' work is: ``traction run SCENARIO --graph embedded`` (lockstep) as the product
runs it, and through ``benchmarks/_ablated_run.py`` with the plant's integration removed, the recorder's MCAP
writes removed, and both. Runs are interleaved (``--rounds`` rounds of the four) because this machine's
speed drifts within minutes; each configuration's median is printed with its ratio to the full graph's.

Per configuration: the lockstep loop's real-time factor (``stepping_realtime_factor``), the loop's wall
time per step, and the run's CPU (``RUSAGE_CHILDREN``, start-up included). Usage:
``python benchmarks/embedded_work.py [--scenario NAME] [--rounds N] [--skeleton-repeats N] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any

from _timing import run_with_cpu

HERE = Path(__file__).resolve().parent

#: configuration -> ``TRACTION_ABLATE`` (the parts removed; ``_ablated_run.py``)
CONFIGS = {"full": "", "no_plant_integration": "plant", "no_recorder_writes": "recorder", "neither": "plant,recorder"}


def ablated_run(scenario: str, ablate: str, out: Path, env: dict[str, str]) -> dict[str, Any]:
    """One lockstep embedded run with ``ablate`` removed: loop real-time factor, loop wall s, CPU s, status."""
    command = [sys.executable, str(HERE / "_ablated_run.py"), "run", scenario, "--graph", "embedded"]
    res, cpu = run_with_cpu([*command, "--out", str(out), "--json"], {**env, "TRACTION_ABLATE": ablate})
    try:
        summary = json.loads(res.stdout.splitlines()[-1])
    except (IndexError, json.JSONDecodeError):
        raise RuntimeError(f"run with TRACTION_ABLATE={ablate!r} printed no summary:\n{res.stderr[-2000:]}") from None
    # without the recorder's writes the run's bag check finds the messages missing (exit 1): expected
    allowed = {0, 1} if "recorder" in ablate else {0}
    if res.returncode not in allowed or summary.get("stepping_realtime_factor") is None:
        raise RuntimeError(f"run with TRACTION_ABLATE={ablate!r} failed ({res.returncode}):\n{res.stderr[-2000:]}")
    return {
        "loop_x": summary["stepping_realtime_factor"],
        "loop_wall_s": summary["stepping_wall_s"],
        "cpu_s": cpu,
        "status": summary["status"],
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="fig6_8_kappa_switching")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--skeleton-repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    sys.path.insert(0, str(HERE))
    from graph import skeleton_shape

    from traction_bringup.processes import ros_isolation_env
    from traction_bringup.scenario import load_scenario

    env = ros_isolation_env()
    os.environ.update(env)
    steps = round(load_scenario(args.scenario).duration_s / 1e-3)
    floors = [skeleton_shape(5000, env, "embedded") for _ in range(args.skeleton_repeats)]
    floor = min(floors, key=lambda r: r["step_us"])
    print(
        f"skeleton embedded (no work)   lockstep x{floor['realtime_factor']:.2f}, {floor['step_us']:.0f} us per step "
        f"(best of {len(floors)})"
    )
    runs: dict[str, list[dict[str, Any]]] = {name: [] for name in CONFIGS}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for name, ablate in CONFIGS.items():
                run = ablated_run(args.scenario, ablate, Path(tmp) / f"{name}_{r}.mcap", env)
                runs[name].append(run)
                print(f"  round {r + 1} {name:22s} loop x{run['loop_x']:.2f}, CPU {run['cpu_s']:.1f} s", flush=True)
    rows: dict[str, Any] = {}
    for name, rs in runs.items():
        rows[name] = {
            "loop_x": statistics.median(r["loop_x"] for r in rs),
            "step_us": 1e6 * statistics.median(r["loop_wall_s"] for r in rs) / steps,
            "cpu_s": statistics.median(r["cpu_s"] for r in rs),
            "loop_x_runs": [r["loop_x"] for r in rs],
        }
    full = rows["full"]
    for name, row in rows.items():
        row["loop_x_over_full"] = row["loop_x"] / full["loop_x"]
        row["loop_x_over_skeleton"] = row["loop_x"] / floor["realtime_factor"]
        print(
            f"{name:22s} loop x{row['loop_x']:.2f} ({row['loop_x_over_full']:.2f} of full's speed-up, "
            f"{row['loop_x_over_skeleton']:.2f} of the skeleton's), {row['step_us']:.0f} us per step, "
            f"CPU {row['cpu_s']:.1f} s (median of {len(runs[name])})"
        )
    print(f"target: embedded loop >= x3; the skeleton's floor x{floor['realtime_factor']:.2f}")
    if args.json:
        print(json.dumps({"scenario": args.scenario, "skeleton_embedded": floor, "configs": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
