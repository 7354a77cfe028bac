"""``traction inspect``: topics, counts, duration and step gaps of a bag, and what produced it."""

from __future__ import annotations

import argparse
from collections.abc import Iterable

from traction_runtime.strict_json import dumps as json_dumps
from traction_runtime.timebase import ns_to_seconds

HELP = "topics, counts, duration and step gaps of a bag, and what produced it"


def build(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", help="an .mcap file")
    p.add_argument("--json", action="store_true", help="print a JSON object")
    p.add_argument("--recover", action="store_true", help="read a truncated bag up to the damage")
    p.add_argument(
        "--scenario", action="store_true", help="print the scenario the bag was recorded from (for traction run)"
    )


def axles_of(topics: Iterable[str]) -> list[int]:
    """The axles a bag's topics name (``/axle2/plant/state`` -> 2), in order; a vehicle's bag lists them all."""
    found = set()
    for topic in topics:
        head = topic.split("/")[1] if topic.startswith("/") and topic.count("/") > 1 else ""
        if head.startswith("axle") and head[4:].isdigit():
            found.add(int(head[4:]))
    return sorted(found)


def run(args: argparse.Namespace) -> int:
    """Topics, types, counts, duration, time range and step gaps of a bag."""

    from traction_contract.errors import BagError
    from traction_monitor.bag import inspect_bag, resolve_bag
    from traction_monitor.provenance import SCENARIO, read_provenance

    provenance = read_provenance(resolve_bag(args.bag))
    if args.scenario:
        if provenance is None or SCENARIO not in provenance.attachments:
            raise BagError(f"bag {args.bag} carries no scenario: recorded by traction record, or before bags did")
        print(provenance.attachments[SCENARIO], end="")
        return 0
    info = inspect_bag(args.bag, recover=args.recover)
    info["axles"] = axles_of(info["topics"])
    info["provenance"] = (
        None
        if provenance is None
        else {
            "metadata": dict(provenance.metadata),
            "attachments": {name: len(text.encode()) for name, text in provenance.attachments.items()},
        }
    )
    if args.json:
        print(json_dumps(info))
        return 0
    t0, t1 = info["start_ns"], info["end_ns"]
    span = "" if t0 is None else f" ({ns_to_seconds(t0):.3f} .. {ns_to_seconds(t1):.3f} s log time)"
    print(f"{info['path']}: {info['message_count']} messages, {info['duration_s']:.3f} s{span}")
    if info.get("recovered"):
        lost = f"  recovered: readable up to byte {info['damage_at_byte']}, {info['lost_bytes']} bytes after it lost"
        if "lost_start_ns" in info:
            lost += (
                f", with the messages of {ns_to_seconds(info['lost_start_ns']):.3f} .. "
                f"{ns_to_seconds(info['lost_end_ns']):.3f} s log time (the cut chunk)"
            )
        print(lost)
    if info["axles"]:
        vehicle = (provenance.metadata.get("vehicle") if provenance is not None else None) or "a vehicle"
        print(f"  axles: {', '.join(str(a) for a in info['axles'])} ({vehicle}; each axle's topics under /axle<i>/)")
    if provenance is not None:
        print("  produced by: " + ", ".join(f"{k} {v}" for k, v in provenance.metadata.items()))
        print("  attachments: " + ", ".join(f"{n} ({b} B)" for n, b in info["provenance"]["attachments"].items()))
    for topic, t in info["topics"].items():
        steps = ""
        if "first_step" in t:
            gaps = t["step_gaps"]
            steps = f"  steps {t['first_step']}..{t['last_step']}" + (f", gaps {gaps}" if gaps else "")
        print(f"  {topic:32s} {t['type']:40s} {t['count']:8d}{steps}")
    return 0
