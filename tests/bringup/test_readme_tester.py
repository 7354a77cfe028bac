"""The README's tester's session runs as written: record, inspect, replay into a fresh monitor and a fresh
controller, identify, report, recover a cut bag; every command exits 0, the replayed monitor finds the run's
events again and the controller answers every step."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[2]


def _block() -> str:
    text = (ROOT / "README.md").read_text()
    match = re.search(r"<!-- tester-session -->\n```sh\n(.*?)```", text, re.S)
    assert match, "README.md lost its tester-session block"
    return match.group(1)


def test_the_readme_tester_session_runs_as_written(tmp_path: Path, ros_env: dict[str, str]) -> None:
    script = "set -e\n" + _block()
    env = {**ros_env, "BAGS": str(tmp_path)}
    res = subprocess.run(
        ["bash", "-c", script], cwd=ROOT, env=env, capture_output=True, text=True, timeout=900, check=False
    )
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    summary = json.loads((tmp_path / "tester.summary.json").read_text())
    assert summary["status"] == "ok" and summary["messages_lost"] == {}
    assert "omega2" in res.stdout and (tmp_path / "tester-report" / "report.md").is_file()
    # the fresh monitor driven by the replay printed its summary (the JSON line after the interrupt)
    monitor = [json.loads(x) for x in res.stdout.splitlines() if x.startswith('{"samples"')]
    assert monitor and monitor[-1]["samples"] == summary["simulated_s"] * 1000 + 1
    # the fresh controller answered every feedback step of the fast replay (paced by its reply)
    paced = [json.loads(x) for x in res.stdout.splitlines() if x.startswith('{"replayed"') and "answered_by" in x]
    assert paced, res.stdout[-3000:]
    answers = paced[-1]["answered_by_controller"]["/drive/torque_command"]
    assert answers["answered"] == 2001 and answers["unanswered_count"] == 0, answers
    # the cut bag: readable up to the damage, the loss in bytes and, for a cut chunk, its time span
    assert "recovered: readable up to byte " in res.stdout and " bytes after it lost" in res.stdout
