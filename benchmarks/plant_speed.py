"""Plant simulation speed, measured against a baseline in the same run.

Prints a human-readable report and, with ``--json``, a last line of JSON:

* ``single``: one branched-drive run with adhesion (curve III), backlash on
  the motor-side gear mesh (2-3; the brake-shaft mesh 3-8 carries no load and
  would rattle in its dead band) and encoder quantisation + noise, closed by a PI at 1 kHz:
  simulated seconds per wall second and per-step wall time percentiles;
* ``batch``: ``BatchSimulator`` with 256 scenarios over the gradient range
  of Fig. 3.10b in one process: scenario-seconds per wall second, and its
  ratio to the single simulator;
* ``batch_sharded``: the same 256 scenarios split over two processes (one
  per core), as a campaign runs them;
* ``vs_solve_ivp``: the speed-up over ``scipy.integrate.solve_ivp`` at matched
  accuracy on the 2 s slip-stick event of the accuracy test: the solve_ivp
  tolerance is lowered until its T67 error against a tight DOP853 reference is
  no larger than ours, then both are timed on the same event.

Usage: ``python benchmarks/plant_speed.py [--json] [--quick]``.
"""

from __future__ import annotations

import os

# Small matrix products (23 x 30 @ 30 x N) are slower with BLAS threads on 2 cores;
# the campaign shards over processes instead (see ``sharded``).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import dataclasses
import json
import time

import numpy as np

from traction_plant.adhesion import AdhesionCondition, AdhesionCurve
from traction_plant.components import AdhesionProfile, SensorParameters
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import BatchSimulator, PlantConfig, ReferenceSimulator, Simulator

KP, TN = 2000.0, 0.05


def _config(backlash: bool, sensor: SensorParameters | None = None, substeps: int = 8) -> PlantConfig:
    p = load_drivetrain("branched")
    if backlash:
        shafts = tuple(dataclasses.replace(s, backlash_rad=2e-4) if s.name == "2-3" else s for s in p.shafts)
        p = dataclasses.replace(p, shafts=shafts)
    cfg = PlantConfig(p, adhesion=AdhesionProfile.constant(AdhesionCondition.CURVE_III), substeps=substeps)
    return cfg if sensor is None else dataclasses.replace(cfg, sensor=sensor)


def single_run(duration_s: float) -> dict[str, float]:
    cfg = _config(backlash=True)
    sim = Simulator(cfg)
    rw, integ = cfg.drivetrain.wheel_radius_m, 0.0
    steps = round(duration_s / cfg.dt_s)
    per_step = np.zeros(steps)
    t_start = time.perf_counter()
    for k in range(steps):
        t0 = time.perf_counter()
        out = sim.outputs()
        err = (out.train_speed_m_s + 0.75 * min(1.0, k / 400)) / rw * 4.0 - out.measured_motor_speed_rad_s
        integ += KP / TN * err * cfg.dt_s
        sim.advance(min(max(KP * err + integ, -1e4), 1e4))
        per_step[k] = time.perf_counter() - t0
    wall = time.perf_counter() - t_start
    return {
        "simulated_s": duration_s,
        "wall_s": wall,
        "realtime_factor": duration_s / wall,
        "step_p50_us": float(np.percentile(per_step, 50) * 1e6),
        "step_p99_us": float(np.percentile(per_step, 99) * 1e6),
    }


def batch_run(n: int, duration_s: float, substeps: int = 8) -> dict[str, float]:
    cfg = _config(backlash=True, substeps=substeps)
    sim = BatchSimulator(cfg, n)
    grads = np.linspace(-0.04, -0.13, n)
    curves = [AdhesionCurve.from_falling_gradient(float(g)) for g in grads]
    sim.set_curves(curves, curves)
    md = sim.model
    rw, integ = cfg.drivetrain.wheel_radius_m, np.zeros(n)
    steps = round(duration_s / cfg.dt_s)
    t0 = time.perf_counter()
    for k in range(steps):
        z = sim.z
        err = (z[:, md.i_v] + 0.75 * min(1.0, k / 400)) / rw * 4.0 - z[:, 0]
        integ += KP / TN * err * cfg.dt_s
        sim.advance(np.clip(KP * err + integ, -1e4, 1e4))
    wall = time.perf_counter() - t0
    return {
        "scenarios": n,
        "simulated_s": duration_s,
        "wall_s": wall,
        "scenario_s_per_s": n * duration_s / wall,
    }


def _batch_worker(args: tuple[int, float]) -> float:
    return batch_run(*args)["wall_s"]


def sharded_batch_run(n: int, duration_s: float, workers: int = 2) -> dict[str, float]:
    """The same batch split over ``workers`` processes (one per core), run concurrently."""
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(workers) as pool:
        list(pool.map(_batch_worker, [(8, 0.05)] * workers))  # warm-up: imports, discretisation
        t0 = time.perf_counter()
        walls = list(pool.map(_batch_worker, [(n // workers, duration_s)] * workers))
        wall = time.perf_counter() - t0
    return {
        "scenarios": n,
        "workers": workers,
        "wall_s": wall,
        "worker_wall_s": walls,
        "scenario_s_per_s": n * duration_s / wall,
    }


def _event(sim_factory: object, steps: int, cfg: PlantConfig) -> tuple[np.ndarray, float]:
    """Run the 2 s start-up event with the discrete PI on a simulator; T67 per step, wall time."""
    sim = sim_factory()  # type: ignore[operator]
    rw, integ = cfg.drivetrain.wheel_radius_m, 0.0
    t67 = np.zeros(steps)
    t0 = time.perf_counter()
    for k in range(steps):
        if isinstance(sim, ReferenceSimulator):
            t67[k], v, meas = (
                sim.wheelset_shaft_torque_nm(),
                sim.z[sim.model.i_v],
                sim.measured_motor_speed_rad_s,
            )
        else:
            o = sim.outputs()
            t67[k], v, meas = (
                o.wheelset_shaft_torque_nm,
                o.train_speed_m_s,
                o.measured_motor_speed_rad_s,
            )
        err = (v + 0.75 * min(1.0, k / 400)) / rw * 4.0 - meas
        integ += KP / TN * err * cfg.dt_s
        cmd = KP * err + integ
        if abs(cmd) > 1e4:
            integ -= KP / TN * err * cfg.dt_s
            cmd = float(np.clip(cmd, -1e4, 1e4))
        sim.advance(cmd)
    return t67, time.perf_counter() - t0


def versus_solve_ivp(steps: int) -> dict[str, object]:
    cfg = _config(backlash=False, sensor=SensorParameters(0, 0.0))
    truth, _ = _event(lambda: ReferenceSimulator(cfg, rtol=1e-11, atol=1e-10), steps, cfg)
    amp = 0.5 * float(truth[steps // 2 :].max() - truth[steps // 2 :].min())
    ours, wall_ours = _event(lambda: Simulator(cfg), steps, cfg)
    err_ours = float(np.max(np.abs(ours - truth)) / amp)
    cfg4 = dataclasses.replace(cfg, substeps=4)
    ours4, _ = _event(lambda: Simulator(cfg4), steps, cfg4)
    err_ours4 = float(np.max(np.abs(ours4 - truth)) / amp)
    tried = []
    wall_ivp, err_ivp, rtol_match = float("nan"), float("nan"), None
    for rtol in (1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        res, wall = _event(lambda r=rtol: ReferenceSimulator(cfg, rtol=r, atol=r), steps, cfg)  # type: ignore[misc]
        err = float(np.max(np.abs(res - truth)) / amp)
        tried.append({"rtol": rtol, "error_rel": err, "wall_s": wall})
        if err <= err_ours:
            wall_ivp, err_ivp, rtol_match = wall, err, rtol
            break
    return {
        "event_s": steps * cfg.dt_s,
        "t67_amplitude_nm": amp,
        "ours_error_rel": err_ours,
        "ours_4_substeps_error_rel": err_ours4,
        "ours_wall_s": wall_ours,
        "solve_ivp_rtol_matched": rtol_match,
        "solve_ivp_error_rel": err_ivp,
        "solve_ivp_wall_s": wall_ivp,
        "speedup": wall_ivp / wall_ours,
        "solve_ivp_tried": tried,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print a last line of JSON")
    ap.add_argument("--quick", action="store_true", help="shorter runs (smoke test)")
    args = ap.parse_args()
    dur = 1.0 if args.quick else 5.0
    # this VM's speed varies by up to 40 % between runs: report the median of three
    runs = sorted((single_run(dur) for _ in range(3)), key=lambda r: r["realtime_factor"])
    single = dict(runs[1])
    single["realtime_factor_min"] = runs[0]["realtime_factor"]
    single["realtime_factor_max"] = runs[2]["realtime_factor"]
    print(
        f"single run: {single['realtime_factor']:.1f}x real time (median of 3, "
        f"{single['realtime_factor_min']:.1f}-{single['realtime_factor_max']:.1f}) "
        f"(step p50 {single['step_p50_us']:.0f} us, p99 {single['step_p99_us']:.0f} us)"
    )
    batch = batch_run(32 if args.quick else 256, 0.5 if args.quick else 2.0)
    batch["ratio_to_single"] = batch["scenario_s_per_s"] / single["realtime_factor"]
    print(
        f"batch of {batch['scenarios']}: {batch['scenario_s_per_s']:.0f} scenario-s/s "
        f"({batch['ratio_to_single']:.1f}x the single simulator)"
    )
    batch4 = batch_run(32 if args.quick else 256, 0.5 if args.quick else 2.0, substeps=4)
    print(f"batch of {batch4['scenarios']} at 4 substeps: {batch4['scenario_s_per_s']:.0f} scenario-s/s")
    shard = sharded_batch_run(batch["scenarios"], 0.5 if args.quick else 2.0)
    shard["ratio_to_one_process"] = shard["scenario_s_per_s"] / batch["scenario_s_per_s"]
    print(
        f"batch of {shard['scenarios']} over {shard['workers']} processes: "
        f"{shard['scenario_s_per_s']:.0f} scenario-s/s "
        f"({shard['ratio_to_one_process']:.2f}x one process)"
    )
    ivp = versus_solve_ivp(500 if args.quick else 2000)
    print(f"accuracy at 4 substeps: {ivp['ours_4_substeps_error_rel']:.2%} of the T67 amplitude")
    print(
        f"vs solve_ivp at matched accuracy (ours {ivp['ours_error_rel']:.2%} of the T67 amplitude, "
        f"solve_ivp rtol {ivp['solve_ivp_rtol_matched']}): {ivp['speedup']:.1f}x faster"
    )
    if args.json:
        print(
            json.dumps(
                {
                    "single": single,
                    "batch": batch,
                    "batch_4_substeps": batch4,
                    "batch_sharded": shard,
                    "vs_solve_ivp": ivp,
                }
            )
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
