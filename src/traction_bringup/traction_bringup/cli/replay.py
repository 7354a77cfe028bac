"""``traction replay``: publish a bag's topics onto the graph."""

from __future__ import annotations

import argparse
import math

from traction_runtime.strict_json import dumps as json_dumps

HELP = "publish a bag's topics onto the graph"


def build(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", help="an .mcap file")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--rate", type=float, default=1.0, help="playback speed (1 = recorded timing)")
    mode.add_argument("--fast", action="store_true", help="ignore the timing, paced at --fast-rate")
    p.add_argument("--fast-rate", type=float, default=10_000.0, help="messages per second with --fast")
    p.add_argument("--topics", nargs="*", default=[], help="topics to replay (default: all)")
    p.add_argument("--remap", nargs="*", default=[], metavar="FROM:=TO", help="topic remappings")
    p.add_argument("--recover", action="store_true", help="replay a truncated bag up to the damage")
    p.add_argument(
        "--namespace", default="", help="replay the contract's per-axle topics under this namespace (e.g. /axle2)"
    )
    p.add_argument("--start-s", type=float, default=0.0, help="start of the window, s from the bag's first message")
    p.add_argument("--end-s", type=float, default=math.nan, help="end of the window, s (default: the bag's end)")
    p.add_argument(
        "--loop",
        type=int,
        nargs="?",
        const=0,
        default=1,
        metavar="N",
        help="replay the window N times (no N: until Ctrl-C); each pass republishes the recorded /clock",
    )
    p.add_argument("--no-clock", action="store_true", help="leave out the recorded /clock")
    p.add_argument(
        "--wait-for-subscribers",
        type=int,
        default=1,
        metavar="N",
        help="wait (up to --wait-readers) until a topic has N matched readers (0: do not wait)",
    )
    p.add_argument(
        "--wait-for-node",
        nargs="*",
        default=[],
        metavar="NODE",
        help="also wait (up to --wait-readers) until each NODE (monitor, /axle1/monitor) reads a replayed topic",
    )
    p.add_argument(
        "--reply-timeout",
        type=float,
        default=2.0,
        metavar="S",
        help="--fast into a controller: the longest wait for its answer to one feedback step, s (default 2)",
    )
    p.add_argument(
        "--wait-readers",
        type=float,
        default=5.0,
        metavar="S",
        help="how long to wait for those readers, s (default 5); then a warning, and the replay goes on",
    )


def run(args: argparse.Namespace) -> int:
    """Publish a bag's topics (raw CDR), /clock included; exit 1 if a controller left feedback steps unanswered."""

    import rclpy

    from traction_monitor.replay import ReplayOptions, parse_remaps, replay

    opts = ReplayOptions(
        rate=args.rate,
        fast=args.fast,
        topics=args.topics,
        remap=parse_remaps(args.remap),
        recover=args.recover,
        fast_msgs_per_s=args.fast_rate,
        wait_for_subscribers=args.wait_for_subscribers,
        wait_for_nodes=args.wait_for_node,
        wait_readers_s=args.wait_readers,
        reply_timeout_s=args.reply_timeout,
        namespace=args.namespace,
        start_s=args.start_s,
        end_s=args.end_s,
        passes=args.loop,
        clock=not args.no_clock,
    )
    from rclpy.signals import SignalHandlerOptions

    from traction_bringup import CLI_ARGS

    rclpy.init(args=CLI_ARGS, signal_handler_options=SignalHandlerOptions.NO)  # SIGINT / SIGTERM: cli.main
    try:
        node = rclpy.create_node("replay", namespace=args.namespace or None)
        result = replay(node, args.bag, opts)
        print(json_dumps(result.summary()))
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return 0 if result.lossless else 1
