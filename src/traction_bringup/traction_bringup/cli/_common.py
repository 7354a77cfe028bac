"""What the subcommands share: the handler types and the drive-train arguments."""

from __future__ import annotations

import argparse
from collections.abc import Callable

Handler = Callable[[argparse.Namespace], int]
Builder = Callable[[argparse.ArgumentParser], None]


def add_drivetrain_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--drivetrain",
        default="branched",
        metavar="NAME|PATH",
        help="branched, unbranched_rubber, unbranched_curved_tooth, axle_hung, or a YAML file",
    )
    p.add_argument("--rw-ratio", type=float, default=1.0, help="wheel radius ratio r_w' (1 = new)")
    p.add_argument("--cr-ratio", type=float, default=1.0, help="rubber stiffness ratio c_r' (1 = new)")
