"""Every command's ``--out``: a path it cannot write gets one line and exit 2, before any work, and nothing is
created on a failure (a report of a bag that does not exist leaves no folder behind)."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import pytest

from traction_bringup.cli import main
from traction_monitor.bag import BagWriter
from traction_runtime.timebase import split_ns


def _traction(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


def _one_error_line(err: str, command: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"traction {command}: error: "), err
    return lines[0]


def _state_bag(path: Path) -> Path:
    """A 0.3 s bag of plant/state, enough for a report."""
    from rclpy.serialization import serialize_message
    from traction_msgs.msg import DriveTrainState

    with BagWriter(path) as bag:
        bag.add_topic("/plant/state", "traction_msgs/msg/DriveTrainState")
        for k in range(300):
            s = DriveTrainState(step=k)
            s.header.stamp.sec, s.header.stamp.nanosec = split_ns(k * 1_000_000)
            s.inertia_speeds_rad_s = [40.0] * 10
            bag.write("/plant/state", serialize_message(s), k * 1_000_000)
    return path


def test_report_of_a_missing_bag_creates_no_folder(tmp_path: Path) -> None:
    out = tmp_path / "r"
    code, _, err = _traction("report", str(tmp_path / "absent.mcap"), "--out", str(out))
    assert code == 2
    assert "absent.mcap" in _one_error_line(err, "report")
    assert not out.exists()


def test_report_into_a_file_or_an_impossible_folder_is_refused(tmp_path: Path) -> None:
    bag = _state_bag(tmp_path / "run.mcap")
    code, _, err = _traction("report", str(bag), "--out", str(bag))
    assert code == 2 and f"--out {bag} is a file, not a directory" in _one_error_line(err, "report")
    code, _, err = _traction("report", str(bag), "--out", "/proc/x")
    assert code == 2 and "cannot make the report directory /proc/x" in _one_error_line(err, "report")
    assert not Path("/proc/x").exists()
    code, out, _ = _traction("report", str(bag), "--out", str(tmp_path / "r"))  # and a good one works
    assert code == 0 and (tmp_path / "r" / "report.md").is_file(), out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (("run", "fig3_5_slip_levels", "--single-process", "--out", "{tmp}"), "--out {tmp} is a directory, not a file"),
        (
            ("run", "fig3_5_slip_levels", "--out", "/proc/x/run.mcap"),
            "--out /proc/x/run.mcap: cannot make the directory",
        ),
        (("record", "--out", "{tmp}"), "--out {tmp} is a directory, not a file"),
        (("record", "--out", "/proc/x/rec.mcap"), "--out /proc/x/rec.mcap: cannot make the directory /proc/x"),
        (("campaign", "--events", "1", "--out", "{file}"), "--out {file} is a file, not a directory"),
    ],
)
def test_a_bad_out_is_one_line_before_anything_starts(tmp_path: Path, argv: tuple[str, ...], message: str) -> None:
    file = tmp_path / "f.txt"
    file.write_text("x")
    fill = {"tmp": str(tmp_path), "file": str(file)}
    code, _, err = _traction(*(a.format(**fill) for a in argv))
    assert code == 2
    assert message.format(**fill) in _one_error_line(err, argv[0])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]  # nothing made


def test_run_of_an_unknown_scenario_makes_no_bag_folder(tmp_path: Path) -> None:
    out = tmp_path / "new" / "x.mcap"
    code, _, err = _traction("run", "fig9_9_teleport", "--out", str(out))
    assert code == 2 and "no scenario 'fig9_9_teleport'" in _one_error_line(err, "run")
    assert not (tmp_path / "new").exists()
