"""``traction resim``: a bag's inputs through the current controller and estimator, compared with the recording."""

from __future__ import annotations

import argparse
from typing import Any

from traction_runtime.strict_json import dumps as json_dumps

HELP = "feed a bag's inputs to the current controller and estimator and compare their answers with the recording"


def _pair(text: str) -> tuple[str, str]:
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"--set wants KEY=VALUE, got {text!r}")
    return key, value


def build(p: argparse.ArgumentParser) -> None:
    from traction_bringup.tolerance import DEFAULT

    p.add_argument("bag", help="an .mcap file (or a rosbag2 directory)")
    p.add_argument(
        "--set",
        action="append",
        type=_pair,
        default=[],
        metavar="KEY=VALUE",
        help="a controller parameter over the bag's (estimator.<name>=VALUE: an estimator parameter)",
    )
    p.add_argument(
        "--tolerance",
        action="append",
        default=[],
        metavar="[SIGNAL=]VALUE",
        help=f"every signal's tolerance, in its unit (VALUE), or one signal's (SIGNAL=VALUE, repeatable: the end "
        f"of its name, e.g. torque_command=0.5); default {DEFAULT:g}",
    )
    p.add_argument(
        "--drivetrain",
        metavar="NAME",
        help="the drive-train the bag must come from (refused if it names another); for a bag without "
        "provenance, the one the controller and estimator are designed for",
    )
    p.add_argument(
        "--controller-params",
        metavar="FILE",
        help="a ROS 2 parameter file of the controller (its /** or controller entry) over the bag's parameters, "
        "under --set",
    )
    p.add_argument("--scheme", help="the controller's scheme over the bag's (the same as --set scheme=S)")
    p.add_argument("--recover", action="store_true", help="compare a truncated bag up to its last answered step")
    p.add_argument(
        "--through-nodes",
        action="store_true",
        help="through the controller and estimator nodes over DDS (the inputs replayed step by step) instead of "
        "their cores",
    )
    p.add_argument("--axle", type=int, metavar="N", help="a vehicle's bag: this axle only (default: every axle)")
    p.add_argument("--plot", metavar="DIR", help="write recorded-against-resimulated T*, T~67 and state as PNG")
    p.add_argument("--json", action="store_true", help="print a JSON object")


def run(args: argparse.Namespace) -> int:
    """Exit 0 within tolerance, 1 when different, 2 on bad input (a domain error). A vehicle's bag is
    resimulated axle by axle (``--axle N``: that one); its verdict is every axle's."""
    from pathlib import Path

    from traction_bringup.overlay import write_overlays
    from traction_bringup.resim import (
        SIGNAL_NAMES,
        axle_namespaces,
        overlays,
        prepare_axles,
        resimulate,
    )
    from traction_bringup.resim_nodes import through_nodes
    from traction_bringup.resim_parameters import params_file_values
    from traction_bringup.tolerance import Tolerances

    tolerance = Tolerances.parse(args.tolerance, SIGNAL_NAMES)
    overrides = dict(args.set)
    if args.scheme is not None:
        overrides["scheme"] = args.scheme
    vehicle = len(axle_namespaces(args.bag, args.recover)) > 1
    asked = None if args.axle is None else [f"/axle{args.axle}"]
    outs: dict[str, dict[str, object]] = {}
    within = True
    from_file = None if args.controller_params is None else params_file_values(args.controller_params)
    preps = prepare_axles(args.bag, overrides, args.drivetrain, args.recover, asked, from_file)  # the bag read once
    for prep in preps:
        result = (through_nodes if args.through_nodes else resimulate)(prep, tolerance)
        out = result.as_dict()
        if args.plot:
            where = Path(args.plot) / prep.namespace.strip("/") if vehicle and prep.namespace else Path(args.plot)
            out["plots"] = [str(path) for path in write_overlays(where, overlays(result))]
        outs[result.namespace] = out
        within = within and result.within
    if args.json:
        one = len(outs) == 1 and not vehicle
        verdict = "within tolerance" if within else "different"
        print(json_dumps(next(iter(outs.values())) if one else {"bag": args.bag, "axles": outs, "verdict": verdict}))
        return 0 if within else 1
    for out in outs.values():
        _print(out)
    return 0 if within else 1


def _print(out: dict[str, Any]) -> None:
    t = out["torque_command"]
    where = f" {out['namespace']}" if out["namespace"] else ""
    print(f"{out['bag']}{where}: {out['verdict']} (parameters: {out['parameters_from']})")
    for note in out["assumed"]:
        print(f"  assumed: {note}")
    if out["overrides"]:
        print("  overrides: " + ", ".join(f"{k}={v!r}" for k, v in out["overrides"].items()))
    print(
        f"  drive/torque_command  {t['steps_compared']} steps, max |dT*| {t['max_abs_nm']:.6g} N*m, "
        f"RMS {t['rms_nm']:.6g} N*m, first step beyond {t['tolerance_nm']:g} N*m: {t['first_step_beyond']}"
        + (f", {t['missing_steps']} recorded steps not answered" if t["missing_steps"] else "")
        + (f", {t['extra_steps']} answered steps not recorded" if t["extra_steps"] else "")
    )
    v = out["virtual_sensors"]
    if v is not None:
        print(
            f"  estimator T~67        {v['steps_compared']} steps, max |dT~67| {v['max_abs_nm']:.6g} N*m, "
            f"RMS {v['rms_nm']:.6g} N*m, first step beyond {v['tolerance_nm']:g} N*m: {v['first_step_beyond']}"
            + (f", {v['missing_steps']} recorded steps not estimated" if v["missing_steps"] else "")
            + (
                f", status differs on {out['virtual_sensor_status_differs']} steps"
                if out["virtual_sensor_status_differs"]
                else ""
            )
        )
    for path in out.get("plots", []):
        print(f"  plot                  {path}")
    rec, sim = out["transitions_recorded"], out["transitions_resimulated"]
    print(
        f"  transitions           {len(rec)} recorded, {len(sim)} resimulated"
        + (", differ:" if out["transitions_differ"] else ", the same")
    )
    if out["transitions_differ"]:
        for i in range(max(len(rec), len(sim))):
            a, b = (rec[i] if i < len(rec) else None), (sim[i] if i < len(sim) else None)
            if a != b:
                print(f"    recorded {a}\n    resim    {b}")
