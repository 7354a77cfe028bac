"""Replay a bag onto the graph: raw CDR bytes, in log-time order, with ``/clock`` from the bag.

Testers drive a fresh estimator, controller or monitor from recorded plant
topics. ``rate`` paces the replay on the recorded log times (1.0 = original
timing); ``fast`` ignores the recorded timing and publishes in order at
``fast_msgs_per_s`` (10 000 by default, what a Python subscriber reliably
takes into its queue), which is what a lockstep recording needs for an
exact, deterministic re-run of the passive nodes. The replay ends once every
reader has acknowledged every message. Publishers are
reliable with a queue of ``depth`` messages; latched topics (``drive/info``,
``estimator/reduced_model``, ...) are replayed transient-local.

Run: ``traction replay BAG [--fast | --rate R] [--topics T ...] [--remap FROM:=TO ...]``.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from traction_contract import find
from traction_monitor.bag import message_class, read_messages
from traction_plant.errors import BagError, ParameterError


@dataclass
class ReplayOptions:
    """What and how to replay."""

    rate: float = 1.0
    fast: bool = False
    topics: Sequence[str] = ()
    remap: dict[str, str] = field(default_factory=dict)
    recover: bool = False
    wait_for_subscribers: int = 1
    match_timeout_s: float = 20.0
    depth: int = 10_000
    fast_msgs_per_s: float = 10_000.0
    #: re-root the contract's per-axle topics under this namespace (``/axle1/plant/state`` -> ``/axle2/...``);
    #: global ones (``/clock``, ``/diagnostics``) and explicit ``remap`` entries keep their names
    namespace: str = ""

    def __post_init__(self) -> None:
        if not self.fast and not (0 < self.rate <= 1000):
            raise ParameterError(f"--rate must be in (0, 1000], got {self.rate!r}")


def parse_remaps(items: Sequence[str]) -> dict[str, str]:
    """``["/a:=/b", ...]`` to a dict; a malformed entry names itself."""
    out = {}
    for item in items:
        if ":=" not in item:
            raise ParameterError(f"remap {item!r} must look like FROM:=TO")
        a, b = item.split(":=", 1)
        out[a] = b
    return out


def target_topic(recorded: str, options: ReplayOptions) -> str:
    """Where a recorded topic is published: its ``--remap``, else under ``--namespace`` if it is one of the
    contract's per-axle topics, else its own name."""
    if recorded in options.remap:
        return options.remap[recorded]
    contract = find(recorded)
    if options.namespace.strip("/") and contract is not None and contract.relative:
        return contract.resolve(options.namespace)
    return recorded


def replay(node: Any, bag: str | Path, options: ReplayOptions) -> dict[str, int]:
    """Publish the bag's messages through ``node``; returns the per-topic counts.

    Waits (bounded) until every replayed topic that has a subscriber in the
    graph is matched, then publishes. A truncated bag raises :class:`BagError`
    before anything is published, unless ``options.recover``.
    """
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    messages = list(read_messages(bag, recover=options.recover))
    present = {m.topic for m in messages}
    wanted = set(options.topics)
    unknown = sorted((wanted | set(options.remap)) - present)
    if unknown:
        raise ParameterError(
            f"{', '.join(unknown)}: not a topic of bag {bag} (--topics / --remap name recorded topics: "
            f"{', '.join(sorted(present))})"
        )
    messages = [m for m in messages if not wanted or m.topic in wanted]
    if not messages:
        raise BagError(f"bag {bag} has no messages on the selected topics {sorted(wanted) or 'all'}")
    pubs: dict[str, Any] = {}
    for m in messages:
        if m.topic in pubs:
            continue
        # the recording's depth on every topic, latched ones too: with depth 1 a fast replay overwrote status
        # samples before a reader took them (44 of 48 controller/status arrived at --fast-rate 1e6)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=options.depth,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,  # as the plant's writers: any reader matches
        )
        pubs[m.topic] = node.create_publisher(message_class(m.type_name), target_topic(m.topic, options), qos)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        # wait (bounded) until some replayed topic has a matched reader, then let discovery
        # settle for the others; the writers are transient-local, so a reader matched a little
        # late still gets everything as long as this process is alive (see the final acks)
        deadline = time.monotonic() + options.match_timeout_s
        need = options.wait_for_subscribers
        while need and not any(p.get_subscription_count() >= need for p in pubs.values()):
            if time.monotonic() > deadline:
                break
            executor.spin_once(timeout_sec=0.02)
        settle = time.monotonic() + 0.5
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.02)
        counts: dict[str, int] = {}
        t0_log = messages[0].log_time_ns
        t0_wall = time.monotonic()
        for i, m in enumerate(messages):
            if options.fast:
                # paced at fast_msgs_per_s: acknowledgements arrive only with the DDS
                # heartbeats (seconds apart), so they cannot pace a fast replay
                due = t0_wall + i / options.fast_msgs_per_s
            else:
                due = t0_wall + (m.log_time_ns - t0_log) / 1e9 / options.rate
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            pubs[m.topic].publish(m.data)
            counts[m.topic] = counts.get(m.topic, 0) + 1
            if i % 200 == 199:
                executor.spin_once(timeout_sec=0)
        unacked = [t for t, p in pubs.items() if not p.wait_for_all_acked(Duration(seconds=options.match_timeout_s))]
        if unacked:
            node.get_logger().warning(f"not acknowledged by every matched reader: {', '.join(sorted(unacked))}")
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        return counts
    finally:
        executor.remove_node(node)
        executor.shutdown()
