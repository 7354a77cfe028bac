"""Regenerate the modal state controller tunings (``traction_controller/data/modal_state/<name>.yaml``).

Usage: ``python tools/tune_controllers.py [NAME ...]`` (default: branched and
unbranched_curved_tooth). Each file records the poles and the linearised
damping limit and encoder-noise torque they reach on the full plant.
"""

from __future__ import annotations

import sys
import time

from traction_controller.design.modal_state import tune_modal_state
from traction_controller.tuning import TUNING_DIR, ModalStateTuning
from traction_plant.params_io import load_drivetrain

#: Random-search seed per drive: the one whose design's linearised and nonlinear limits agree within 0.01 s/m
#: (seeds 0 and 1 on the stiff drive reach -0.118 / -0.167 s/m linearised but -0.102 / -0.145 s/m nonlinear).
SEEDS = {"branched": 0, "unbranched_curved_tooth": 2}


def tune(name: str) -> ModalStateTuning:
    """The tuning of one drive-train, as the stored file holds it (``tests/controller/test_stored_tunings``)."""
    return tune_modal_state(load_drivetrain(name), seed=SEEDS.get(name, 0))


def main(argv: list[str]) -> int:
    """Tune and write one file per drive-train."""
    TUNING_DIR.mkdir(parents=True, exist_ok=True)
    for name in argv or ["branched", "unbranched_curved_tooth"]:
        t0 = time.perf_counter()
        tuning = tune(name)
        header = (
            f"# Modal state controller tuning of the {name} drive-train, written by tools/tune_controllers.py.\n"
            f"# Linearised damping limit {tuning.linear_limit_s_per_m:+.4f} s/m, encoder-noise T_e RMS "
            f"{tuning.noise_torque_rms_nm:.0f} N*m (limit {tuning.noise_limit_nm:.0f}).\n"
        )
        (TUNING_DIR / f"{name}.yaml").write_text(header + tuning.to_yaml(), encoding="utf-8")
        print(header, end="")
        print(f"# ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
