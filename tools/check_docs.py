"""Check the figures the READMEs state: the campaign table against its command, the benchmark table's form.

``src/traction_bringup/README.md`` states the Tab. 8.1 campaign (``traction campaign --events 300``, seed 0,
curved-tooth drive) as a table. This script runs that campaign (or reads a finished one's ``table.json``),
reads the README's table and compares every figure of ours (the seed's, in parentheses, are left alone) at
the precision the table prints. The campaign takes minutes, so this stays outside CI: run it before stating
campaign figures. The controller README's damping-limit table is checked in the test suite
(``tests/controller/test_readme_tables.py``).

The root ``README.md`` states today's benchmark figures as one table (``<!-- benchmarks -->``). Its figures
come from benchmarks that take minutes and depend on the day's machine, so ``--benchmarks`` checks what
can be checked at once, and the test suite runs it (``tests/setup/test_docs.py``): every script of
``benchmarks/`` (not a ``_helper``) has a row, every row's command names a script that exists, every row
states a floor measured in the same run and an ISO date no later than today, and *met* is what its
figure and target say (the first number of each, compared as the target's ``>=`` / ``<=`` asks, in the
target's unit; a row with no target, ``—``, has no *met* either).

Usage: ``python tools/check_docs.py [--table DIR/table.json]`` (the campaign), ``python tools/check_docs.py
--benchmarks`` (the benchmark table). Exit 0 when every figure holds, 1 listing each that does not.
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
ROOT_README = ROOT / "README.md"
BENCHMARKS_MARKER = "<!-- benchmarks -->"
BENCHMARK_COLUMNS = ("benchmark", "command", "figure", "floor, same run", "target", "met", "date")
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


def benchmark_rows(text: str) -> list[dict[str, str]]:
    """The rows of the benchmark table after :data:`BENCHMARKS_MARKER`, each ``{column: cell}``."""
    lines = text.splitlines()
    if BENCHMARKS_MARKER not in lines:
        raise SystemExit(f"{ROOT_README.name}: no {BENCHMARKS_MARKER} table")
    start = lines.index(BENCHMARKS_MARKER) + 1
    head = tuple(c.strip() for c in lines[start].strip().strip("|").split("|"))
    if head != BENCHMARK_COLUMNS:
        raise SystemExit(f"{ROOT_README.name}: benchmark table columns {head}, expected {BENCHMARK_COLUMNS}")
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        rows.append(dict(zip(BENCHMARK_COLUMNS, cells, strict=True)))
    return rows


_NUMBER = r"([−-]?[0-9]+(?:\.[0-9]+)?)"


def _number_in(cell: str, unit: str) -> float | None:
    """The first number of ``cell`` followed by ``unit`` (or the first number at all, with no unit)."""
    pattern = _NUMBER + (r"\s*" + re.escape(unit) if unit else "")
    m = re.search(pattern, cell.replace("\u2009", " "))
    return None if m is None else float(m.group(1).replace("−", "-"))


def benchmark_problems(text: str, today: str, scripts: set[str]) -> list[str]:
    """What is wrong with the README's benchmark table (empty when nothing): ``scripts`` are the benchmark
    scripts that must each have a row, ``today`` the ISO date no row may be later than."""
    problems = []
    rows = benchmark_rows(text)
    named: set[str] = set()
    for i, row in enumerate(rows, 1):
        where = f"row {i} ({row['benchmark']})"
        script = re.search(r"benchmarks/([a-z_]+\.py)", row["command"])
        if script is None or script.group(1) not in scripts:
            problems.append(f"{where}: command {row['command']!r} names no script of benchmarks/")
        else:
            named.add(script.group(1))
        if not row["floor, same run"] or row["floor, same run"] in ("-", "—"):
            problems.append(f"{where}: no floor measured in the same run")
        if not re.fullmatch(r"20[0-9]{2}-[01][0-9]-[0-3][0-9]", row["date"]) or row["date"] > today:
            problems.append(f"{where}: date {row['date']!r} is not an ISO date up to {today}")
        if row["target"] in ("—", "-"):  # a figure with no target: nothing to meet
            if row["met"] not in ("—", "-"):
                problems.append(f"{where}: met {row['met']!r} without a target")
            continue
        target = re.match(r"\s*(≥|≤|>=|<=)\s*" + _NUMBER + r"\s*(\S*)", row["target"])
        if target is None:
            problems.append(f"{where}: target {row['target']!r} is not '>= N unit' or '<= N unit'")
            continue
        op, bound, unit = target.group(1), float(target.group(2).replace("−", "-")), target.group(3)
        figure = _number_in(row["figure"], unit)
        if figure is None:
            problems.append(f"{where}: no figure in {unit or 'the target unit'} in {row['figure']!r}")
            continue
        holds = figure >= bound if op in ("≥", ">=") else figure <= bound
        if row["met"] not in ("yes", "no"):
            problems.append(f"{where}: met {row['met']!r} is neither yes nor no")
        elif (row["met"] == "yes") != holds:
            problems.append(f"{where}: met {row['met']!r}, but {figure:g} {op} {bound:g} {unit} is {holds}")
    for missing in sorted(scripts - named):
        problems.append(f"benchmarks/{missing} has no row")
    return problems


def check_benchmarks() -> int:
    """``--benchmarks``: print the benchmark table's problems; 0 when none."""
    import datetime

    scripts = {p.name for p in (ROOT / "benchmarks").glob("[a-z]*.py")}
    problems = benchmark_problems(ROOT_README.read_text(), datetime.date.today().isoformat(), scripts)
    for line in problems:
        print(f"  {line}")
    n = len(benchmark_rows(ROOT_README.read_text()))
    print(f"{len(problems)} problems in the {n} rows of the benchmark table in {ROOT_README.name}")
    return 1 if problems else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--table", type=Path, default=None, help="a finished campaign's table.json (else it is run)")
    ap.add_argument("--benchmarks", action="store_true", help="check the root README's benchmark table instead")
    args = ap.parse_args()
    if args.benchmarks:
        return check_benchmarks()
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
