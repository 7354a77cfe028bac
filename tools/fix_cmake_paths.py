"""Rewrite the build machine's include paths in the ROS wheels' CMake exports.

The ROS 2 Jazzy wheels on PyPI were built in a manylinux container whose
CPython lives in ``/opt/python/cp311-cp311``. Their exported CMake targets
(``share/**/*.cmake``) still name that interpreter's include directory and
numpy's, so configuring any rosidl package against the venv fails. This
script points them at this interpreter's include directory and at
``numpy.get_include()``. It is idempotent.

Usage: ``python tools/fix_cmake_paths.py VENV``
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

import numpy

BUILD_PREFIX = "/opt/python/cp311-cp311"


def main(venv: Path) -> int:
    python_inc = sysconfig.get_paths()["include"]
    numpy_inc = numpy.get_include()
    replacements = {
        f"{BUILD_PREFIX}/lib/python3.11/site-packages/numpy/_core/include": numpy_inc,
        f"{BUILD_PREFIX}/include/python3.11": python_inc,
    }
    changed = 0
    for path in (venv / "share").rglob("*.cmake"):
        text = path.read_text(encoding="utf-8")
        if BUILD_PREFIX not in text:
            continue
        for old, new in replacements.items():
            text = text.replace(old, new)
        path.write_text(text, encoding="utf-8")
        changed += 1
    print(f"[setup] rewrote include paths in {changed} CMake files", file=sys.stderr)
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit("usage: fix_cmake_paths.py VENV")
    raise SystemExit(main(Path(sys.argv[1])))
