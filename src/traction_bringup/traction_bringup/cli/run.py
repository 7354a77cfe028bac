"""``traction run``: run a scenario across the nodes, record a bag, print a summary."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from traction_bringup.cli._common import output_file
from traction_contract.errors import ParameterError
from traction_runtime.strict_json import dumps as json_dumps

HELP = "run a scenario across the nodes, record a bag, print a summary"


def build(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario name (traction scenarios) or YAML path")
    p.add_argument("--out", default=None, help="bag path (default bags/<scenario>-<UTC>.mcap)")
    p.add_argument("--namespace", default="", help="ROS namespace of the axle, e.g. /axle1")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--processes", action="store_true", help="one OS process per node (the default)")
    mode.add_argument("--single-process", action="store_true", help="all nodes in this process on one executor")
    mode.add_argument(
        "--graph",
        default="",
        metavar="NAME|PATH",
        help="a graph file: the processes and the nodes each hosts (traction graphs; --processes = one_per_node, "
        "--single-process = embedded, onboard = drive | control unit | diagnostics; control_unit = onboard "
        "without the drive: against an external drive)",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="a graph without a plant (an external drive): follow the drive this long, s (default: until Ctrl-C)",
    )
    p.add_argument("--realtime", action="store_true", help="wall-clock pacing with the plant's watchdog")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument(
        "--bridge",
        type=int,
        nargs="?",
        const=8765,
        default=None,
        metavar="PORT",
        help="serve the run live to Foxglove on ws://127.0.0.1:PORT (default 8765; traction bridge)",
    )


def run(args: argparse.Namespace) -> int:
    """Run a scenario across the nodes, record it, print the summary."""

    from traction_bringup.graph import load_graph
    from traction_bringup.run import default_graph, run_scenario
    from traction_bringup.scenario import load_scenario
    from traction_bringup.summary import format_summary

    scenario = load_scenario(args.scenario)
    graph = load_graph(args.graph or default_graph(scenario, bool(args.single_process)))
    # refused before anything starts: the file, the key, the reason
    graph.for_vehicle(scenario.n_axles, scenario.n_groups) if scenario.n_axles else graph.single_axle()
    if args.duration is not None and not graph.external_drive:
        raise ParameterError(
            f"--duration {args.duration:g}: for a graph without a plant (an external drive, e.g. --graph "
            f"control_unit); a simulated run lasts its scenario's duration_s ({scenario.duration_s:g} s)"
        )
    if args.duration is not None and not args.duration > 0:
        raise ParameterError(f"--duration must be > 0 s, got {args.duration:g}")
    out = output_file(args.out) if args.out else None
    if args.bridge is not None and not 1 <= args.bridge <= 65535:
        raise ParameterError(f"--bridge: a TCP port in [1, 65535], got {args.bridge}")
    if scenario.sweep:
        if args.bridge is not None:
            raise ParameterError(f"--bridge: one run at a time, and scenario {scenario.name} is a sweep")
        return _run_sweep(args, scenario, out, graph)
    summary = run_scenario(
        scenario,
        out=out,
        namespace=args.namespace,
        realtime=args.realtime,
        graph=graph,
        duration_s=args.duration,
        bridge_port=args.bridge,
    )
    print(json_dumps(summary) if args.json else format_summary(summary))
    if "bridge" in summary and not args.json:
        b = summary["bridge"]
        print(
            f"  bridge: {b.get('url', '?')}, {len(b.get('clients', []))} clients, "
            f"{sum(b.get('forwarded', {}).values())} messages forwarded"
        )
    if summary["error"]:
        print(f"traction run: error: {summary['error']}", file=sys.stderr)
    return int(summary["exit_code"])


def _run_sweep(args: argparse.Namespace, scenario: Any, out: Path | None, graph: Any) -> int:
    """A ``sweep:`` scenario: one run (and bag) per value in the shape of ``graph``, then identified vs. plant
    per run."""

    from traction_bringup.run import run_scenario
    from traction_bringup.summary import format_summary, sweep_row

    rows = []
    summaries = []
    for variant in scenario.variants():
        bag = (
            None if out is None else out.with_name(f"{out.stem}-{variant.name.removeprefix(scenario.name + '-')}.mcap")
        )
        s = run_scenario(variant, out=bag, namespace=args.namespace, realtime=args.realtime, graph=graph)
        summaries.append(s)
        rows.append(sweep_row(variant, s))
        if not args.json:
            print(format_summary(s))
        if s["interrupted"]:
            break
    result = {"scenario": scenario.name, "sweep": rows, "runs": summaries}
    if args.json:
        print(json_dumps(result))
    else:
        print("sweep: identified vs. plant (natural identification, Sec. 4.5; estimation, Sec. 4.4)")
        for r in rows:
            print("  " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in r.items()))
    return max((int(s["exit_code"]) for s in summaries), default=0)
