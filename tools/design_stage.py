"""Regenerate the estimator's design-stage files (seed Fig. 4.16, Sec. 4.4).

Usage: ``python tools/design_stage.py [NAME ...]`` writes
``src/traction_estimator/traction_estimator/data/design/<NAME>.yaml`` for the
built-in drive-trains (all by default) and prints the worst estimation errors.
"""

from __future__ import annotations

import sys

import numpy as np

from traction_estimator.estimation import DESIGN_DIR
from traction_estimator.estimation_fit import (
    PHI33_GRID,
    compute_design_stage,
    estimation_errors,
    phi33_criterion,
    worst_information_bound,
)
from traction_plant.params_io import DRIVETRAIN_NAMES, load_drivetrain


def main(argv: list[str]) -> int:
    """Write one design-stage file per drive-train."""
    names = argv or [n for n in DRIVETRAIN_NAMES if n != "axle_hung"]
    DESIGN_DIR.mkdir(parents=True, exist_ok=True)
    for name in names:
        params = load_drivetrain(name)
        stage = compute_design_stage(params)
        rubber = any(s.rubber for s in params.shafts)
        rw = np.linspace(0.898, 1.0, 13)
        cr = np.linspace(1.0, 2.25, 7) if rubber else np.array([1.0])
        exact = estimation_errors(stage, params, rw, cr, 0.0)
        band = estimation_errors(stage, params, rw, cr, 0.005)
        bound = worst_information_bound(params, rw, cr, 0.005)
        ratio = {k: abs(band[k]) / bound[k] for k in ("jt", "rw", "cr") if bound[k] > 0}
        header = (
            f"# Design stage of the {name} drive-train, written by tools/design_stage.py (do not edit).\n"
            f"# Worst errors over r_w' 0.898-1{', c_r 1-2.25' if rubber else ''}: exact frequencies "
            f"J_t {exact['jt']:+.4%}, r_w' {exact['rw']:+.4%}, c_r' {exact['cr']:+.4%};\n"
            f"# with +-0.5 % on omega2/omega3: J_t {band['jt']:+.3%}, r_w' {band['rw']:+.3%}, c_r' {band['cr']:+.3%};\n"
            f"# information bound over the same range {bound['jt']:.3%}, {bound['rw']:.3%}, {bound['cr']:.3%} "
            f"(worst / bound: " + ", ".join(f"{k} {v:.2f}" for k, v in ratio.items()) + ").\n"
        )
        lo, hi, beyond, far = PHI33_GRID[0], PHI33_GRID[-1], 1.9, 1000.0
        crit = phi33_criterion(params, [lo, hi, beyond, far])
        flat = abs(crit[1] - crit[3]) < 1e-4  # 0.01 percentage points from the limit phi33 -> inf
        header += (
            f"# phi33 {stage.phi33:.1f} (grid {lo:.1f}-{hi:.1f}); the criterion, the worst J_t error with the band, "
            f"at {lo:.1f} / {hi:.1f} / {beyond:.1f} / {far:.0f}: "
            + " / ".join(f"{c:.4%}" for c in crit)
            + "\n# "
            + (
                "flat at the grid's upper edge, within 0.01 percentage points of its limit phi33 -> inf: "
                "a wider grid buys nothing.\n"
                if flat
                else "NOT flat at the grid's upper edge: widen PHI33_GRID.\n"
            )
        )
        path = DESIGN_DIR / f"{name}.yaml"
        path.write_text(header + stage.to_yaml(), encoding="utf-8")
        print(header, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
