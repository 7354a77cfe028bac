"""Write the shipped parameter files of the controller, monitor and recorder from their parameter tables.

``python tools/param_files.py`` (re)writes ``src/traction_controller/config/controller.yaml``,
``src/traction_monitor/config/monitor.yaml``, ``src/traction_monitor/config/recorder.yaml`` and
``src/traction_plant/config/vehicle.yaml``: keyed ``/**``
(they apply under any namespace), every parameter with its default and its description as a comment,
``[run time]`` on those settable while the node runs. ``--check`` exits 1 if a file is not current
(``tests/interop/test_parameter_files.py`` runs it). The plant's and estimator's files are written by hand.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]


def render(header: Iterable[str], table: Mapping[str, tuple[Any, str]], runtime: Iterable[str] = ()) -> str:
    """One ROS 2 parameter file: ``/**: ros__parameters:``, groups for dotted names, a comment per parameter."""
    runtime = set(runtime)
    lines = [*(f"# {h}" for h in header), "/**:", "  ros__parameters:"]
    groups_done: set[str] = set()

    def value(v: Any) -> str:
        return str(yaml.safe_dump(v, default_flow_style=True)).strip().removesuffix("...").strip()

    for name, (default, desc) in table.items():
        tag = " [run time]" if name in runtime else ""
        if "." not in name:
            lines += [f"    # {desc}{tag}", f"    {name}: {value(default)}"]
            continue
        group = name.split(".", 1)[0]
        if group in groups_done:
            continue
        groups_done.add(group)
        lines.append(f"    {group}:")
        for full, (d, text) in table.items():
            if full.startswith(f"{group}."):
                t = " [run time]" if full in runtime else ""
                lines += [f"      # {text}{t}", f"      {full.split('.', 1)[1]}: {value(d)}"]
    return "\n".join(lines) + "\n"


def files() -> dict[Path, str]:
    """The generated files and their contents."""
    from traction_controller.session import PARAMETERS as CONTROLLER
    from traction_controller.session import RUNTIME_PARAMETERS
    from traction_monitor.recorder_node import PARAMETERS as RECORDER
    from traction_monitor.session import PARAMETERS as MONITOR
    from traction_plant.vehicle_node import vehicle_parameter_table

    return {
        ROOT / "src/traction_controller/config/controller.yaml": render(
            [
                "Controller node parameters (python -m traction_controller.node --ros-args --params-file <this file>).",
                "Keyed /** so that it applies under any namespace (-r __ns:=/axle1). [run time]: settable while the",
                "node runs (ros2 param set, bumpless); the others are read-only. Written by tools/param_files.py.",
            ],
            CONTROLLER,
            RUNTIME_PARAMETERS,
        ),
        ROOT / "src/traction_monitor/config/monitor.yaml": render(
            [
                "Monitor node parameters (python -m traction_monitor.node --ros-args --params-file monitor.yaml).",
                "Keyed /** so that it applies under any namespace; read-only. Written by tools/param_files.py.",
            ],
            MONITOR,
        ),
        ROOT / "src/traction_plant/config/vehicle.yaml": render(
            [
                "Vehicle plant node parameters (python -m traction_plant.vehicle_node --ros-args --params-file <this",
                "file>): a locomotive's drives; drivetrain, train.n_axles and train.locomotive_mass_kg come from the",
                "vehicle file. Keyed /**; read-only. Written by tools/param_files.py.",
            ],
            vehicle_parameter_table(),
        ),
        ROOT / "src/traction_monitor/config/recorder.yaml": render(
            [
                "Recorder parameters (python -m traction_monitor.recorder_node --ros-args --params-file <this file>).",
                "Keyed /** so that it applies under any namespace; read-only. Written by tools/param_files.py.",
            ],
            RECORDER,
        ),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if a file is not current; write nothing")
    args = parser.parse_args(argv)
    stale = []
    for path, text in files().items():
        if args.check:
            if not path.is_file() or path.read_text() != text:
                stale.append(str(path.relative_to(ROOT)))
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path.relative_to(ROOT)}")
    if stale:
        print(f"not current (run python tools/param_files.py): {', '.join(stale)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
