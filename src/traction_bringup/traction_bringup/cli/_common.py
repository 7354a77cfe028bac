"""What the subcommands share: the handler types and the drive-train arguments."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from traction_contract.errors import ParameterError

if TYPE_CHECKING:
    from traction_estimator.estimation import EstimationLaw

Handler = Callable[[argparse.Namespace], int]
Builder = Callable[[argparse.ArgumentParser], None]


def _nearest_existing(path: Path) -> Path:
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def output_directory(text: str | Path, option: str = "--out") -> Path:
    """An output directory a command will write into, checked before any work: not an existing file, below a
    directory (nothing is created here: :func:`make_output_directory` does that once there is something
    to write).

    Raises
    ------
    ParameterError
        ``OPTION PATH is a file, not a directory``, or the nearest existing ancestor is a file.
    """
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise ParameterError(f"{option} {path} is a file, not a directory")
    ancestor = _nearest_existing(path.parent)
    if not ancestor.is_dir():
        raise ParameterError(f"{option} {path}: {ancestor} is a file, not a directory")
    return path


def output_file(text: str | Path, option: str = "--out") -> Path:
    """An output file a command will write, checked before any work: not an existing directory, its folder
    one that exists or can be made (made here, the file is not).

    Raises
    ------
    ParameterError
        ``OPTION PATH is a directory``, or its folder cannot be made (the system's reason named).
    """
    path = Path(text)
    if path.is_dir():
        raise ParameterError(f"{option} {path} is a directory, not a file")
    make_output_directory(path.parent, option, of=path)
    return path


def make_output_directory(path: Path, option: str = "--out", of: Path | None = None) -> bool:
    """``mkdir -p`` of an output directory; True if it was made here (for the caller to remove on failure).

    Raises
    ------
    ParameterError
        One line naming the option, the path and the system's reason (``/proc/x``: no such file or directory).
    """
    if path.is_dir():
        return False
    try:
        path.mkdir(parents=True)
    except OSError as exc:
        what = f"{option} {of if of is not None else path}"
        raise ParameterError(f"{what}: cannot make the directory {path}: {exc.strerror or exc}") from exc
    return True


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
    refuse_impossible: bool = False,
) -> dict[str, Any]:
    """The design stage's estimate from the two frequencies (Sec. 4.4), flagged when it extrapolates.

    With ``sigma_rad_s`` (the frequencies' 1-sigma) the estimate's 1-sigma follows the estimate. The warning
    (outside the wear range the design stage is fitted over) goes to stderr as
    ``traction COMMAND: warning: ...`` and into the result as ``warning``; ``extrapolated`` says either way.
    ``law`` (default calibrated) is :class:`~traction_estimator.estimation.EstimationLaw`; the result names it.
    With ``refuse_impossible`` (what a measurement gives, not a what-if) an estimate no drive can have is
    refused (:func:`impossible_estimate`).

    Raises
    ------
    ParameterError
        With ``refuse_impossible``: why the estimate is physically impossible.
    """
    from traction_estimator.estimation import EstimationLaw, load_design_stage

    law = EstimationLaw.CALIBRATED if law is None else law
    stage = load_design_stage(drivetrain)
    if refuse_impossible and (why := impossible_estimate(stage, omega2_rad_s, omega3_rad_s, law)):
        raise ParameterError(f"{drivetrain}: {why}")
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


#: how far an identified mode may lie outside the frequencies the design stage spans over its wear grid
#: before it is taken for another mode, not for wear (the wheelset mode read as omega2, say), relative
MODE_TOLERANCE = 0.25
#: the wheel radius ratios a wheel can have: a re-profiled wheel never grows, and the worn limit of the
#: fitted grid (0.898) with the same margin below it
PHYSICAL_RW_RATIO = (0.85, 1.02)


def impossible_estimate(stage: Any, omega2_rad_s: float, omega3_rad_s: float, law: Any) -> str | None:
    """Why a wear estimate from these frequencies is physically impossible, or ``None``.

    Impossible: a mode more than :data:`MODE_TOLERANCE` outside what the design stage's wear grid spans
    (another mode taken for it), a rubber stiffness ratio ``c_r' <= 0``, or a wheel radius ratio outside
    :data:`PHYSICAL_RW_RATIO`. What lies merely outside the fitted grid is an extrapolation (a warning).
    """
    box = stage.fitted_range_rad_s()
    if box is not None:
        for label, w, (lo, hi) in (("omega2", omega2_rad_s, box[0]), ("omega3", omega3_rad_s, box[1])):
            if not lo * (1 - MODE_TOLERANCE) <= w <= hi * (1 + MODE_TOLERANCE):
                return (
                    f"identified {label} = {w:.1f} rad/s lies more than {MODE_TOLERANCE:.0%} outside the "
                    f"{lo:.1f}..{hi:.1f} rad/s the drive's wear range spans: another mode, not wear"
                )
    est = stage.estimate(omega2_rad_s, omega3_rad_s, law)
    if not (est.cr_ratio > 0):
        return f"the estimate c_r' = {est.cr_ratio:.3f} is not a stiffness ratio (it must be > 0)"
    lo, hi = PHYSICAL_RW_RATIO
    if not lo <= est.rw_ratio <= hi:
        return f"the estimate r_w' = {est.rw_ratio:.3f} is no wheel of this drive (r_w' in {lo}..{hi})"
    return None
