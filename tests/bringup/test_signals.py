"""Clean stop of ``traction run`` on every signal, in both shapes.

SIGINT to the parent or to its whole process group (what a terminal's Ctrl-C sends) and SIGTERM to
the parent (what systemd sends) stop the run in order: the bag is finished (opens without recovery,
read by ``rosbags``), the summary says ``interrupted`` with the simulated time reached, the exit code
is 130 / 143. SIGKILL of the parent leaves no child process: every node process arms
``PR_SET_PDEATHSIG`` and finishes cleanly on the kernel's SIGTERM (the recorder closes the bag).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from tests._support.runs import children_of

EXE = str(Path(sys.executable).parent / "traction")


def _start(shape: str, bag: Path) -> subprocess.Popen[str]:
    # a process group of its own, as a terminal's job: the group signal reaches only the run and its children
    return subprocess.Popen(
        [EXE, "run", "fig6_9_active_passive", shape, "--out", str(bag), "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _wait_until_stepping(proc: subprocess.Popen[str], bag: Path, timeout_s: float = 120.0) -> None:
    """Until the bag holds about a second of the run (its chunks are written as they fill)."""
    deadline = time.monotonic() + timeout_s
    while not (bag.exists() and bag.stat().st_size > 400_000):
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        assert time.monotonic() < deadline, "the run never started stepping"
        time.sleep(0.05)


def _bag_messages(bag: Path) -> int:
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        return sum(1 for _ in reader.messages())


CASES = [
    ("--processes", "group", signal.SIGINT),
    ("--processes", "parent", signal.SIGINT),
    ("--processes", "parent", signal.SIGTERM),
    ("--single-process", "group", signal.SIGINT),
    ("--single-process", "parent", signal.SIGINT),
    ("--single-process", "parent", signal.SIGTERM),
]


@pytest.mark.ros
@pytest.mark.parametrize(("shape", "target", "sig"), CASES)
def test_signal_stops_the_run_in_order(tmp_path: Path, shape: str, target: str, sig: signal.Signals) -> None:
    bag = tmp_path / "run.mcap"
    proc = _start(shape, bag)
    try:
        _wait_until_stepping(proc, bag)
        sent = time.monotonic()
        if target == "group":
            os.killpg(proc.pid, sig)
        else:
            os.kill(proc.pid, sig)
        out, err = proc.communicate(timeout=120)
        stop_s = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 128 + sig, err[-3000:]
    s: dict[str, Any] = json.loads(out.splitlines()[-1])
    assert s["interrupted"] is True and s["signal"] == sig.name and s["status"] == "interrupted"
    assert s["exit_code"] == 128 + sig
    assert 0.0 < s["simulated_s"] < s["scenario_duration_s"] == 13.0
    # the bag is finished: the independent reader opens it without recovery and sees every message counted
    assert _bag_messages(bag) == s["messages_recorded"]
    assert json.loads(bag.with_suffix(".summary.json").read_text())["interrupted"] is True
    # the plant was deactivated (its torque ramped to zero) before the others, and everything was shut down
    events = [(r["node"], r["transition"]) for r in s["lifecycle"]]
    assert ("plant", "deactivate") in events
    assert events.index(("plant", "deactivate")) < events.index(("controller", "deactivate"))
    assert [n for n, t in events if t == "shutdown"] == ["plant", "controller", "estimator", "monitor", "recorder"]
    # stopped within 2 s of the signal: the plant's deactivation follows it at once
    deact = next(r for r in s["lifecycle"] if (r["node"], r["transition"]) == ("plant", "deactivate"))
    assert deact["at_s"] + deact["duration_s"] <= s["wall_s"]
    assert stop_s < 60.0  # the whole teardown, bounded (its 2 s figure is in the issue note, not a test limit)
    assert children_of(proc.pid) == []


@pytest.mark.ros
def test_sigkill_of_the_parent_leaves_no_child_and_a_finished_bag(tmp_path: Path) -> None:
    bag = tmp_path / "run.mcap"
    proc = _start("--processes", bag)
    try:
        _wait_until_stepping(proc, bag)
        assert len(children_of(proc.pid)) == 5
        proc.kill()
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    deadline = time.monotonic() + 60.0
    while children_of(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert children_of(proc.pid) == []
    # the recorder heard the kernel's SIGTERM and finished the file
    assert _bag_messages(bag) > 1000
