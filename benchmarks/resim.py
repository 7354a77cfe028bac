"""``traction resim``'s core path against the recorded run's real time, beside what reading the bag alone costs.

A virtual-absorber run (``fig6_21_virtual_absorber``, single process) is recorded once; then, interleaved
``--repeats`` times on one core:

* ``read``: the floor, the same ``decoded`` pass over the bag that resim makes (the controller's and the
  estimator's inputs and outputs deserialised), no controller, no estimator;
* ``sessions``: the controller and estimator sessions alone over the bag's messages, already read (what
  resim computes beyond its reading; the cores' own step, ``controller_step.py`` and ``estimator_step.py``, is
  the floor under it);
* ``resim``: :func:`traction_bringup.resim.resim` of the bag (read, controller and estimator sessions,
  comparison);
* ``through_nodes`` (once, after the repeats; ``--no-through-nodes`` leaves it out):
  :func:`traction_bringup.resim_nodes.resim_through_nodes`, the same bag through the controller and estimator
  nodes over DDS (node start-up and the replay's discovery waits included), reported beside the core path.

Printed: each one's wall time (median of the repeats), its multiple of the run's simulated time (the target for
resim: >= 50x real time, one core), and resim's ratio to the floor. Usage:
``python benchmarks/resim.py [--json] [--repeats N]``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TARGET_X_REALTIME = 50.0


def _record(out: Path) -> float:
    """Record the virtual-absorber scenario; returns its simulated seconds."""
    exe = Path(sys.executable).with_name("traction")
    res = subprocess.run(
        [str(exe), "run", "fig6_21_virtual_absorber", "--single-process", "--out", str(out), "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    return float(json.loads(res.stdout.splitlines()[-1])["simulated_s"])


def _read_only(bag: Path) -> int:
    from traction_bringup.resim import TOPICS
    from traction_monitor.bag import decoded

    return sum(1 for _ in decoded(bag, *TOPICS))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print a last line of JSON")
    ap.add_argument("--repeats", type=int, default=3, help="interleaved repeats (default 3)")
    ap.add_argument("--no-through-nodes", action="store_true", help="leave out the --through-nodes row")
    args = ap.parse_args()
    from traction_bringup.resim import _core_outputs, prepare, resim

    bag = Path(tempfile.mkdtemp(prefix="resim-bench-")) / "va.mcap"
    simulated_s = _record(bag)
    times: dict[str, list[float]] = {"read": [], "sessions": [], "resim": []}
    prepared = prepare(bag)
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        _read_only(bag)
        times["read"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        _core_outputs(prepared)
        times["sessions"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        result = resim(bag)
        times["resim"].append(time.perf_counter() - t0)
    assert result.within, result.as_dict()  # the benchmark measures a correct resimulation
    if not args.no_through_nodes:
        from traction_bringup.processes import ros_isolation_env
        from traction_bringup.resim_nodes import resim_through_nodes

        os.environ.update(ros_isolation_env())
        t0 = time.perf_counter()
        nodes = resim_through_nodes(bag)
        times["through_nodes"] = [time.perf_counter() - t0]
        assert nodes.within, nodes.as_dict()
    walls = {name: float(np.median(values)) for name, values in times.items()}
    out: dict[str, object] = {"simulated_s": simulated_s, "steps": result.torque.steps_compared}
    for name, wall in walls.items():
        out[name] = {"wall_s": wall, "x_realtime": simulated_s / wall}
        print(f"{name}: {wall:.2f} s for {simulated_s:g} s simulated, {simulated_s / wall:.1f}x real time")
    met = simulated_s / walls["resim"] >= TARGET_X_REALTIME
    out.update(
        resim_to_read=walls["resim"] / walls["read"],
        read_below_target=simulated_s / walls["read"] < TARGET_X_REALTIME,
        met=met,
    )
    print(
        f"resim {walls['resim'] / walls['read']:.2f}x the reading alone; >= {TARGET_X_REALTIME:g}x real time: "
        f"{'met' if met else 'NOT met'} (the reading alone: {simulated_s / walls['read']:.1f}x)"
    )
    if args.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
