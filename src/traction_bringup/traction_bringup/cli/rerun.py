"""``traction rerun``: a bag's run again with the current code, compared with the recording."""

from __future__ import annotations

import argparse

from traction_bringup.cli._common import output_file
from traction_runtime.strict_json import dumps as json_dumps

HELP = "run a bag's scenario again in its graph with the current code and compare the two recordings"


def build(p: argparse.ArgumentParser) -> None:
    from traction_bringup.tolerance import DEFAULT

    p.add_argument("bag", help="an .mcap file written by traction run (it carries its scenario)")
    p.add_argument("--out", default=None, help="the new bag (default: a temporary directory)")
    p.add_argument(
        "--tolerance",
        action="append",
        default=[],
        metavar="[SIGNAL=]VALUE",
        help=f"every signal's tolerance, in its unit (VALUE), or one signal's (SIGNAL=VALUE, repeatable: the end "
        f"of its name, e.g. torque_reference_nm=0.5); default {DEFAULT:g}",
    )
    p.add_argument("--json", action="store_true", help="print a JSON object")


def run(args: argparse.Namespace) -> int:
    """Exit 0 the same within tolerance, 1 different, 2 bad input or a failed run."""
    import sys

    from traction_bringup.rerun import rerun

    out = output_file(args.out) if args.out else None
    from traction_bringup.diff import SIGNAL_NAMES
    from traction_bringup.tolerance import Tolerances

    summary, result, changed = rerun(args.bag, out, Tolerances.parse(args.tolerance, SIGNAL_NAMES))
    report = {
        "bag": args.bag,
        "rerun_bag": summary["bag"],
        "rerun_status": summary["status"],
        "parameters_changed": changed,
        "diff": result.as_dict(),
    }
    if summary["exit_code"] != 0:
        print(f"traction rerun: error: the rerun failed: {summary['error'] or summary['status']}", file=sys.stderr)
        if args.json:
            print(json_dumps(report))
        return 2
    if args.json:
        print(json_dumps(report))
        return 0 if result.within else 1
    d = report["diff"]
    print(f"{args.bag}: rerun {summary['bag']} ({summary['status']}): {d['verdict']}")
    worst = max(d["signals"], key=lambda s: s["max_abs"] / max(s["tolerance"], 1e-300))
    print(
        f"  {len(d['signals'])} signals compared by step; the largest difference: {worst['signal']} "
        f"{worst['max_abs']:.6g}"
    )
    for line in changed:
        print(f"  parameter set differently now: {line}")
    differing = [t for t, v in d["transitions"].items() if v["differ"]]
    if differing:
        print(f"  transitions differ on {', '.join(differing)}")
    return 0 if result.within else 1
