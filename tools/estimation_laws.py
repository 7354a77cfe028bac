"""The calibrated and the literal wear / ageing law side by side (Eq. 4.55-4.56).

Usage: ``python tools/estimation_laws.py`` prints the estimator README's table: for each drive and wear state,
the true ``r_w'``, ``c_r'``, and what :meth:`DesignStage.estimate` reads from the full model's exact
frequencies by :class:`EstimationLaw` ``CALIBRATED`` and ``LITERAL``.
"""

from __future__ import annotations

import sys

from traction_estimator.estimation import EstimationLaw, load_design_stage
from traction_estimator.reduced_model import full_model_reference
from traction_plant.drivetrain import DriveTrain
from traction_plant.params_io import load_drivetrain

STATES = {
    "branched": [(1.0, 1.0), (0.949, 1.0), (0.898, 1.0), (1.0, 2.25), (0.898, 2.25)],
    "unbranched_curved_tooth": [(0.949, 1.0), (0.898, 1.0)],
}
LABELS = {"branched": "branched", "unbranched_curved_tooth": "curved-tooth"}


def main() -> int:
    """Print the table."""
    print("| drive | true r_w', c_r' | calibrated r_w', c_r' | literal r_w', c_r' |")
    print("| --- | --- | --- | --- |")
    for name, states in STATES.items():
        params, stage = load_drivetrain(name), load_design_stage(name)
        rubber = any(s.rubber for s in params.shafts)
        for rw, cr in states:
            ref = full_model_reference(DriveTrain(params.with_wear(rw, cr)))
            cal = stage.estimate(ref.omega2_rad_s, ref.omega3_rad_s, EstimationLaw.CALIBRATED)
            lit = stage.estimate(ref.omega2_rad_s, ref.omega3_rad_s, EstimationLaw.LITERAL)
            true = f"{rw:.3f}, {cr:.2f}" if rubber else f"{rw:.3f}, (1)"
            print(
                f"| {LABELS[name]} | {true} | {cal.rw_ratio:.4f}, {cal.cr_ratio:.3f} | "
                f"{lit.rw_ratio:.4f}, {lit.cr_ratio:.3f} |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
