"""``traction damping-limit``: damping limit of a control scheme, two ways, and its noise torque."""

from __future__ import annotations

import argparse

from traction_contract.errors import ParameterError
from traction_runtime.strict_json import dumps as json_dumps

HELP = "damping limit of a control scheme, two ways, and its noise torque"


def build(p: argparse.ArgumentParser) -> None:
    from traction_controller.schemes import REGISTRY

    names = tuple(e.name for e in REGISTRY.values())
    p.add_argument("--drivetrain", default="unbranched_curved_tooth", metavar="NAME|PATH")
    p.add_argument("--scheme", default="standard", choices=names, help="control scheme (Tab. 6.5)")
    p.add_argument("--no-nonlinear", action="store_true", help="skip the two nonlinear-simulation limits (faster)")
    p.add_argument("--json", action="store_true", help="print a JSON object")


def run(args: argparse.Namespace) -> int:
    """Damping limit of a scheme, linearised and in the nonlinear plant, and its encoder-noise torque.

    The scheme's controller is its registry entry's, in the form that faces an event (the virtual filters:
    the yellow pair); the nonlinear limits build a fresh one per run.
    """
    from traction_controller.limits import nonlinear_damping_limit, small_signal_damping_limit
    from traction_controller.linear_analysis import damping_limit, noise_torque_rms
    from traction_controller.schemes import lookup
    from traction_controller.speed import PIParameters
    from traction_controller.tuning import design_model_for
    from traction_plant.params_io import load_drivetrain

    params = load_drivetrain(args.drivetrain)
    entry = lookup(args.scheme)
    pi = PIParameters()
    model = design_model_for(params)
    tunings = entry.tune(params, model, pi)
    linear = entry.build(tunings, model, pi).linear()

    def factory() -> object:
        return entry.build(tunings, model, pi).step  # an observer starts at the first measured speed

    out: dict[str, object] = {"drivetrain": params.name, "scheme": args.scheme}
    if entry.note:
        out["note"] = entry.note
    try:
        out["linear_limit_s_per_m"] = damping_limit(params, linear)
        out["noise_torque_rms_nm"] = noise_torque_rms(params, linear)
        out["stable_at_zero_gradient"] = True
    except ParameterError as exc:
        out.update(linear_limit_s_per_m=None, noise_torque_rms_nm=None, stable_at_zero_gradient=False, note=str(exc))
    # small signal (ideal encoder, 500 N*m kick: the linearisation's counterpart) and a large started event
    # with the plant's encoder (4 kN*m kick: clipped at the torque limit, the campaigns' regime); limits.py
    for key, measure in (
        ("nonlinear_limit_s_per_m", small_signal_damping_limit),
        ("nonlinear_limit_with_encoder_s_per_m", nonlinear_damping_limit),
    ):
        out[key] = None
        if args.no_nonlinear or not out["stable_at_zero_gradient"]:
            continue
        try:
            out[key] = measure(params, factory)  # type: ignore[arg-type]
        except ParameterError as exc:
            out["note"] = f"{key}: {exc}"
    if args.json:
        print(json_dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:38s} {v}")
    return 0
