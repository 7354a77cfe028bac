"""The locomotive's plant core against one axle's, in the same run.

One control period (1 ms, 8 substeps) of:

* ``one_axle``: the plant node's ``Simulator`` (the scalar fast path), one branched drive on curve III;
* ``vehicle_4`` / ``vehicle_6``: ``VehicleSimulator`` of ``bobo_eurosprinter`` (4 branched drives) and of
  ``bobobo_japanese`` (6 axle-hung drives), every axle in one numpy step, load shift and rail along the train on;
* ``vehicle_6_floor``: only the numpy calls no batch Heun step of six axles can do without (two operator
  products and two adhesion laws in their fewest calls per substep): the floor of the 1.5x target.

Each runs the same torque ramp open loop (the core alone, no controller), interleaved three times; printed
are the per-step percentiles and the ratio of each vehicle's step to the one-axle step (target for six axles:
<= 1.5x), and per axle. Usage: ``python benchmarks/vehicle_core.py [--json] [--steps N]``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrix products: BLAS threads only cost here

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import per_step_us

from traction_plant.adhesion import AdhesionCondition
from traction_plant.components import AdhesionProfile
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import PlantConfig, Simulator
from traction_plant.vehicle import VehicleSimulator, load_vehicle


def _config(drivetrain: str) -> PlantConfig:
    return PlantConfig(load_drivetrain(drivetrain), adhesion=AdhesionProfile.constant(AdhesionCondition.CURVE_III))


def _one_axle() -> Callable[[int], object]:
    sim = Simulator(_config("branched"))
    return lambda k: sim.advance(6000.0 * min(1.0, k / 500))


def _vehicle(name: str) -> Callable[[int], object]:
    v = load_vehicle(name)
    sim = VehicleSimulator(v, _config(v.drivetrains[0]))
    torque = np.zeros(v.n_axles)

    def step(k: int) -> None:
        torque.fill(6000.0 * min(1.0, k / 500))
        sim.advance(torque)

    return step


def _floor(name: str) -> Callable[[int], object]:
    """What no batch Heun step of the vehicle can do without: per substep, the two stacked operator products
    on the axles' columns and one adhesion law per half-step in its fewest numpy calls (|dv|, the two
    exponentials in one call, their weights, the sum, the sign). Not a simulation: the floor of the numpy
    calls, on the vehicle's own operators and buffers."""
    v = load_vehicle(name)
    batch = VehicleSimulator(v, _config(v.drivetrains[0])).batch
    w1, w2 = batch._w1.copy(), batch._w2.copy()
    m1, m2 = np.ascontiguousarray(batch._m1s[0]), np.ascontiguousarray(batch._m2s[0])
    out1, out2 = np.empty((m1.shape[0], v.n_axles)), np.empty((m2.shape[0], v.n_axles))
    dv, big, uz = np.full((2, v.n_axles), 0.5), np.empty((4, v.n_axles)), np.empty((2, v.n_axles))
    coef, amp = np.ones((4, v.n_axles)), np.ones((4, v.n_axles))

    def half() -> None:
        np.abs(dv, out=big[:2])
        big[2:] = big[:2]
        np.multiply(big, coef, out=big)
        np.exp(big, out=big)
        np.multiply(big, amp, out=big)
        np.add(big[:2], big[2:], out=uz)
        np.copysign(uz, dv, out=uz)

    def step(k: int) -> None:
        for _ in range(8):
            half()
            np.dot(m1, w1, out=out1)
            half()
            np.dot(m2, w2, out=out2)

    return step


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print a last line of JSON")
    ap.add_argument("--steps", type=int, default=3000, help="control periods per run (default 3000)")
    args = ap.parse_args()
    cases = {"one_axle": (_one_axle, 1), "vehicle_4": (lambda: _vehicle("bobo_eurosprinter"), 4)}
    cases["vehicle_6"] = (lambda: _vehicle("bobobo_japanese"), 6)
    cases["vehicle_6_floor"] = (lambda: _floor("bobobo_japanese"), 6)
    samples: dict[str, list[np.ndarray]] = {name: [] for name in cases}
    for _ in range(3):  # interleaved: the machine's speed drifts
        for name, (make, _axles) in cases.items():
            samples[name].append(per_step_us(make(), args.steps))
    out: dict[str, dict[str, float]] = {}
    for name, (_make, axles) in cases.items():
        us = np.concatenate(samples[name])
        out[name] = {
            "axles": axles,
            "step_p50_us": float(np.percentile(us, 50)),
            "step_p99_us": float(np.percentile(us, 99)),
        }
    base = out["one_axle"]["step_p50_us"]
    for name, row in out.items():
        row["ratio_to_one_axle"] = row["step_p50_us"] / base
        row["ratio_per_axle"] = row["ratio_to_one_axle"] / row["axles"]
        print(
            f"{name}: step p50 {row['step_p50_us']:.0f} us, p99 {row['step_p99_us']:.0f} us, "
            f"x{row['ratio_to_one_axle']:.2f} of one axle (x{row['ratio_per_axle']:.2f} per axle)"
        )
    met = out["vehicle_6"]["ratio_to_one_axle"] <= 1.5
    below_floor = out["vehicle_6_floor"]["ratio_to_one_axle"] > 1.5
    print(f"six axles <= 1.5x one axle's core step: {'met' if met else 'NOT met'}")
    print(
        f"the numpy calls a six-axle batch step cannot do without: x{out['vehicle_6_floor']['ratio_to_one_axle']:.2f}"
        f" of one axle's whole step ({'above' if below_floor else 'below'} the 1.5x target)"
    )
    if args.json:
        print(json.dumps({**out, "target_6_axles_ratio": 1.5, "met": met, "target_below_floor": below_floor}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
