"""Running a bag's run again, closed loop (``traction rerun BAG``).

The bag says what produced it (:mod:`traction_monitor.provenance`): its scenario, its graph file, the
parameters every node ran with. :func:`rerun` writes the scenario and the graph file back, runs them with the
current code (:func:`traction_bringup.run.run_scenario`, the same seed, in the bag's namespace), and compares
the new recording with the old one step by step (:func:`traction_bringup.diff.diff`). For an unchanged
version the expected result is bit-identical; the parameters the current code gives the nodes are compared
too (a changed default shows there first).
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import yaml

from traction_bringup.diff import DEFAULT_TOLERANCE, DiffResult, diff
from traction_bringup.tolerance import Tolerances
from traction_contract import DRIVE_FEEDBACK
from traction_contract.errors import BagError


def _namespace(bag: Path) -> str:
    """The namespace of a one-axle bag's drive (``/axle1``, or ``""``), from its ``drive/feedback`` topic."""
    from traction_monitor.bag import index_bag

    names = [t for t in index_bag(bag).topics if DRIVE_FEEDBACK.matches(t)]
    if len(names) != 1:
        return ""
    return names[0][: -len(DRIVE_FEEDBACK.name) - 1]


def rerun(
    bag: str | Path, out: Path | None = None, tolerance: float | Tolerances = DEFAULT_TOLERANCE
) -> tuple[dict[str, Any], DiffResult, list[str]]:
    """Run ``bag``'s scenario again in its graph with the current code and compare the recordings.

    Returns the new run's summary, the comparison (old bag against new) and the node parameters whose values
    the current code sets differently (``node.name: old -> new``).

    Raises
    ------
    BagError
        A bag without provenance (written by ``traction record``, or before bags carried it).
    """
    from traction_bringup.graph import load_graph
    from traction_bringup.run import run_scenario
    from traction_bringup.scenario import load_scenario
    from traction_monitor.bag import resolve_bag
    from traction_monitor.provenance import SCENARIO, read_provenance

    path = resolve_bag(bag)
    provenance = read_provenance(path)
    if provenance is None or SCENARIO not in provenance.attachments:
        raise BagError(f"bag {path} carries no scenario: recorded by traction record, or before bags did")
    work = Path(tempfile.mkdtemp(prefix="traction-rerun-"))
    name = provenance.metadata.get("scenario", "scenario")
    scenario_file = work / f"{name}.yaml"
    scenario_file.write_text(provenance.attachments[SCENARIO])
    scenario = load_scenario(scenario_file)
    graph_text = provenance.attachments.get("graph.yaml")
    if graph_text is not None:
        graph_file = work / "graph.yaml"
        graph_file.write_text(graph_text)
        graph = load_graph(graph_file)
    else:
        graph = load_graph(provenance.metadata.get("graph", "one_per_node"))
    new = out if out is not None else work / f"{name}-rerun.mcap"
    summary = run_scenario(scenario, out=new, namespace="" if scenario.n_axles else _namespace(path), graph=graph)
    changed = _parameters_changed(provenance.attachments.get("parameters.yaml"), new)
    return summary, diff(path, new, tolerance), changed


def _parameters_changed(old_text: str | None, new_bag: Path) -> list[str]:
    """``node.name: old -> new`` for every node parameter whose recorded value the rerun did not set alike."""
    from traction_monitor.provenance import read_provenance

    new = read_provenance(new_bag)
    if old_text is None or new is None or "parameters.yaml" not in new.attachments:
        return []
    before = yaml.safe_load(old_text) or {}
    after = yaml.safe_load(new.attachments["parameters.yaml"]) or {}
    out = []
    for node in sorted(set(before) | set(after)):
        a = (before.get(node) or {}).get("ros__parameters", {})
        b = (after.get(node) or {}).get("ros__parameters", {})
        for key in sorted(set(a) | set(b)):
            if key in ("output", "provenance_file") or a.get(key) == b.get(key):
                continue  # the bag's own path and its provenance file's differ by design
            out.append(f"{node}.{key}: {a.get(key)!r} -> {b.get(key)!r}")
    return out
