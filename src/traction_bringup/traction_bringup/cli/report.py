"""``traction report``: PNG plots and a Markdown summary of a bag."""

from __future__ import annotations

import argparse

from traction_bringup.cli._common import output_directory
from traction_runtime.strict_json import dumps as json_dumps

HELP = "PNG plots and a Markdown summary of a bag"


def build(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", help="an .mcap file")
    p.add_argument("--out", required=True, help="output directory for the PNG plots and report.md")
    p.add_argument("--recover", action="store_true", help="report on a truncated bag up to the damage")
    p.add_argument("--axle", type=int, default=None, metavar="N", help="a vehicle's bag: the axle to report on")


def run(args: argparse.Namespace) -> int:
    """PNG plots (time series, spectra, load cycles) and a Markdown summary of a bag."""

    from traction_contract.errors import ParameterError
    from traction_monitor.report import write_report

    if args.axle is not None and args.axle < 1:
        raise ParameterError(f"--axle must be an axle number >= 1, got {args.axle}")
    from traction_monitor.vehicle_report import axle_namespaces, write_vehicle_report

    out = output_directory(args.out)
    if args.axle is None and len(axle_namespaces(args.bag, args.recover)) > 1:  # a vehicle's: every axle
        print(json_dumps(write_vehicle_report(args.bag, out, recover=args.recover)))
        return 0
    namespace = None if args.axle is None else f"/axle{args.axle}"
    print(json_dumps(write_report(args.bag, out, recover=args.recover, namespace=namespace)))
    return 0
