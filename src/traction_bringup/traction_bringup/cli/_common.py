"""What the subcommands share: the handler types and the drive-train arguments."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from traction_estimator.estimation import EstimationLaw

Handler = Callable[[argparse.Namespace], int]
Builder = Callable[[argparse.ArgumentParser], None]


def add_drivetrain_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--drivetrain",
        default="branched",
        metavar="NAME|PATH",
        help="branched, unbranched_rubber, unbranched_curved_tooth, axle_hung, or a YAML file",
    )
    p.add_argument("--rw-ratio", type=float, default=1.0, help="wheel radius ratio r_w' (1 = new)")
    p.add_argument("--cr-ratio", type=float, default=1.0, help="rubber stiffness ratio c_r' (1 = new)")


def wear_estimate(
    command: str,
    drivetrain: str,
    omega2_rad_s: float,
    omega3_rad_s: float,
    sigma_rad_s: tuple[float, float] | None = None,
    law: EstimationLaw | None = None,
) -> dict[str, Any]:
    """The design stage's estimate from the two frequencies (Sec. 4.4), flagged when it extrapolates.

    With ``sigma_rad_s`` (the frequencies' 1-sigma) the estimate's 1-sigma follows the estimate. The warning
    (outside the wear range the design stage is fitted over) goes to stderr as
    ``traction COMMAND: warning: ...`` and into the result as ``warning``; ``extrapolated`` says either way.
    ``law`` (default calibrated) is :class:`~traction_estimator.estimation.EstimationLaw`; the result names it.
    """
    from traction_estimator.estimation import EstimationLaw, load_design_stage

    law = EstimationLaw.CALIBRATED if law is None else law
    stage = load_design_stage(drivetrain)
    out: dict[str, Any] = dict(stage.estimate(omega2_rad_s, omega3_rad_s, law).as_dict())
    out["law"] = law.value
    if sigma_rad_s is not None:
        out.update(stage.estimate_sigma(omega2_rad_s, omega3_rad_s, *sigma_rad_s))
    warning = stage.extrapolation(omega2_rad_s, omega3_rad_s)
    out["extrapolated"] = warning is not None
    if warning is not None:
        out["warning"] = warning
        print(f"traction {command}: warning: {warning}", file=sys.stderr)
    return out
