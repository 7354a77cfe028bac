"""Controller step time in the core, per scheme, against a baseline in the same run.

Every scheme of the registry (:data:`traction_controller.schemes.REGISTRY`), its controller in the form that
faces an event (:meth:`SchemeEntry.controller`; ``passive`` is the standard PI's controller and is timed as
the whole core instead):

* ``standard``: :class:`StandardController.step` (Eq. 2.1, modified windup form);
* ``modal_state``: :class:`ModalStateController.step` - input checks, the
  extended observer (Eq. 5.6-5.15), state feedback with the simplified
  feed-forward (Eq. 6.20-6.21), integrator with windup prevention;
* ``virtual_absorber``: PI + the absorber on the observer's indirect-driven
  wheel (observer, 2-state absorber, modal gain);
* ``virtual_filters``: PI + the green resonant filter + the yellow pair, the absorber on the observer;
* the analysis-only ``virtual_absorber_eq631`` / ``_case3`` (the exact Eq. 6.45 / 6.49 filters) and
  ``virtual_filters_resonant`` (green and yellow resonant filters);
* ``passive_core``: the whole core with the passive scheme (PI, observer,
  front end, state machine, T_r reduction);
* ``baseline_naive``: the modal state law written the obvious way with a
  per-step allocation (``x = M @ z`` on new arrays, a dot product for ``r x``).

Median and p99 per step in microseconds; the target is a median <= 50 us for the runtime schemes.
Usage: ``python benchmarks/controller_step.py [--json] [--steps N]``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json

import numpy as np
from _timing import per_step_us

from traction_controller.controller_design import build_core
from traction_controller.modal_state import ModalStateController
from traction_controller.schemes import REGISTRY, Scheme
from traction_controller.speed import PIParameters
from traction_controller.tuning import design_model_for, load_tuning
from traction_plant.params_io import load_drivetrain

TARGET_MEDIAN_US = 50.0


def _stats(us: np.ndarray) -> dict[str, float]:
    return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--steps", type=int, default=20_000)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    w = 100.0 + rng.normal(0.0, 0.3, args.steps)
    te = 5000.0 + rng.normal(0.0, 200.0, args.steps)
    params = load_drivetrain("unbranched_curved_tooth")
    design = load_tuning(params.name).design(design_model_for(params))

    res: dict[str, object] = {}
    for entry in REGISTRY.values():
        if entry.scheme is Scheme.PASSIVE:
            continue  # the standard PI's controller; timed as the whole core below
        ctrl = entry.controller(params)
        res[entry.name] = _stats(per_step_us(lambda k, c=ctrl: c.step(101.0, w[k], te[k]), args.steps))
    ms = ModalStateController(design)
    obs = ms.observer
    m, r, u_g = obs._m, ms.gains, design.model.gear_ratio
    state = {"x": np.zeros(6), "u": 0.0, "xi": 0.0}

    def naive(k: int) -> float:
        z = np.concatenate([state["x"], [state["u"], w[k] / u_g]])
        x = m @ z
        xc = np.array([x[0] - 101.0 / u_g, x[1], x[2] - 101.0 / u_g, x[3], x[4] - 101.0 / u_g, te[k] * u_g])
        v = float(-(r[:6] @ xc) - r[6] * state["xi"]) / u_g
        state["x"], state["u"] = x, te[k] * u_g
        state["xi"] += 1e-3 * (101.0 - w[k]) / u_g
        return min(max(v, -1e4), 1e4)

    res["baseline_naive"] = _stats(per_step_us(naive, args.steps))
    core = build_core(Scheme.PASSIVE, PIParameters(), params.name)  # PI + observer + front end + state machine
    res["passive_core"] = _stats(per_step_us(lambda k: core.step(k, 101.0, w[k], te[k]), args.steps))
    keys = [k for k in res if k != "baseline_naive"] + ["baseline_naive"]
    runtime = [e.name for e in REGISTRY.values() if e.runtime and e.name in res] + ["passive_core"]
    base = res["baseline_naive"]["median_us"]  # type: ignore[index]
    for key in keys:
        s = res[key]
        assert isinstance(s, dict)
        s["ratio_to_naive"] = s["median_us"] / base
        print(
            f"{key:24s} median {s['median_us']:6.2f} us  p99 {s['p99_us']:6.2f} us  ({s['ratio_to_naive']:.2f}x naive)"
        )
    not_runtime = [e.name for e in REGISTRY.values() if not e.runtime]
    res["not_runtime"] = not_runtime
    res["target_median_us"] = TARGET_MEDIAN_US
    res["meets_target"] = all(res[k]["median_us"] <= TARGET_MEDIAN_US for k in runtime)  # type: ignore[index]
    print(
        f"target median <= {TARGET_MEDIAN_US} us (runtime schemes): {res['meets_target']}; "
        f"analysis only: {', '.join(not_runtime)}"
    )
    if args.json:
        print(json.dumps(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
