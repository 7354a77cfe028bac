"""Each package's ``package.xml`` declares what its modules import (issue 16, item 11).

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
    assert {"rclpy", "numpy"} <= _imports("traction_plant") and "traction_plant" not in _imports("traction_plant")
    assert "rclpy" in _depends("traction_plant")
