"""``traction modes``: modal analysis of a drive-train (Tab. 3.1)."""

from __future__ import annotations

import argparse

from traction_bringup.cli._common import add_drivetrain_args
from traction_runtime.strict_json import dumps as json_dumps

HELP = "modal analysis of a drive-train (Tab. 3.1)"


def build(p: argparse.ArgumentParser) -> None:
    add_drivetrain_args(p)
    p.add_argument("--json", action="store_true", help="print a JSON object")


def run(args: argparse.Namespace) -> int:
    """Eigenfrequencies and most-stressed stiffness per mode (seed Tab. 3.1)."""

    from traction_plant.drivetrain import DriveTrain
    from traction_plant.params_io import load_drivetrain

    params = load_drivetrain(args.drivetrain, args.rw_ratio, args.cr_ratio)
    modal = DriveTrain(params).modal_analysis()
    freqs = [round(float(f), 4) for f in modal.frequencies_hz]
    stressed = modal.most_stressed()
    if args.json:
        print(
            json_dumps(
                {
                    "drivetrain": params.name,
                    "wheel_radius_ratio": params.wheel_radius_ratio,
                    "rubber_stiffness_ratio": params.rubber_stiffness_ratio,
                    "frequencies_hz": freqs,
                    "most_stressed": stressed,
                }
            )
        )
        return 0
    rw, cr = params.wheel_radius_ratio, params.rubber_stiffness_ratio
    print(f"{params.name}  (r_w' = {rw:g}, c_r' = {cr:g})")
    print(f"{'mode':>4}  {'frequency/Hz':>12}  most stressed stiffness (energy share)")
    for i, (f, name) in enumerate(zip(freqs, stressed, strict=True), start=1):
        share = "" if name is None else f"{name}  ({modal.energy_shares[:, i - 1].max():.0%})"
        print(f"{i:>4}  {f:>12.2f}  {share or 'rigid body'}")
    return 0
