"""Each package's ``package.xml`` declares what its modules import, and the imports between packages run one way.

Imports are read with ``ast`` from every module of ``src/<pkg>/<pkg>/``; third-party modules map to their
rosdep keys (pip-only ones as ``python3-<name>-pip``), ROS packages to themselves. A missing dependency
fails naming the package, the import and the key to add.
"""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = sorted(p.name for p in (ROOT / "src").glob("traction_*") if (p / "package.xml").is_file())

#: Python module -> rosdep key (modules not listed are ROS packages of the same name)
ROSDEP = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "rich": "python3-rich",
    "distributed": "python3-distributed-pip",
    "mcap": "python3-mcap-pip",
    "fatpack": "python3-fatpack-pip",
    "rosbags": "python3-rosbags-pip",
    "control": "python3-control-pip",
    "foxglove": "python3-foxglove-sdk-pip",
}


def _imports(pkg: str) -> set[str]:
    out: set[str] = set()
    for f in (ROOT / "src" / pkg / pkg).rglob("*.py"):
        for n in ast.walk(ast.parse(f.read_text())):
            if isinstance(n, ast.Import):
                out.update(a.name.split(".")[0] for a in n.names)
            elif isinstance(n, ast.ImportFrom) and n.module and n.level == 0:
                out.add(n.module.split(".")[0])
    return {m for m in out if m not in sys.stdlib_module_names and m not in ("__future__", pkg)}


def _depends(pkg: str) -> set[str]:
    tree = ET.parse(ROOT / "src" / pkg / "package.xml")
    tags = ("depend", "exec_depend", "build_export_depend")
    return {e.text.strip() for tag in tags for e in tree.getroot().iter(tag) if e.text}


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_xml_declares_every_import(pkg: str) -> None:
    declared = _depends(pkg)
    missing = {m: ROSDEP.get(m, m) for m in _imports(pkg) if ROSDEP.get(m, m) not in declared}
    assert not missing, f"src/{pkg}/package.xml lacks <exec_depend> for {missing} (import: rosdep key)"


def test_the_check_sees_imports() -> None:
    assert "numpy" in _imports("traction_plant") and "traction_plant" not in _imports("traction_plant")
    assert "rclpy" in _imports("traction_runtime") and "rclpy" in _depends("traction_runtime")


#: what each package may import of the others: contract, then runtime, then the node packages (the physics
#: of the plant below the estimator, below the controller; the monitor reads any of them), then bringup
LAYERS = {
    "traction_contract": set(),
    "traction_runtime": {"traction_contract"},
    "traction_plant": {"traction_contract", "traction_runtime"},
    "traction_estimator": {"traction_contract", "traction_runtime", "traction_plant"},
    "traction_controller": {"traction_contract", "traction_runtime", "traction_plant", "traction_estimator"},
    "traction_monitor": {
        "traction_contract",
        "traction_runtime",
        "traction_plant",
        "traction_estimator",
        "traction_controller",
    },
    "traction_bringup": set(PACKAGES) - {"traction_bringup"},
}


def _module_imports(path: Path) -> set[str]:
    """The absolute module names ``path`` imports (``from a.b import c`` gives ``a.b``)."""
    out: set[str] = set()
    for n in ast.walk(ast.parse(path.read_text())):
        if isinstance(n, ast.Import):
            out.update(a.name for a in n.names)
        elif isinstance(n, ast.ImportFrom) and n.module and n.level == 0:
            out.add(n.module)
    return out


#: the plant's physics, which the estimator, controller and monitor may use: drive-train models and their
#: parameter files, the adhesion curves, the actuator / sensor / train components, the simulator
PLANT_PHYSICS = {
    "traction_plant",
    "traction_plant.adhesion",
    "traction_plant.components",
    "traction_plant.drivetrain",
    "traction_plant.params_io",
    "traction_plant.simulation",
}


def test_the_layers_cover_every_package() -> None:
    assert set(LAYERS) == set(PACKAGES)


@pytest.mark.parametrize("pkg", PACKAGES)
def test_imports_between_packages_run_one_way(pkg: str) -> None:
    """contract -> runtime -> {plant -> estimator -> controller, monitor} -> bringup: nothing imports upwards."""
    upward = {
        f"{f.relative_to(ROOT)}: {m}"
        for f in (ROOT / "src" / pkg / pkg).rglob("*.py")
        for m in _module_imports(f)
        if (top := m.split(".")[0]).startswith("traction_") and top not in (*LAYERS[pkg], pkg, "traction_msgs")
    }
    assert not upward, f"{pkg} imports against the layering: {sorted(upward)}"


def test_node_packages_take_only_physics_from_the_plant() -> None:
    """The estimator, controller and monitor are nodes through traction_runtime; of the plant they use the
    drive-train models and parameters, never its node or drive session."""
    found = {
        f"{f.relative_to(ROOT)}: {m}"
        for pkg in ("traction_estimator", "traction_controller", "traction_monitor")
        for f in (ROOT / "src" / pkg / pkg).rglob("*.py")
        for m in _module_imports(f)
        if m.split(".")[0] == "traction_plant" and m not in PLANT_PHYSICS
    }
    assert not found, f"node machinery taken from the plant: {sorted(found)}"


def test_the_cores_import_no_ros() -> None:
    """The numerical cores, and the ROS-free part of the runtime they use, load without rclpy."""
    import subprocess

    code = (
        "import sys, traction_plant.simulation, traction_plant.vehicle, traction_estimator.core, "
        "traction_controller.core, traction_controller.schemes, traction_monitor.analysis, "
        "traction_monitor.fatigue, traction_runtime.validation, "
        "traction_runtime.findings, traction_runtime.authority, traction_contract.errors; "
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'traction_msgs')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip() == "[]", out.stdout
