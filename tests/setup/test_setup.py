"""The two-command set-up: idempotent, clear errors, and a colcon workspace build."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

VENV = Path(sys.prefix)


def _run(cmd: list[str], cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=600, check=False)


def test_second_setup_run_finds_everything_current(repo_root: Path) -> None:
    res = _run(["bash", "tools/bootstrap.sh"], repo_root)
    assert res.returncode == 0, res.stderr
    assert "environment is current" in res.stdout
    for work in ("installing", "building", "creating", "rewriting"):
        assert work not in res.stdout, res.stdout


def test_missing_python_311_is_a_clear_error(tmp_path: Path, repo_root: Path) -> None:
    shutil.copytree(repo_root / "tools", tmp_path / "tools")
    shutil.copy(repo_root / "requirements.lock", tmp_path)
    env = dict(os.environ, PYTHON=str(tmp_path / "no-such-python3.11"))
    res = _run(["bash", "tools/bootstrap.sh"], tmp_path, env)
    assert res.returncode == 1
    assert "Python 3.11 is required" in res.stderr
    assert "PYTHON=/path/to/python3.11" in res.stderr
    assert not (tmp_path / ".venv").exists()


def test_interrupted_venv_is_recreated_not_trusted(tmp_path: Path, repo_root: Path) -> None:
    """A .venv left without its completion stamp (interrupted set-up) is rebuilt."""
    shutil.copytree(repo_root / "tools", tmp_path / "tools")
    (tmp_path / "requirements.lock").write_text("# nothing pinned\n")
    (tmp_path / "msgs").mkdir()
    (tmp_path / ".venv" / "bin").mkdir(parents=True)
    (tmp_path / ".venv" / "bin" / "python").write_text("#!/bin/sh\nexit 1\n")
    env = dict(os.environ, PYTHON=sys.executable)
    res = _run(["bash", "tools/bootstrap.sh"], tmp_path, env)
    assert "recreating it" in res.stdout
    assert (tmp_path / ".venv" / ".stamps" / "venv").is_file()
    assert (tmp_path / ".venv" / ".stamps" / "deps").is_file()


def test_broken_msg_file_fails_with_the_file_named(tmp_path: Path, repo_root: Path) -> None:
    src = tmp_path / "msgs"
    shutil.copytree(repo_root / "msgs", src)
    (src / "msg" / "Broken.msg").write_text("float64 Bad-Name  # not a valid field name\n")
    cmake = (src / "CMakeLists.txt").read_text()
    (src / "CMakeLists.txt").write_text(cmake.replace('"msg/Histogram.msg"', '"msg/Histogram.msg"\n  "msg/Broken.msg"'))
    res = _run(
        [
            "bash",
            str(repo_root / "tools/build_msgs.sh"),
            str(src),
            str(tmp_path / "build"),
            str(VENV),
        ],
        tmp_path,
    )
    assert res.returncode == 1
    assert "configuring" in res.stderr and "failed" in res.stderr
    assert "Broken.msg" in res.stderr
    assert str(tmp_path / "build" / "build.log") in res.stderr
    # the installed interface package is untouched
    check = _run(
        [
            sys.executable,
            "-c",
            "import traction_msgs.msg as m; m.DriveFeedback(); assert not hasattr(m, 'Broken')",
        ],
        tmp_path,
    )
    assert check.returncode == 0, check.stderr


@pytest.mark.slow
def test_colcon_builds_the_repository_as_a_workspace(tmp_path: Path, repo_root: Path) -> None:
    """How an integration team consumes the project: colcon build, then source the overlay."""
    ws = tmp_path / "ws"
    (ws / "src").mkdir(parents=True)
    shutil.copytree(repo_root / "msgs", ws / "src" / "msgs")
    for pkg in sorted((repo_root / "src").glob("traction_*")):
        shutil.copytree(pkg, ws / "src" / pkg.name, ignore=shutil.ignore_patterns("*.egg-info", "__pycache__"))
    bindir = VENV / "bin"
    env: dict[str, str] = {
        "HOME": os.environ.get("HOME", str(tmp_path)),
        "PATH": f"{bindir}:/usr/bin:/bin",
        "AMENT_PREFIX_PATH": str(VENV),
        "CMAKE_PREFIX_PATH": str(VENV),
    }
    res = _run(
        [
            str(bindir / "colcon"),
            "build",
            "--cmake-args",
            f"-DPython3_EXECUTABLE={bindir / 'python'}",
            "-DBUILD_TESTING=OFF",
        ],
        ws,
        env,
    )
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    for name in [
        "traction_msgs",
        "traction_contract",
        "traction_plant",
        "traction_estimator",
        "traction_controller",
        "traction_monitor",
        "traction_bringup",
    ]:
        assert (ws / "install" / name / "share" / name / "package.xml").is_file(), name
    assert (ws / "install" / "traction_bringup" / "bin" / "traction").is_file()
    probe = (
        "import traction_msgs.msg as m, traction_plant, traction_bringup.cli as c; "
        "print(m.__file__); print(traction_plant.__file__); c.main(['interfaces'])"
    )
    res = _run(["sh", "-c", f". install/setup.sh && python -c {probe!r}"], ws, env)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[0].startswith(str(ws / "install" / "traction_msgs"))
    assert lines[1].startswith(str(ws / "install" / "traction_plant"))
    assert "traction_msgs/msg/DriveFeedback" in lines
