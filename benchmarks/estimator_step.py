"""Estimator step time in the core, measured against a baseline in the same run.

* ``core_step``: one :meth:`VirtualSensorCore.step` - input checks, the
  full-order observer update (Eq. 5.11, discrete), the de-scaled reading
  (Eq. 5.38) and the identification buffer - i.e. everything the node does
  per ``drive/feedback`` except the DDS write;
* ``core_step_publish``: the same plus filling the ``VirtualSensors`` message
  the node publishes (its ``publish`` call is DDS and not part of the core);
* ``observer_update``: the bare :meth:`FullOrderObserver.update`;
* ``baseline_naive``: the same observer written the obvious way, allocating
  per step (``x = Phi @ x + Gamma * u``, correction, a new reading), as the
  reference the ratios are against.

Median and p99 per step in microseconds over ``--steps`` steps of a recorded
slip-stick run; the target is a median <= 30 us for ``core_step_publish``.
Usage: ``python benchmarks/estimator_step.py [--json] [--steps N]``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json

import numpy as np
from _timing import per_step_us

from traction_estimator.core import VirtualSensorCore
from traction_estimator.estimation import load_design_stage
from traction_estimator.observers import FullOrderObserver
from traction_plant.adhesion import AdhesionCondition
from traction_plant.components import AdhesionProfile
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import PlantConfig, Simulator

TARGET_MEDIAN_US = 30.0


def _signals(steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Motor speed and torque of an open-loop run with slip (realistic numbers, not a benchmark subject)."""
    cfg = PlantConfig(load_drivetrain("branched"), adhesion=AdhesionProfile.constant(AdhesionCondition.CURVE_III))
    sim = Simulator(cfg)
    w = np.empty(steps)
    te = np.empty(steps)
    for k in range(steps):
        o = sim.outputs()
        w[k], te[k] = o.measured_motor_speed_rad_s, o.estimated_torque_nm
        sim.advance(6000.0 + 1500.0 * np.sin(k / 15.0))
    return w, te


def _stats(us: np.ndarray) -> dict[str, float]:
    return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)), "mean_us": float(us.mean())}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print a JSON line at the end")
    ap.add_argument("--steps", type=int, default=20_000)
    args = ap.parse_args()
    w, te = _signals(args.steps)
    stage = load_design_stage("branched")
    model = stage.observer_model(stage.omega2_new_rad_s, stage.omega3_new_rad_s)

    core = VirtualSensorCore(stage)
    core_us = per_step_us(lambda k: core.step(k, w[k], te[k]), args.steps)

    from traction_msgs.msg import VirtualSensors

    from traction_contract import convert

    core2 = VirtualSensorCore(stage)
    msg = VirtualSensors()

    def step_publish(k: int) -> None:
        status = core2.step(k, w[k], te[k])
        # what the estimator node does per sample (traction_contract.convert, the reused message)
        convert.fill_virtual_sensors(msg, msg.header, k, status, core2.record.revision, core2.reading)

    pub_us = per_step_us(step_publish, args.steps)

    obs = FullOrderObserver(model, 1e-3)
    obs.reset(float(w[0]))
    upd_us = per_step_us(lambda k: obs.update(w[k], te[k]), args.steps)

    phi, gam, lc, c, u_g = obs.phi, obs.gamma, obs.l_current, obs.c, model.gear_ratio
    state = {"x": np.zeros(6), "u": 0.0}

    def naive(k: int) -> None:
        x_bar = phi @ state["x"] + gam * state["u"]
        x = x_bar + lc * (w[k] / u_g - c @ x_bar)
        state["x"], state["u"] = x, te[k] * u_g
        _reading = [x[0] * u_g, x[2], x[4], x[1], x[3], x[5]]

    base_us = per_step_us(naive, args.steps)
    # the naive form computes the same estimate
    check = FullOrderObserver(model, 1e-3)
    ref = check.run(w[:2000], te[:2000])
    state = {"x": ref[0].copy(), "u": te[0] * u_g}
    for k in range(1, 2000):
        naive(k)
    assert np.allclose(state["x"], ref[1999], rtol=1e-9, atol=1e-6), "naive baseline diverged from the observer"

    res = {
        "core_step": _stats(core_us),
        "core_step_publish": _stats(pub_us),
        "observer_update": _stats(upd_us),
        "baseline_naive": _stats(base_us),
        "ratio_core_publish_to_naive": float(np.median(pub_us) / np.median(base_us)),
        "ratio_update_to_naive": float(np.median(upd_us) / np.median(base_us)),
        "target_median_us": TARGET_MEDIAN_US,
        "meets_target": bool(np.median(pub_us) <= TARGET_MEDIAN_US),
        "steps": args.steps,
    }
    for key in ("core_step", "core_step_publish", "observer_update", "baseline_naive"):
        s = res[key]
        assert isinstance(s, dict)
        print(f"{key:20s} median {s['median_us']:7.2f} us   p99 {s['p99_us']:7.2f} us")
    print(
        f"core+message / naive: {res['ratio_core_publish_to_naive']:.2f}x, update / naive: "
        f"{res['ratio_update_to_naive']:.2f}x; target median <= {TARGET_MEDIAN_US} us: {res['meets_target']}"
    )
    if args.json:
        print(json.dumps(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
