"""``traction graphs``: list the graph files, or validate some."""

from __future__ import annotations

import argparse

from traction_runtime.strict_json import dumps as json_dumps

HELP = "list the graph files, or validate some"


def build(p: argparse.ArgumentParser) -> None:
    p.add_argument("check", nargs="*", metavar="NAME|PATH", help="validate these graph files (default: list)")
    p.add_argument("--json", action="store_true", help="print JSON")


def run(args: argparse.Namespace) -> int:
    """List the shipped graph files, or validate the given ones (an error names the file, key and reason)."""
    from traction_bringup.graph import list_graphs, load_graph

    if args.check:
        shown = []
        for item in args.check:
            g = load_graph(item)
            shown.append(
                {
                    "name": g.name,
                    "path": str(g.path),
                    "processes": {p.name: [n.name for n in p.nodes] for p in g.processes},
                }
            )
        print(json_dumps(shown) if args.json else "\n".join(f"{g['path']}: ok {g['processes']}" for g in shown))
        return 0
    items = list_graphs()
    if args.json:
        print(json_dumps([{"name": n, "description": d} for n, d in items]))
    else:
        for n, d in items:
            print(f"{n:16s} {d}")
    return 0
