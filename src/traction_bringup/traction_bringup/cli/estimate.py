"""``traction estimate``: wear/ageing and reduced model from omega2, omega3 (Sec. 4.4)."""

from __future__ import annotations

import argparse

from traction_bringup.cli._common import wear_estimate
from traction_runtime.strict_json import dumps as json_dumps

HELP = "wear/ageing and reduced model from omega2, omega3 (Sec. 4.4)"


def build(p: argparse.ArgumentParser) -> None:
    p.add_argument("--drivetrain", default="branched", metavar="NAME|PATH", help="design stage (name or YAML)")
    p.add_argument("--omega2", type=float, required=True, help="identified omega2, rad/s")
    p.add_argument("--omega3", type=float, required=True, help="identified omega3, rad/s")
    p.add_argument(
        "--law",
        choices=["calibrated", "literal"],
        default="calibrated",
        help="c_r' and r_w' by the design stage's calibration (default) or Eq. 4.55-4.56 as written",
    )
    p.add_argument("--json", action="store_true", help="print a JSON object")


def run(args: argparse.Namespace) -> int:
    """Parameter estimation (Sec. 4.4): J_t, c_r', r_w' and the reduced model from omega2, omega3."""

    from traction_estimator.estimation import EstimationLaw

    d = wear_estimate("estimate", args.drivetrain, args.omega2, args.omega3, law=EstimationLaw(args.law))
    if args.json:
        print(json_dumps(d))
    else:
        for k, v in d.items():
            if isinstance(v, float):
                print(f"{k:20s} {v:.6g}")
    return 0
