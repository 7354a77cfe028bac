"""Shared pytest fixtures.

Isolation (docs/design.md, *Conventions*): this test process, and every node
process it starts, uses its own ``ROS_DOMAIN_ID`` and localhost-only
discovery, set here before anything imports rclpy.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest


def _domain_id() -> int:
    """This test process's own DDS domain: ``$TRACTION_TEST_DOMAIN_ID``, else one derived from the pytest run
    (the parent of the pytest-xdist workers) and the worker's number, so that the workers of one run never
    share a domain (up to four workers) and two runs on one machine rarely do. A localhost graph's domain
    is at most 101 (:func:`traction_bringup.processes.ros_isolation_env`)."""
    if given := os.environ.get("TRACTION_TEST_DOMAIN_ID"):
        return int(given)
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    if worker.startswith("gw"):
        return 1 + (os.getppid() % 25) * 4 + int(worker[2:]) % 4
    return 1 + (os.getpid() % 25) * 4


os.environ["ROS_DOMAIN_ID"] = str(_domain_id())
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# one BLAS thread per test process and per node process it starts (make test sets the same): the parallel
# workers and their node processes already fill the cores, and OpenBLAS's spinning threads would fight them
for _blas in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_blas, "1")
os.environ.pop("ROS_LOCALHOST_ONLY", None)
# the design-model cache (traction_controller.tuning.design_model_for) of this session only: the suite never
# reads what an earlier checkout wrote, and every node process it starts shares the session's entries
if "TRACTION_CACHE_DIR" not in os.environ:
    os.environ["TRACTION_CACHE_DIR"] = tempfile.mkdtemp(prefix="traction-test-cache-")
    atexit.register(shutil.rmtree, os.environ["TRACTION_CACHE_DIR"], True)

# results several tests read (tests/_support/shared.py): one directory per pytest run, made by the process
# that starts the workers (they inherit it) and removed at its exit
if "TRACTION_TEST_SHARED_DIR" not in os.environ:
    os.environ["TRACTION_TEST_SHARED_DIR"] = tempfile.mkdtemp(prefix="traction-test-shared-")
    atexit.register(shutil.rmtree, os.environ["TRACTION_TEST_SHARED_DIR"], True)

REPO_ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The repository root."""
    return REPO_ROOT


@pytest.fixture
def ros_env() -> dict[str, str]:
    """Environment for node subprocesses: this process's isolated domain, repo on the path."""
    from traction_bringup.processes import ros_isolation_env

    env = ros_isolation_env()
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO_ROOT), env.get("PYTHONPATH")]))
    return env


@pytest.fixture
def ros_node() -> Iterator[Any]:
    """An rclpy node on a private context, shut down after the test."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("pytest_probe", context=ctx)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Modules holding a ``slow`` test first, each module's tests in their own order: ``make test`` hands whole
    modules to its workers (``--dist loadscope``), so the long ones start at once and the short ones fill in
    around them, instead of a long module starting last and leaving the other workers idle."""
    slow_modules = {item.nodeid.split("::")[0] for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: 0 if item.nodeid.split("::")[0] in slow_modules else 1)


def pytest_ignore_collect(collection_path: Path, config: pytest.Config) -> bool | None:
    """The serial phase (``-m serial``) collects only the modules that hold a serial test (the word is in
    their text: ``pytest.mark.serial``), not all ~90: the marker expression would deselect the rest anyway."""
    if config.getoption("markexpr", "") != "serial" or collection_path.suffix != ".py":
        return None
    if not collection_path.name.startswith("test_"):
        return None
    return "serial" not in collection_path.read_text(encoding="utf-8")
