"""``traction scenarios``: list the scenarios."""

from __future__ import annotations

import argparse

from traction_runtime.strict_json import dumps as json_dumps

HELP = "list the scenarios"


def build(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print a JSON list")


def run(args: argparse.Namespace) -> int:
    """List the shipped scenarios with the seed figure each reproduces."""

    from traction_bringup.scenario import list_scenarios

    items = list_scenarios()
    if args.json:
        print(json_dumps([{"name": n, "figure": f, "description": d} for n, f, d in items]))
    else:
        for n, f, d in items:
            print(f"{n:32s} {f:10s} {d}")
    return 0
