"""``traction diff``: two recordings of one scenario compared step by step."""

from __future__ import annotations

import argparse

from traction_runtime.strict_json import dumps as json_dumps

HELP = "compare two recordings of one scenario step by step (T*, feedback, T~67, slip, transitions)"


def build(p: argparse.ArgumentParser) -> None:
    from traction_bringup.tolerance import DEFAULT

    p.add_argument("bag_a", help="an .mcap file (or a rosbag2 directory)")
    p.add_argument("bag_b", help="the recording to compare with it")
    p.add_argument(
        "--tolerance",
        action="append",
        default=[],
        metavar="[SIGNAL=]VALUE",
        help=f"every signal's tolerance, in its unit (VALUE), or one signal's (SIGNAL=VALUE, repeatable: the end "
        f"of its name, e.g. plant/state.wheelset_shaft_torque_nm=10); default {DEFAULT:g}",
    )
    p.add_argument("--recover", action="store_true", help="read truncated bags up to the damage")
    p.add_argument("--plot", metavar="DIR", help="write A against B for every shared signal and state as PNG")
    p.add_argument("--json", action="store_true", help="print a JSON object")


def run(args: argparse.Namespace) -> int:
    """Exit 0 within tolerance, 1 when different, 2 on bad input (a domain error)."""
    from traction_bringup.diff import SIGNAL_NAMES, diff, overlays
    from traction_bringup.overlay import write_overlays
    from traction_bringup.tolerance import Tolerances

    result = diff(args.bag_a, args.bag_b, Tolerances.parse(args.tolerance, SIGNAL_NAMES), args.recover)
    out = result.as_dict()
    if args.plot:
        out["plots"] = [str(path) for path in write_overlays(args.plot, overlays(result))]
    if args.json:
        print(json_dumps(out))
        return 0 if result.within else 1
    print(f"{out['bags'][0]} against {out['bags'][1]}: {out['verdict']}")
    for s in out["signals"]:
        only = [f"{n} steps only in {w}" for w, n in (("A", s["only_in_a_steps"]), ("B", s["only_in_b_steps"])) if n]
        print(
            f"  {s['signal']:56s} {s['steps_compared']:7d} steps, max {s['max_abs']:.6g} {s['unit']}, "
            f"RMS {s['rms']:.6g}, first beyond {s['tolerance']:g}: {s['first_step_beyond']}"
            + (f"; {', '.join(only)}" if only else "")
        )
    for topic, t in out["transitions"].items():
        print(
            f"  {topic:56s} {len(t['a'])} / {len(t['b'])} transitions" + (", differ" if t["differ"] else ", the same")
        )
    for path in out.get("plots", []):
        print(f"  plot {path}")
    for side in ("a", "b"):
        if out["only_in"][side]:
            print(f"  only in {side.upper()}: {', '.join(out['only_in'][side])}")
    return 0 if result.within else 1
