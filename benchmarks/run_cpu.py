"""The CPU a lockstep ``traction run`` costs, this checkout against a baseline checkout, interleaved.

On this virtual machine the wall-clock figures drift by a factor of two within an hour, so a change's effect on
the graph is measured as CPU, in pairs: ``traction run SCENARIO --graph GRAPH`` (lockstep) once with the
baseline's sources first on ``PYTHONPATH`` and once with this checkout's, ``--pairs`` times, alternating. The
CPU is every process of the run (user + system of the waited-for children, ``RUSAGE_CHILDREN``: the graph's
hosts are the run's children), start-up included - the same in both unless the change is in it. Prints each
run (CPU, lockstep loop real-time factor, status), the means and the ratio new / baseline. Make the baseline
with ``git worktree add /tmp/baseline REV``. Usage:
``python benchmarks/run_cpu.py --baseline DIR [--graph NAME] [--scenario NAME] [--pairs N] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

from _timing import run_with_cpu

HERE = Path(__file__).resolve().parent
TRACTION = str(Path(sys.executable).parent / "traction")


def run_cpu_s(scenario: str, graph: str, source: Path, env: dict[str, str], out: Path) -> dict[str, Any]:
    """One lockstep run with ``source``'s packages first on the path: its CPU (all processes) and summary."""
    paths = [str(source), *sorted(str(p) for p in (source / "src").iterdir() if p.is_dir())]
    run_env = {**env, "PYTHONPATH": os.pathsep.join(paths)}
    res, cpu = run_with_cpu([TRACTION, "run", scenario, "--graph", graph, "--out", str(out), "--json"], run_env)
    if res.returncode != 0:
        raise RuntimeError(f"traction run with {source} failed ({res.returncode}):\n{res.stderr[-2000:]}")
    summary = json.loads(res.stdout.splitlines()[-1])
    return {"cpu_s": cpu, "loop_x": summary.get("stepping_realtime_factor"), "status": summary["status"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, required=True, help="a checkout of the baseline (git worktree)")
    ap.add_argument("--graph", default="onboard")
    ap.add_argument("--scenario", default="fig6_8_kappa_switching")
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    from traction_bringup.processes import ros_isolation_env

    env = ros_isolation_env()
    sources = {"baseline": args.baseline.resolve(), "this": HERE.parent}
    runs: dict[str, list[dict[str, Any]]] = {k: [] for k in sources}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.pairs):
            for key, source in sources.items():
                row = run_cpu_s(args.scenario, args.graph, source, env, Path(tmp) / f"{key}_{i}.mcap")
                runs[key].append(row)
                print(f"{key:8s} {args.graph}: CPU {row['cpu_s']:.1f} s, loop x{row['loop_x']:.2f}, {row['status']}")
    mean = {k: sum(r["cpu_s"] for r in v) / len(v) for k, v in runs.items()}
    out = {"graph": args.graph, "scenario": args.scenario, "runs": runs, "mean_cpu_s": mean}
    out["this_over_baseline"] = mean["this"] / mean["baseline"]
    print(
        f"mean CPU: baseline {mean['baseline']:.1f} s, this {mean['this']:.1f} s "
        f"(x{out['this_over_baseline']:.2f}) over {args.pairs} interleaved pairs"
    )
    if args.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
