"""``traction run`` from the tests: the command, its JSON summary (strict: no NaN), a topic's series read back
with rosbags."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

from tests._support.shared import once
from traction_runtime.supervision import PARENT_PID_ENV

EXE = str(Path(sys.executable).parent / "traction")


def children_of(pid: int) -> list[int]:
    """PIDs of the live processes started by the supervisor ``pid`` (their environment names it)."""
    needle = f"{PARENT_PID_ENV}={pid}".encode()
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            env = (entry / "environ").read_bytes()
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if needle in env.split(b"\0") and state != "Z":
            out.append(int(entry.name))
    return out


def host_of(run_pid: int, process: str) -> int | None:
    """The pid of ``traction run``'s host process ``process`` (its graph file's process name), if it runs."""
    for pid in children_of(run_pid):
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"traction_bringup.host" in cmdline and cmdline[-2].endswith(f"/{process}.json".encode()):
            return pid
    return None


def strict_json(text: str) -> Any:
    """``json.loads`` that refuses ``NaN`` / ``Infinity`` (not JSON; jq and browsers reject them)."""

    def refuse(constant: str) -> None:
        raise AssertionError(f"{constant} in the JSON output")

    return json.loads(text, parse_constant=refuse)


def run_json(*args: str, timeout_s: float = 600.0) -> dict[str, Any]:
    """``traction run ARGS --json`` in a subprocess; the summary (fails with the tail of stderr)."""
    res = subprocess.run([EXE, "run", *args, "--json"], capture_output=True, text=True, timeout=timeout_s, check=False)
    assert res.returncode == 0, res.stderr[-3000:]
    return dict(strict_json(res.stdout.splitlines()[-1]))


def shared_run(*args: str) -> tuple[Path, dict[str, Any]]:
    """``traction run ARGS --out BAG --json`` once per test run (:func:`tests._support.shared.once`): the bag,
    which its readers must not change, and the summary."""

    def make(directory: Path) -> None:
        summary = run_json(*args, "--out", str(directory / "run.mcap"))
        (directory / "summary.json").write_text(json.dumps(summary))

    directory = once("traction run " + " ".join(args), make)
    return directory / "run.mcap", dict(strict_json((directory / "summary.json").read_text()))


def bag_series(bag: Path, topic: str, fields: tuple[str, ...]) -> dict[str, list[float]]:
    """Fields of every message on ``topic``, read with rosbags (an independent reader)."""
    from rosbags.highlevel import AnyReader

    out: dict[str, list[float]] = {f: [] for f in fields}
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            for f in fields:
                out[f].append(float(getattr(msg, f)))
    return out
