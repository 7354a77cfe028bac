"""Regenerate the virtual absorber tunings (``traction_controller/data/virtual_absorber/<name>.yaml``).

Usage: ``python tools/tune_virtual_absorber.py [NAME ...]`` (default: branched and
unbranched_curved_tooth). Each file records the absorber and observer ratios of
:mod:`traction_controller.observer_absorber` and what they reach on the
linearised full plant: the damping limit, the limit with the decay margin and
the encoder-noise torque.
"""

from __future__ import annotations

import sys
import time

from traction_controller.design.virtual_absorber import tune_observer_absorber
from traction_controller.observer_absorber import ABSORBER_DIR, ObserverAbsorberTuning
from traction_controller.tuning import design_model_for, load_tuning
from traction_plant.params_io import load_drivetrain

#: The absorber's noise budget: this share of modal state control's encoder-noise torque on the same drive
#: (Sec. 6.6.1: the virtual absorber amplifies the sensor noise less).
NOISE_SHARE = 0.97
#: Random-search seeds; the best margin limit within the budget is kept.
SEEDS = (1, 2, 3)


def tune(name: str) -> ObserverAbsorberTuning:
    """The tuning of one drive-train, as the stored file holds it (``tests/controller/test_stored_tunings``)."""
    params = load_drivetrain(name)
    model = design_model_for(params)
    noise_limit = NOISE_SHARE * load_tuning(name).noise_torque_rms_nm
    return min(
        (tune_observer_absorber(params, model, noise_limit_nm=noise_limit, seed=s) for s in SEEDS),
        key=lambda c: c.margin_limit_s_per_m + max(0.0, c.noise_torque_rms_nm - noise_limit) / 1000.0,
    )


def main(argv: list[str]) -> int:
    """Tune and write one file per drive-train."""
    ABSORBER_DIR.mkdir(parents=True, exist_ok=True)
    for name in argv or ["branched", "unbranched_curved_tooth"]:
        t0 = time.perf_counter()
        t = tune(name)
        header = (
            f"# Virtual absorber (on the observer's indirect-driven wheel) of the {name} drive-train,\n"
            f"# written by tools/tune_virtual_absorber.py. Linearised damping limit "
            f"{t.linear_limit_s_per_m:+.4f} s/m;\n"
            f"# every pole decays at >= {t.margin_1_s:g} 1/s down to {t.margin_limit_s_per_m:+.4f} s/m; encoder-noise\n"
            f"# T_e RMS {t.noise_torque_rms_nm:.0f} N*m (limit {t.noise_limit_nm:.0f}).\n"
        )
        (ABSORBER_DIR / f"{name}.yaml").write_text(header + t.to_yaml(), encoding="utf-8")
        print(header, end="")
        print(f"# ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
