"""``traction bridge``: serve the running graph live to Foxglove (WebSocket, both subprotocol names)."""

from __future__ import annotations

import argparse
import os

from traction_bringup.bridge import DEFAULT_MAX_RATE_HZ

HELP = "serve the running graph live to Foxglove viewers (ws://127.0.0.1:8765) until Ctrl-C"


def build(p: argparse.ArgumentParser) -> None:
    p.add_argument("--namespace", nargs="*", default=[], metavar="NS", help="axle namespaces served (default: all)")
    p.add_argument("--port", type=int, default=8765, help="TCP port (default 8765; 0: any free port)")
    p.add_argument("--host", default="127.0.0.1", help="interface to listen on (default loopback)")
    p.add_argument(
        "--allow-remote",
        action="store_true",
        help="needed with a --host other machines reach (0.0.0.0): the bridge has no authentication",
    )
    p.add_argument("--topics", nargs="*", default=[], help="serve exactly these topics (default: by namespace)")
    p.add_argument(
        "--max-rate-hz",
        type=float,
        nargs="?",
        const=DEFAULT_MAX_RATE_HZ,
        default=0.0,
        help=f"at most this many messages a second per topic, by header stamp (alone: {DEFAULT_MAX_RATE_HZ:g}); "
        "default: every message",
    )
    p.add_argument(
        "--allow-client-publish",
        action="store_true",
        help="let viewers publish (never onto drive/torque_command or /clock)",
    )
    p.add_argument("--nice", type=int, default=10, help="lower this process's priority by this much (default 10)")


def ros_arguments(args: argparse.Namespace) -> list[str]:
    """The bridge node's ``--ros-args`` for these options."""
    out = ["--ros-args", "-p", f"host:={args.host}", "-p", f"port:={args.port}"]
    out += ["-p", f"allow_remote:={str(args.allow_remote).lower()}", "-p", f"max_rate_hz:={float(args.max_rate_hz)}"]
    out += ["-p", f"allow_client_publish:={str(args.allow_client_publish).lower()}"]
    if args.namespace:
        out += ["-p", f"namespaces:=[{','.join(args.namespace)}]"]
    if args.topics:
        out += ["-p", f"topics:=[{','.join(args.topics)}]"]
    return out


def run(args: argparse.Namespace) -> int:
    """Serve until Ctrl-C (the bridge node in this process, niced: it must never slow the control loop)."""
    from traction_bringup.bridge_node import main as bridge_main

    if args.nice:
        os.nice(args.nice)
    return bridge_main(ros_arguments(args), signal_exit_code=True)
