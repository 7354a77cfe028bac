"""Modal state control against the virtual absorber at equal encoder noise (Tab. 6.5).

The seed ranks the virtual absorber above modal state control (Tab. 6.5: -0.12 against -0.10 s/m). The stored
designs rank them the other way, but they are not tuned alike: modal state control (``tools/tune_controllers.py``)
maximises the plain linearised damping limit with a 450 N*m noise budget; the virtual absorber
(``tools/tune_virtual_absorber.py``) maximises the limit down to which every pole still decays at >= 2 1/s,
with 97 % of modal state's noise. This tool puts both on one footing, per drive:

* the noise budget is the stored absorber's encoder-noise T_e RMS;
* modal state control is re-tuned within it (same tuner, seeds 0-3);
* the absorber is re-tuned for the plain linear limit (no decay margin) within it (same tuner, seeds 1-3);
* of a re-tuning's seeds the one with the best linear limit is kept among those whose linearised and
  small-signal nonlinear limits agree within 0.01 s/m - the rule the stored modal state tunings were chosen
  by (``tools/tune_controllers.py``: the tuner is multimodal, and some seeds' designs reach far beyond
  -0.15 s/m linearised but not on the nonlinear plant);
* every design is measured the same four ways: linear limit, limit with the 2 1/s decay margin, the nonlinear
  plant's small-signal limit (``limits.small_signal_damping_limit``) and the noise RMS.

Usage: ``python tools/compare_at_equal_noise.py [--json] [DRIVE ...]`` (default: both drives; about 15
minutes). Prints one markdown table (the controller README's) or, with ``--json``, one JSON object.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections.abc import Callable
from typing import Any

from traction_controller.design.modal_state import tune_modal_state
from traction_controller.design.virtual_absorber import tune_observer_absorber
from traction_controller.limits import small_signal_damping_limit
from traction_controller.linear_analysis import DiscreteController, damping_limit, noise_torque_rms
from traction_controller.modal_state import ModalStateController
from traction_controller.observer_absorber import ObserverAbsorberController, load_observer_absorber
from traction_controller.tuning import design_model_for, load_tuning
from traction_plant.drivetrain import DriveTrainParameters
from traction_plant.params_io import load_drivetrain

#: the random-search seeds of the re-tunings
MODAL_SEEDS = (0, 1, 2, 3)
ABSORBER_SEEDS = (1, 2, 3)
#: linearised and small-signal limits agree within this for a design to count (tools/tune_controllers.py), s/m
AGREE = 0.01
#: the seed's Tab. 6.5 (highly-stiff drive), s/m
SEED_TAB_6_5 = {"modal state": -0.10, "virtual absorber": -0.12}
MARGIN_1_S = 2.0


def measure(params: DriveTrainParameters, linear: DiscreteController, factory: Callable[[], Any]) -> dict[str, float]:
    """The four figures of one design."""
    return {
        "linear_limit_s_per_m": damping_limit(params, linear, tolerance_s_m=2e-4),
        "margin_limit_s_per_m": damping_limit(params, linear, tolerance_s_m=2e-4, margin_1_s=MARGIN_1_S),
        "small_signal_limit_s_per_m": small_signal_damping_limit(params, factory),
        "noise_torque_rms_nm": noise_torque_rms(params, linear),
    }


def compare(name: str) -> dict[str, Any]:
    """Every row of one drive (see the module docstring)."""
    params = load_drivetrain(name)
    model = design_model_for(params)
    absorber = load_observer_absorber(name)
    budget = absorber.noise_torque_rms_nm
    modal = load_tuning(name)

    def modal_row(t: Any) -> dict[str, float]:
        design = t.design(model)
        return measure(params, ModalStateController(design).linear(), lambda: ModalStateController(design).step)

    def absorber_row(t: Any) -> dict[str, float]:
        return measure(
            params, ObserverAbsorberController(t, model).linear(), lambda: ObserverAbsorberController(t, model).step
        )

    def best(candidates: list[tuple[int, Any]], row: Callable[[Any], dict[str, float]]) -> tuple[Any, dict[str, Any]]:
        measured = [(seed, t, row(t)) for seed, t in candidates]
        for seed, _t, r in measured:
            print(f"#   seed {seed}: {r}", file=sys.stderr)
        agreeing = [
            m for m in measured if abs(m[2]["linear_limit_s_per_m"] - m[2]["small_signal_limit_s_per_m"]) <= AGREE
        ]
        seed, t, r = min(agreeing or measured, key=lambda m: m[2]["linear_limit_s_per_m"])
        return t, {**r, "seed": seed, "seeds_agreeing": len(agreeing), "seeds": len(measured)}

    modal_eq, modal_eq_row = best(
        [(s, tune_modal_state(params, noise_limit_nm=budget, seed=s)) for s in MODAL_SEEDS], modal_row
    )
    absorber_lin, absorber_lin_row = best(
        [
            (s, tune_observer_absorber(params, model, noise_limit_nm=budget, margin_1_s=0.0, seed=s))
            for s in ABSORBER_SEEDS
        ],
        absorber_row,
    )

    rows = [
        ("modal state", "stored: max linear limit, 450 N*m budget", modal_row(modal)),
        ("modal state", f"re-tuned: max linear limit, {budget:.0f} N*m budget", modal_eq_row),
        ("virtual absorber", f"stored: max limit with 2 1/s margin, {budget:.0f} N*m budget", absorber_row(absorber)),
        ("virtual absorber", f"re-tuned: max linear limit, {budget:.0f} N*m budget", absorber_lin_row),
    ]
    return {
        "drivetrain": name,
        "noise_budget_nm": budget,
        "rows": [{"scheme": s, "design": d, **figures} for s, d, figures in rows],
        "tunings": {
            "modal_state_equal_noise": dataclasses.asdict(modal_eq),
            "virtual_absorber_linear": dataclasses.asdict(absorber_lin),
        },
    }


def table(results: list[dict[str, Any]]) -> str:
    """The README's markdown table."""
    lines = [
        "| drive | scheme | design | linear | with 2 1/s margin | nonlinear, small signal | T_e noise RMS | seed |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    drive = {"branched": "branched", "unbranched_curved_tooth": "curved-tooth"}
    for res in results:
        for r in res["rows"]:
            figures = [r["linear_limit_s_per_m"], r["margin_limit_s_per_m"], r["small_signal_limit_s_per_m"]]
            cells = " | ".join(f"{v:+.3f}".replace("-", "−") for v in figures)
            design = r["design"] + (f" (seed {r['seed']})" if "seed" in r else "")
            seed = f"{SEED_TAB_6_5[r['scheme']]:+.2f}".replace("-", "−")
            lines.append(
                f"| {drive.get(res['drivetrain'], res['drivetrain'])} | {r['scheme']} | {design} | {cells} | "
                f"{r['noise_torque_rms_nm']:.0f} N·m | {seed} |"
            )
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    """Compare and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("drives", nargs="*", default=["branched", "unbranched_curved_tooth"])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    results = []
    for name in args.drives:
        t0 = time.perf_counter()
        results.append(compare(name))
        print(f"# {name}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    print(json.dumps(results) if args.json else table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
