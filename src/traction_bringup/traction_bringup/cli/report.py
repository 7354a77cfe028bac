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


def run(args: argparse.Namespace) -> int:
    """PNG plots (time series, spectra, load cycles) and a Markdown summary of a bag."""

    from traction_monitor.report import write_report

    out = output_directory(args.out)
    print(json_dumps(write_report(args.bag, out, recover=args.recover)))
    return 0
