"""The controller README's damping-limit table against the command that prints it.

Every row of ``src/traction_controller/README.md``'s table of Tab. 6.5 is read, its drive and scheme mapped
to ``traction damping-limit`` arguments, the command run (in process) and each printed figure compared at the
precision the table shows: the docs cannot drift from the code again. The encoder column is held to
``NUMERICS_SPREAD_S_M`` instead: noisy nonlinear runs at the edge of stability, whose bisected limit the
machine's floating-point kernels move by up to that much (``tests/_support/limit_targets.py``).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tests._support.limit_targets import NUMERICS_SPREAD_S_M, damping_limit_json

README = Path(__file__).resolve().parents[2] / "src" / "traction_controller" / "README.md"
HEADER = "| drive | scheme | linear | nonlinear, small signal | nonlinear, encoder + 4 kN·m | T_e noise RMS |"
DRIVES = {"branched": "branched", "curved-tooth": "unbranched_curved_tooth"}
#: a row's scheme label -> the command's --scheme (a label naming its scheme in backticks is taken as named)
LABELS = {
    "standard PI": "standard",
    "modal state": "modal_state",
    "virtual absorber (on the observer)": "virtual_absorber",
}


def _number(cell: str) -> float:
    return float(cell.replace("−", "-").replace("N·m", "").strip())


def readme_rows() -> list[tuple[str, str, tuple[float, float, float, float]]]:
    """``(drive, scheme, (linear, small signal, encoder, noise N*m))`` of every table row."""
    lines = README.read_text().splitlines()
    start = lines.index(HEADER) + 2
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        drive, label, *cells = (c.strip() for c in line.strip("|").split("|"))
        named = re.search(r"`([a-z0-9_]+)`", label)
        scheme = named.group(1) if named else next(v for k, v in LABELS.items() if label.startswith(k))
        lin, small, enc, noise = (_number(c) for c in cells)
        rows.append((DRIVES[drive], scheme, (lin, small, enc, noise)))
    return rows


ROWS = readme_rows()


def test_the_table_has_every_row() -> None:
    assert len(ROWS) == 11 and {d for d, _, _ in ROWS} == {"branched", "unbranched_curved_tooth"}


@pytest.mark.slow
@pytest.mark.parametrize(("drive", "scheme", "shown"), ROWS, ids=[f"{d}-{s}" for d, s, _ in ROWS])
def test_each_row_is_what_the_command_prints(drive: str, scheme: str, shown: tuple[float, ...]) -> None:
    out = damping_limit_json(drive, scheme)
    got = (
        out["linear_limit_s_per_m"],
        out["nonlinear_limit_s_per_m"],
        out["nonlinear_limit_with_encoder_s_per_m"],
        out["noise_torque_rms_nm"],
    )
    for name, want, value, half_digit in zip(
        ("linear", "small signal", "encoder", "noise"), shown, got, (5e-4, 5e-4, NUMERICS_SPREAD_S_M, 0.5), strict=True
    ):
        assert abs(value - want) <= half_digit + 1e-9, f"{drive} {scheme} {name}: README {want}, command {value}"
