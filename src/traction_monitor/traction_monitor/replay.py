"""Replay a bag onto the graph: raw CDR bytes, in log-time order, with ``/clock`` from the bag.

Testers drive a fresh estimator, controller or monitor from recorded plant
topics. ``rate`` paces the replay on the recorded log times (1.0 = original
timing); ``fast`` ignores the recorded timing and publishes in order at
``fast_msgs_per_s`` (10 000 by default, what a Python subscriber reliably
takes into its queue), which is what a lockstep recording needs for an
exact, deterministic re-run of the passive nodes. The replay ends once every
reader has acknowledged every message. Publishers are reliable with a queue
of ``depth`` messages, transient-local like the graph's writers.

The bag is **streamed** (its summary gives the topics and the time range; the
messages are read as they are published, one pass per loop), so a bag larger
than memory replays. ``start_s`` / ``end_s`` select a window in seconds from
the bag's first message; a latched topic (``drive/info``,
``estimator/reduced_model``, ``controller/status``, the histograms) recorded
before the window is published first with its last value before ``start_s``,
as a fresh node would have found it then. ``passes`` replays the window that
many times (0 = until Ctrl-C); each pass republishes the recorded ``/clock``,
so simulated time jumps back at a pass's start - ``clock=False``
(``--no-clock``) leaves ``/clock`` to another source.

Run: ``traction replay BAG [--fast | --rate R] [--start-s S] [--end-s S] [--loop [N]] [--no-clock]
[--topics T ...] [--remap FROM:=TO ...] [--namespace NS]``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from traction_contract import find
from traction_contract.errors import BagError, ParameterError
from traction_monitor.bag import BagIndex, BagMessage, index_bag, message_class, read_messages
from traction_runtime.timebase import ns_to_seconds, seconds_to_ns
from traction_runtime.validation import require_positive


@dataclass
class ReplayOptions:
    """What and how to replay."""

    rate: float = 1.0
    fast: bool = False
    topics: Sequence[str] = ()
    remap: dict[str, str] = field(default_factory=dict)
    recover: bool = False
    wait_for_subscribers: int = 1
    #: how long to wait for the first reader (``--wait-readers``), s; then a warning, and the replay goes on
    wait_readers_s: float = 5.0
    #: how long the end waits for the matched readers' acknowledgements, s
    match_timeout_s: float = 20.0
    depth: int = 10_000
    fast_msgs_per_s: float = 10_000.0
    #: re-root the contract's per-axle topics under this namespace (``/axle1/plant/state`` -> ``/axle2/...``);
    #: global ones (``/clock``, ``/diagnostics``) and explicit ``remap`` entries keep their names
    namespace: str = ""
    #: the window, s from the bag's first message (``end_s`` NaN: to the end)
    start_s: float = 0.0
    end_s: float = math.nan
    #: passes over the window; 0 = until interrupted (``--loop``)
    passes: int = 1
    #: publish the recorded ``/clock`` (``--no-clock``: leave it out)
    clock: bool = True

    def __post_init__(self) -> None:
        if not self.fast and not (0 < self.rate <= 1000):
            raise ParameterError(f"--rate must be in (0, 1000], got {self.rate!r}")
        require_positive("--start-s", self.start_s, allow_zero=True)
        if not math.isnan(self.end_s) and not (math.isfinite(self.end_s) and self.end_s > self.start_s):
            raise ParameterError(f"--end-s must be finite and > --start-s ({self.start_s!r}), got {self.end_s!r}")
        require_positive("--wait-readers", self.wait_readers_s, allow_zero=True)
        if self.passes < 0:
            raise ParameterError(f"--loop must be >= 0 passes (0 = until Ctrl-C), got {self.passes!r}")
        if not self.clock and "/clock" in self.topics:
            raise ParameterError("--no-clock and --topics /clock contradict each other")

    def window_ns(self, index: BagIndex, bag: str | Path) -> tuple[int, int]:
        """The window as log times; one that starts after the bag ends names the bag's range."""
        if self.start_s >= index.duration_s and index.duration_s > 0:
            raise ParameterError(
                f"--start-s {self.start_s:g} is past the end of bag {bag}: it spans 0 .. {index.duration_s:.3f} s"
            )
        end = index.end_ns if math.isnan(self.end_s) else min(index.end_ns, index.start_ns + seconds_to_ns(self.end_s))
        return index.start_ns + seconds_to_ns(self.start_s), end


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


def _latched(topic: str) -> bool:
    contract = find(topic)
    return contract is not None and contract.latched


def _window(bag: str | Path, options: ReplayOptions, topics: set[str], lo_ns: int, hi_ns: int) -> Iterator[BagMessage]:
    """One pass: the selected topics' messages in ``[lo_ns, hi_ns]``, each latched topic's last value before
    ``lo_ns`` first (streamed: nothing is held but those last values)."""
    before: dict[str, BagMessage] = {}
    latched = {t for t in topics if _latched(t)}
    started = False
    for m in read_messages(bag, recover=options.recover):
        if m.topic not in topics:
            continue
        if m.log_time_ns < lo_ns:
            if m.topic in latched:
                before[m.topic] = m
            continue
        if m.log_time_ns > hi_ns:
            if options.recover:
                continue  # a recovered bag streams in file order
            break
        if not started:
            started = True
            yield from before.values()
        yield m
    if not started:
        yield from before.values()


def replay(node: Any, bag: str | Path, options: ReplayOptions) -> dict[str, int]:
    """Publish the bag's messages through ``node``; returns the per-topic counts (over every pass).

    Waits (bounded) until every replayed topic that has a subscriber in the
    graph is matched, then publishes. A truncated bag raises :class:`BagError`
    before anything is published, unless ``options.recover``.
    """
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    index = index_bag(bag, recover=options.recover)
    present = set(index.topics)
    wanted = set(options.topics)
    unknown = sorted((wanted | set(options.remap)) - present)
    if unknown:
        raise ParameterError(
            f"{', '.join(unknown)}: not a topic of bag {bag} (--topics / --remap name recorded topics: "
            f"{', '.join(sorted(present))})"
        )
    selected = {t for t in present if (not wanted or t in wanted) and (options.clock or t != "/clock")}
    if not selected:
        raise BagError(f"bag {bag} has no messages on the selected topics {sorted(wanted) or 'all'}")
    lo_ns, hi_ns = options.window_ns(index, bag)
    pubs: dict[str, Any] = {}
    for topic in sorted(selected):
        # the recording's depth on every topic, latched ones too: with depth 1 a fast replay overwrote status
        # samples before a reader took them (44 of 48 controller/status arrived at --fast-rate 1e6)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=options.depth,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,  # as the plant's writers: any reader matches
        )
        pubs[topic] = node.create_publisher(message_class(index.topics[topic]), target_topic(topic, options), qos)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        # wait (bounded) until some replayed topic has a matched reader, then let discovery
        # settle for the others; the writers are transient-local, so a reader matched a little
        # late still gets everything as long as this process is alive (see the final acks)
        need = options.wait_for_subscribers
        log = node.get_logger()
        if need and not any(p.get_subscription_count() >= need for p in pubs.values()):
            log.info(
                f"waiting up to {options.wait_readers_s:g} s for {need} reader(s) of any of "
                f"{', '.join(target_topic(t, options) for t in sorted(selected))}"
            )
            deadline = time.monotonic() + options.wait_readers_s
            while not any(p.get_subscription_count() >= need for p in pubs.values()):
                if time.monotonic() > deadline:
                    log.warning(
                        f"no reader matched any replayed topic within {options.wait_readers_s:g} s "
                        "(--wait-readers): replaying to nobody"
                    )
                    break
                executor.spin_once(timeout_sec=0.02)
        settle = time.monotonic() + 0.5
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.02)
        counts: dict[str, int] = {}
        done = 0
        while options.passes == 0 or done < options.passes:
            t0_wall = time.monotonic()
            for i, m in enumerate(_window(bag, options, selected, lo_ns, hi_ns)):
                if options.fast:
                    # paced at fast_msgs_per_s: acknowledgements arrive only with the DDS
                    # heartbeats (seconds apart), so they cannot pace a fast replay
                    due = t0_wall + i / options.fast_msgs_per_s
                else:
                    due = t0_wall + ns_to_seconds(max(0, m.log_time_ns - lo_ns)) / options.rate
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                pubs[m.topic].publish(m.data)
                counts[m.topic] = counts.get(m.topic, 0) + 1
                if i % 200 == 199:
                    executor.spin_once(timeout_sec=0)
            done += 1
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
