"""Check the campaign figures a README states against the command that prints them (issue 20, item 7).

``src/traction_bringup/README.md`` states the Tab. 8.1 campaign (``traction campaign --events 300``, seed 0,
curved-tooth drive) as a table. This script runs that campaign (or reads a finished one's ``table.json``),
reads the README's table and compares every figure of ours (the seed's, in parentheses, are left alone) at
the precision the table prints. The campaign takes minutes, so this stays outside CI: run it before stating
campaign figures. The controller README's damping-limit table is checked in the test suite
(``tests/controller/test_readme_tables.py``).

Usage: ``python tools/check_docs.py [--table DIR/table.json]``. Exit 0 when every figure holds, 1 listing each
that does not (README value, command value).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "src" / "traction_bringup" / "README.md"
MARKER = "Result (`traction campaign --events 300`, seed 0, curved-tooth drive"
#: a cell that starts with this states no figure: the campaign has none (no vibration, so no amplitude)
NONE = "—"
#: the table's columns, in order: the campaign's schemes
COLUMNS = ("standard", "standard_passive", "modal_state_passive", "virtual_absorber_passive", "virtual_filters_passive")
#: a row's label -> (the table.json key, the digits the README prints)
ROWS = {
    "amplitude expected value": ("amplitude_expected", 2),
    "amplitude maximum": ("amplitude_maximum", 2),
    "amplitude maximum occurrence": ("amplitude_maximum_occurrence", 2),
    "gradient expected value, s/m": ("gradient_expected_s_m", 3),
    "damping up to, s/m": ("damping_limit_s_m", 3),
    "vibration occurrence": ("vibration_occurrence_pct", 1),
}


def readme_table(text: str) -> dict[str, dict[str, float | None]]:
    """``{row label: {scheme: our figure}}`` of the README's campaign table."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(MARKER))
    head = next(i for i in range(start, len(lines)) if lines[i].startswith("| |"))
    out: dict[str, dict[str, float | None]] = {}
    for line in lines[head + 2 :]:
        if not line.startswith("|"):
            break
        label, *cells = (c.strip() for c in line.strip("|").split("|"))
        if label not in ROWS:
            raise SystemExit(f"{README}: unknown campaign row {label!r}; known: {', '.join(ROWS)}")
        figures: dict[str, float | None] = {}
        for scheme, cell in zip(COLUMNS, cells, strict=True):
            if cell.startswith(NONE):  # no event of the kind the row counts (no vibration: no amplitude)
                figures[scheme] = None
                continue
            ours = re.match(r"\s*([−-]?[0-9.]+)", cell)
            if ours is None:
                raise SystemExit(f"{README}: row {label!r}, column {scheme}: no figure in {cell!r}")
            figures[scheme] = float(ours.group(1).replace("−", "-"))
        out[label] = figures
    return out


def run_campaign(directory: Path) -> dict[str, Any]:
    """``traction campaign --events 300 --seed 0 --json`` (every scheme), its table."""
    exe = str(Path(sys.executable).parent / "traction")
    res = subprocess.run(
        [exe, "campaign", "--events", "300", "--seed", "0", "--out", str(directory), "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    if res.returncode != 0:
        raise SystemExit(f"traction campaign failed ({res.returncode}):\n{res.stderr[-3000:]}")
    return dict(json.loads(res.stdout.splitlines()[-1]))


def compare(shown: dict[str, dict[str, float | None]], table: dict[str, Any]) -> list[str]:
    """Every figure that does not round to what the README shows."""
    wrong = []
    for label, figures in shown.items():
        key, digits = ROWS[label]
        for scheme, want in figures.items():
            got = table[scheme][key]
            if want is None or got is None:
                if want is not got:
                    wrong.append(f"{label}, {scheme}: README {want}, command {got}")
            elif abs(round(float(got), digits) - want) > 0.5 * 10**-digits + 1e-12:
                wrong.append(f"{label}, {scheme}: README {want}, command {got}")
    return wrong


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--table", type=Path, default=None, help="a finished campaign's table.json (else it is run)")
    args = ap.parse_args()
    shown = readme_table(README.read_text())
    if args.table is not None:
        table = json.loads(args.table.read_text())
    else:
        with tempfile.TemporaryDirectory() as tmp:
            table = run_campaign(Path(tmp))
    wrong = compare(shown, table)
    n = sum(len(v) for v in shown.values())
    if wrong:
        print(f"{len(wrong)} of {n} campaign figures in {README.relative_to(ROOT)} do not hold:")
        for line in wrong:
            print(f"  {line}")
        return 1
    print(f"all {n} campaign figures in {README.relative_to(ROOT)} hold")
    return 0


if __name__ == "__main__":
    sys.exit(main())
