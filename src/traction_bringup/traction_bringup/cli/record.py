"""``traction record``: record the running graph to MCAP until Ctrl-C."""

from __future__ import annotations

import argparse

from traction_bringup.cli._common import output_file

HELP = "record the running graph to MCAP until Ctrl-C"


def build(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="output .mcap file")
    p.add_argument("--topics", nargs="*", default=[], help="topics to record (default: all)")
    p.add_argument("--namespace", default="", help="ROS namespace of the graph")
    p.add_argument(
        "--time-source",
        choices=("header", "receive"),
        default="header",
        help="log time: the message's header stamp (default; one without a step yet waits for the graph's "
        "time base) or its receive time",
    )


def run(args: argparse.Namespace) -> int:
    """Record the running graph until Ctrl-C (the recorder node in this process)."""
    from traction_monitor.recorder_node import main as recorder_main

    output_file(args.out)
    ros_args = ["--ros-args", "-p", f"output:={args.out}", "-p", f"time_source:={args.time_source}"]
    if args.topics:
        ros_args += ["-p", f"topics:=[{','.join(args.topics)}]"]
    if args.namespace:
        ros_args += ["-r", f"__ns:={args.namespace}"]
    return recorder_main(ros_args, signal_exit_code=True)
