"""``traction group-control``: the damping limits of two drives on one inverter (seed Sec. 2.1.1)."""

from __future__ import annotations

import argparse

from traction_runtime.strict_json import dumps as json_dumps

HELP = "damping limits of two drives on one inverter: the controlled sum mode, the uncontrolled difference mode"


def build(p: argparse.ArgumentParser) -> None:
    from traction_controller.schemes import REGISTRY

    names = tuple(e.name for e in REGISTRY.values())
    p.add_argument("--vehicle", default="bobobo_japanese", metavar="NAME|PATH", help="sets the wheel load and rating")
    p.add_argument("--drivetrain", default=None, metavar="NAME|PATH", help="default: the vehicle's drives")
    p.add_argument("--scheme", default="standard", choices=names, help="the group's controller, on the mean feedback")
    p.add_argument(
        "--slip-frequency-hz",
        type=float,
        default=None,
        help="the machines' rotor frequency at rated torque (default: the vehicle file's)",
    )
    p.add_argument("--pole-pairs", type=int, default=None, help="the machines' pole pairs (the vehicle's)")
    p.add_argument("--target", default="III", metavar="CURVE|S_PER_M", help="gradient the group must hold (I, II, III)")
    p.add_argument("--json", action="store_true", help="print a JSON object")


def _target_s_m(text: str) -> float:
    from traction_contract.errors import ParameterError
    from traction_plant.adhesion import SEED_GRADIENTS_S_M, AdhesionCondition

    try:
        return float(text)
    except ValueError:
        pass
    condition = AdhesionCondition.parse(text)
    if condition not in SEED_GRADIENTS_S_M:
        raise ParameterError(f"--target: {text!r} is no seed curve (I, II, III) and no gradient in s/m")
    return SEED_GRADIENTS_S_M[condition]


def run(args: argparse.Namespace) -> int:
    """Print the group's limits, the drive's modal damping and the damping factor the target needs."""
    from traction_controller.group_control import (
        MachinePair,
        difference_limit,
        group_limits,
        modal_damping_ratios,
        required_damping_factor,
        with_damping_factor,
    )
    from traction_controller.schemes import lookup
    from traction_controller.speed import PIParameters
    from traction_controller.tuning import design_model_for
    from traction_plant.drivetrain import DriveTrainParameters
    from traction_plant.params_io import load_drivetrain
    from traction_plant.vehicle import load_vehicle, starting_motor_torque_nm

    target = _target_s_m(args.target)
    vehicle = load_vehicle(args.vehicle)
    params = load_drivetrain(args.drivetrain or vehicle.drivetrains[0])
    train = vehicle.train(train_mass_kg=10 * vehicle.locomotive_mass_kg)
    rated_nm = starting_motor_torque_nm(vehicle, params)
    slip_hz = vehicle.machine_slip_frequency_hz if args.slip_frequency_hz is None else args.slip_frequency_hz
    pole_pairs = vehicle.machine_pole_pairs if args.pole_pairs is None else args.pole_pairs
    machines = MachinePair.from_rating(rated_nm, slip_hz, pole_pairs)
    entry = lookup(args.scheme)
    pi = PIParameters()
    model = design_model_for(params)
    linear = entry.build(entry.tune(params, model, pi), model, pi).linear()
    limits = group_limits(params, linear, machines, train=train)
    torque_sources, _ = difference_limit(params, MachinePair(0.0), train=train)
    factor_difference = required_damping_factor(params, lambda p: difference_limit(p, machines, train=train)[0], target)
    factor_group = required_damping_factor(
        params, lambda p: group_limits(p, linear, machines, train=train).group_s_per_m, target
    )

    def hz(value: float | None) -> float | None:
        return None if value is None else round(value, 1)

    def modes(p: DriveTrainParameters) -> list[list[float]]:
        return [[round(float(f), 1), round(float(z), 4)] for f, z in modal_damping_ratios(p)]

    out: dict[str, object] = {
        "vehicle": vehicle.name,
        "drivetrain": params.name,
        "scheme": args.scheme,
        "wheel_load_n": round(train.wheel_load_n, 1),
        "rated_motor_torque_nm": round(rated_nm, 1),
        "torque_slip_slope_nms_per_rad": round(machines.torque_slip_slope_nms_per_rad, 1),
        "sum_mode_limit_s_per_m": round(limits.sum_s_per_m, 4),
        "sum_mode_unstable_hz": hz(limits.sum_mode_hz),
        "difference_mode_limit_s_per_m": round(limits.difference_s_per_m, 4),
        "difference_mode_unstable_hz": hz(limits.difference_mode_hz),
        "difference_mode_limit_torque_sources_s_per_m": round(torque_sources, 4),
        "group_limit_s_per_m": round(limits.group_s_per_m, 4),
        "modes_hz_zeta": modes(params),
        "target_s_per_m": target,
        "group_holds_target": limits.group_s_per_m <= target,
        "damping_factor_difference_mode": None if factor_difference is None else round(factor_difference, 2),
        "damping_factor_group": None if factor_group is None else round(factor_group, 2),
    }
    if factor_group is not None and factor_group > 1.0:
        out["modes_hz_zeta_at_group_factor"] = modes(with_damping_factor(params, factor_group))
    if args.json:
        print(json_dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:46s} {v}")
    return 0
