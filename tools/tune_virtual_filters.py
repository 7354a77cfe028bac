"""Regenerate the virtual-filter tunings (``traction_controller/data/virtual_filters/<name>.yaml``).

Usage: ``python tools/tune_virtual_filters.py [NAME ...]`` (default: branched and
unbranched_curved_tooth). Each file records the yellow and green filters and
what they reach on the linearised full plant: the damping limit and encoder-noise
torque with the yellow filter, the mode-2 decay rate with the green one.
"""

from __future__ import annotations

import sys
import time

from traction_controller.design.virtual_filters import design_virtual_filters
from traction_controller.virtual_filters import FILTER_DIR, YELLOW_MARGIN_1_S, VirtualFilterTuning
from traction_plant.params_io import load_drivetrain

#: Decay margin (1/s) of the yellow filter per drive. The curved-tooth drive needs one: its margin-free optimum
#: holds the wheelset mode at about 1.5 1/s from -0.10 to -0.14 s/m, linear -0.141 s/m but nonlinear -0.09 s/m.
#: On the branched drive the margin-free optimum agrees with the nonlinear plant (-0.133 / -0.140 s/m) and a
#: 2 1/s margin costs 0.025 s/m.
MARGINS_1_S = {"branched": 0.0, "unbranched_curved_tooth": 2.0}


def tune(name: str) -> VirtualFilterTuning:
    """The tuning of one drive-train, as the stored file holds it (``tests/controller/test_stored_tunings``)."""
    return design_virtual_filters(load_drivetrain(name), margin_1_s=MARGINS_1_S.get(name, YELLOW_MARGIN_1_S))


def main(argv: list[str]) -> int:
    """Tune and write one file per drive-train."""
    FILTER_DIR.mkdir(parents=True, exist_ok=True)
    for name in argv or ["branched", "unbranched_curved_tooth"]:
        t0 = time.perf_counter()
        tun = tune(name)
        header = (
            f"# Virtual filters of the {name} drive-train, written by tools/tune_virtual_filters.py.\n"
            f"# Yellow: linearised damping limit {tun.linear_limit_s_per_m:+.4f} s/m, encoder-noise T_e RMS "
            f"{tun.noise_torque_rms_nm:.0f} N*m (limit {tun.noise_limit_nm:.0f}); with every pole decaying at "
            f">= {tun.margin_1_s:g} 1/s down to {tun.margin_limit_s_per_m:+.4f} s/m.\n"
            f"# Green: mode-2 decay rate {tun.green_decay_1_s:.1f} 1/s at dmu/dDv = 0 "
            f"(standard PI {tun.standard_green_decay_1_s:.1f} 1/s).\n"
        )
        (FILTER_DIR / f"{name}.yaml").write_text(header + tun.to_yaml(), encoding="utf-8")
        print(header, end="")
        print(f"# ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
