"""The README as the front page: its length, its picture and the command that draws it, no link out of the
repository, and the benchmark table's form (``tools/check_docs.py --benchmarks``)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

from tests._support.plots import assert_drawn_png
from tests._support.runs import shared_run
from tests._support.tools import load_tool

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
PICTURE = ROOT / "docs" / "fig6_9_active_passive.png"


def _check_docs() -> ModuleType:
    return load_tool("check_docs")


def test_the_readme_is_short_and_shows_its_picture() -> None:
    text = README.read_text()
    assert len(text.splitlines()) <= 350
    assert f"]({PICTURE.relative_to(ROOT)})" in text
    assert_drawn_png(PICTURE, min_width_px=600, min_height_px=600)


def test_the_docs_link_nothing_outside_the_repository() -> None:
    """A clone is self-contained: no path out of it (``../``), and every local link or image exists."""
    for doc in [README, *(ROOT / "docs").glob("*.md"), *(ROOT / "src").glob("*/README.md")]:
        text = doc.read_text()
        assert "../shared" not in text and "DESIGN.md" not in text, doc
        for target in re.findall(r"\]\(([^)#\s]+)", text):
            if re.match(r"[a-z]+://", target):
                continue
            assert not target.startswith(("/", "..")), f"{doc}: link {target}"
            assert (doc.parent / target).exists(), f"{doc}: link {target} does not exist"


def test_the_benchmark_table_holds_its_form() -> None:
    res = subprocess.run(
        [sys.executable, "tools/check_docs.py", "--benchmarks"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    assert "0 problems" in res.stdout


def test_the_benchmark_check_finds_what_is_wrong() -> None:
    """A row whose *met* contradicts its figure, a command that names no script, a missing floor, a date
    to come, and a benchmark without a row are each reported."""
    check = _check_docs()
    head = "| " + " | ".join(check.BENCHMARK_COLUMNS) + " |\n|" + " --- |" * len(check.BENCHMARK_COLUMNS) + "\n"
    good = "| a | `python benchmarks/a.py` | 12.0 µs | naive 30 µs | ≤ 30 µs | yes | 2026-12-01 |\n"
    table = lambda *rows: f"intro\n{check.BENCHMARKS_MARKER}\n{head}{''.join(rows)}\nafter\n"  # noqa: E731
    assert check.benchmark_problems(table(good), "2026-12-22", {"a.py"}) == []
    problems = check.benchmark_problems(
        table(
            good.replace("| yes |", "| no |"),
            "| b | `python benchmarks/none.py` | x3.1 | — | ≥ 3 x | yes | 2026-12-01 |\n",
            good.replace("2026-12-01", "2027-01-01"),
            "| c | `python benchmarks/a.py` | 99.1 % | skeleton 99.9 % | ≥ 99.9 % | yes | 2026-12-01 |\n",
        ),
        "2026-12-22",
        {"a.py", "c.py"},
    )
    text = "\n".join(problems)
    assert "row 1 (a): met 'no', but 12 ≤ 30 µs is True" in text
    assert "row 2 (b): command '`python benchmarks/none.py`' names no script" in text
    assert "row 2 (b): no floor" in text
    assert "row 3 (a): date '2027-01-01'" in text
    assert "row 4 (c): met 'yes', but 99.1 ≥ 99.9 % is False" in text
    assert "benchmarks/c.py has no row" in text


@pytest.mark.ros
@pytest.mark.slow
def test_the_picture_command_draws_the_main_job(tmp_path: Path, ros_env: dict[str, str]) -> None:
    """``tools/make_picture.sh`` (``make picture``) runs the main job and draws it; the bytes are not pinned.
    The run is the one ``test_scenarios`` checks (the same command line, asserted here), drawn from its bag."""
    script = (ROOT / "tools" / "make_picture.sh").read_text()
    assert '"$TRACTION" run fig6_9_active_passive --single-process --out "$BAG"' in script
    bag, _ = shared_run("fig6_9_active_passive", "--single-process")
    res = subprocess.run(
        ["bash", "tools/make_picture.sh", str(tmp_path), str(bag)],
        cwd=ROOT,
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-3000:]
    assert_drawn_png(tmp_path / "fig6_9_active_passive.png", min_width_px=600, min_height_px=600)


def test_the_readme_states_the_domain_limit_in_the_words_of_the_error() -> None:
    """``traction run`` refuses ROS_DOMAIN_ID above 101; the README says so, and why, in the same words."""
    from traction_bringup.processes import DOMAIN_ID_RULE, ros_isolation_env
    from traction_contract.errors import ParameterError

    text = " ".join((ROOT / "README.md").read_text().split())
    assert DOMAIN_ID_RULE in text
    with pytest.raises(ParameterError) as err:
        ros_isolation_env(102)
    assert str(err.value) == f"{DOMAIN_ID_RULE}, got 102"
