"""Regenerate the virtual-filter tunings (``traction_controller/data/virtual_filters/<name>.yaml``).

Usage: ``python tools/tune_virtual_filters.py [NAME ...]`` (default: branched and
unbranched_curved_tooth). Each file records the yellow and green filters and
what they reach on the linearised full plant: the damping limit and encoder-noise
torque with the yellow filter, the mode-2 decay rate with the green one.
"""

from __future__ import annotations

import sys
import time

from traction_controller.virtual_filters import FILTER_DIR, design_virtual_filters
from traction_plant.params_io import load_drivetrain


def main(argv: list[str]) -> int:
    """Tune and write one file per drive-train."""
    FILTER_DIR.mkdir(parents=True, exist_ok=True)
    for name in argv or ["branched", "unbranched_curved_tooth"]:
        t0 = time.perf_counter()
        tun = design_virtual_filters(load_drivetrain(name))
        header = (
            f"# Virtual filters of the {name} drive-train, written by tools/tune_virtual_filters.py.\n"
            f"# Yellow: linearised damping limit {tun.linear_limit_s_per_m:+.4f} s/m, encoder-noise T_e RMS "
            f"{tun.noise_torque_rms_nm:.0f} N*m (limit {tun.noise_limit_nm:.0f}).\n"
            f"# Green: mode-2 decay rate {tun.green_decay_1_s:.1f} 1/s at dmu/dDv = 0 "
            f"(standard PI {tun.standard_green_decay_1_s:.1f} 1/s).\n"
        )
        (FILTER_DIR / f"{name}.yaml").write_text(header + tun.to_yaml(), encoding="utf-8")
        print(header, end="")
        print(f"# ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
