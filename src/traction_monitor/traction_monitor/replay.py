"""Replay a bag onto the graph: raw CDR bytes, in log-time order, with ``/clock`` from the bag.

Testers drive a fresh estimator, controller or monitor from recorded plant
topics. ``rate`` paces the replay on the recorded log times (1.0 = original
timing); ``fast`` ignores the recorded timing and publishes in order at
``fast_msgs_per_s`` (10 000 by default, what a Python subscriber reliably
takes into its queue), which is what a lockstep recording needs for an
exact, deterministic re-run of the passive nodes. The replay ends once every
reader has acknowledged every message. Publishers are reliable with a queue
of ``depth`` messages, transient-local like the graph's writers.

A controller is no passive reader: it answers each ``drive/feedback`` step with
a ``drive/torque_command``, and one that takes longer per step than the replay
gives it lets its input queue overflow (reliable KEEP_LAST readers drop the
oldest samples). So when another node publishes the command topic of a replayed
``drive/feedback`` topic, a fast replay is **paced by its reply**, as the
lockstep plant is: the messages of the next step wait until the controller has
answered the last feedback published (bounded by ``reply_timeout_s``). The
bag's own commands on that topic are left out (two command sources), and the
result counts the steps answered and names the unanswered ones
(:class:`ReplayResult`); after ``REPLY_GIVE_UP`` timeouts in a row, or when
the controller leaves, the replay stops waiting for it and says so.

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
[--topics T ...] [--remap FROM:=TO ...] [--namespace NS] [--wait-for-node N ...] [--wait-readers S]
[--reply-timeout S]``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from traction_contract import find
from traction_contract.cdr import step_from_cdr
from traction_contract.errors import BagError, ParameterError
from traction_contract.topics import DRIVE_FEEDBACK, TORQUE_COMMAND
from traction_monitor.bag import BagIndex, BagMessage, index_bag, message_class, read_messages
from traction_runtime.authority import Endpoint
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
    #: nodes (``monitor`` or ``/axle1/monitor``) that must read a replayed topic before the replay starts
    #: (``--wait-for-node``), awaited as the first reader is
    wait_for_nodes: Sequence[str] = ()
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
    #: ``fast``: the longest wait for a controller's answer to one feedback step (``--reply-timeout``), s
    reply_timeout_s: float = 2.0

    def __post_init__(self) -> None:
        if not self.fast and not (0 < self.rate <= 1000):
            raise ParameterError(f"--rate must be in (0, 1000], got {self.rate!r}")
        require_positive("--start-s", self.start_s, allow_zero=True)
        if not math.isnan(self.end_s) and not (math.isfinite(self.end_s) and self.end_s > self.start_s):
            raise ParameterError(f"--end-s must be finite and > --start-s ({self.start_s!r}), got {self.end_s!r}")
        require_positive("--wait-readers", self.wait_readers_s, allow_zero=True)
        require_positive("--reply-timeout", self.reply_timeout_s)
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


#: a fast replay stops waiting for a controller that has not answered this many feedback steps in a row
REPLY_GIVE_UP = 3


@dataclass
class Replies:
    """A controller's answers to one replayed ``drive/feedback`` topic (a fast replay paced by them)."""

    feedback_topic: str
    command_topic: str
    answered: int = 0
    unanswered: list[int] = field(default_factory=list)
    #: why the replay stopped waiting for this controller ("" while it paces)
    gave_up: str = ""
    pending_step: int | None = None
    pending_log_ns: int = 0
    reply_seen: bool = False
    misses_in_a_row: int = 0

    def sent(self, step: int, log_time_ns: int) -> None:
        """Feedback ``step`` (recorded at ``log_time_ns``) was published: its answer is awaited."""
        self.pending_step, self.pending_log_ns, self.reply_seen = step, log_time_ns, False

    def on_command(self, data: bytes) -> None:
        """A ``drive/torque_command`` (raw CDR): the answer to the pending step, if it is that step's."""
        if self.pending_step is not None and step_from_cdr(data, self.command_topic) == self.pending_step:
            self.reply_seen = True

    def summary(self) -> dict[str, Any]:
        """``{"feedback_topic", "answered", "unanswered" (the first 100 steps), "unanswered_count", "gave_up"}``."""
        return {
            "feedback_topic": self.feedback_topic,
            "answered": self.answered,
            "unanswered_count": len(self.unanswered),
            "unanswered": self.unanswered[:100],
            "gave_up": self.gave_up,
        }


@dataclass
class ReplayResult:
    """What a replay published, and, paced by a controller's reply, what it answered."""

    counts: dict[str, int]
    #: command topic -> its controller's answers (``fast`` with a controller on the graph only)
    replies: dict[str, Replies] = field(default_factory=dict)

    @property
    def lossless(self) -> bool:
        """Every paced feedback step was answered."""
        return all(not r.unanswered for r in self.replies.values())

    def summary(self) -> dict[str, Any]:
        """``{"replayed": counts}``, and ``"answered_by_controller"`` by command topic when paced."""
        out: dict[str, Any] = {"replayed": self.counts}
        if self.replies:
            out["answered_by_controller"] = {t: r.summary() for t, r in sorted(self.replies.items())}
        return out


def _command_topic(feedback_target: str) -> str:
    """The command topic that answers a (resolved) ``drive/feedback`` topic: the same namespace."""
    return feedback_target[: -len(DRIVE_FEEDBACK.name)] + TORQUE_COMMAND.name


def _foreign_publishers(node: Any, topic: str) -> list[str]:
    """The fully-qualified names of the nodes other than ``node`` that publish ``topic``
    (:func:`traction_runtime.follow.endpoints_of`)."""
    from traction_runtime.follow import endpoints_of

    me = node.get_fully_qualified_name()
    return [e.node for e in endpoints_of(node, topic) if e.node != me]


#: how long a fast replay waits for a feedback reader to show a command publisher (discovery announces a
#: node's writers apart from its readers) before it takes it for a passive reader, s
CONTROLLER_DISCOVERY_S = 2.0


def _readers_known(node: Any, replies: dict[str, Replies], pubs: dict[str, Any], first_seen: dict[str, float]) -> bool:
    """Whether the controllers among the readers can be told. A node is announced piecemeal (its readers of
    ``/clock`` or ``drive/info`` may be matched before its feedback reader, its writers later): every node
    reading a replayed topic must either publish a command topic and read that feedback (a controller), or
    have been seen for :data:`CONTROLLER_DISCOVERY_S` (``first_seen``: monotonic s, by node)."""
    now = time.monotonic()
    readers = {
        Endpoint.qualified_name(info)
        for pub in pubs.values()
        for info in node.get_subscriptions_info_by_topic(pub.topic_name)
    }
    readers.discard(node.get_fully_qualified_name())
    controllers = {command: set(_foreign_publishers(node, command)) for command in replies}
    for reader in readers:
        answering = [c for c, who in controllers.items() if reader in who]
        if answering and all(pubs[replies[c].feedback_topic].get_subscription_count() > 0 for c in answering):
            continue
        if now - first_seen.setdefault(reader, now) < CONTROLLER_DISCOVERY_S:
            return False
    return True


def _matched_others(pub: Any, replies: dict[str, Replies]) -> int:
    """The readers matched on ``pub`` but the replay's own command reader."""
    return int(pub.get_subscription_count()) - (pub.topic_name in replies)


def _unmatched(node: Any, pubs: dict[str, Any], replies: dict[str, Replies]) -> list[str]:
    """The replayed topics on which the graph lists more readers (the replay's own command readers aside)
    than are matched to the replay's writer."""
    own = node.get_fully_qualified_name()
    out = []
    for topic, pub in pubs.items():
        listed = sum(
            1 for info in node.get_subscriptions_info_by_topic(pub.topic_name) if Endpoint.qualified_name(info) != own
        )
        if _matched_others(pub, replies) < listed:
            out.append(topic)
    return sorted(out)


def _await_listed_readers(
    node: Any, executor: Any, pubs: dict[str, Any], replies: dict[str, Replies], timeout_s: float
) -> None:
    """Spin (up to ``timeout_s``) until every reader the graph lists on a replayed topic is matched; warn if not."""
    deadline = time.monotonic() + timeout_s
    while (late := _unmatched(node, pubs, replies)) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
    if late:
        node.get_logger().warning(f"listed readers still unmatched after {timeout_s:g} s: {', '.join(late)}")


def _nodes_missing(node: Any, names: Sequence[str], pubs: dict[str, Any]) -> list[str]:
    """The ``names`` (``monitor`` or ``/ns/monitor``) of no node with a reader of a replayed topic."""
    readers: set[str] = set()
    for pub in pubs.values():
        for info in node.get_subscriptions_info_by_topic(pub.topic_name):
            readers.update({info.node_name, Endpoint.qualified_name(info)})
    return [n for n in names if n not in readers]


def _await_reply(replies: Replies, executor: Any, timeout_s: float, node: Any) -> None:
    """Spin until the controller answered ``replies.pending_step`` or ``timeout_s`` passed; book the outcome."""
    step = replies.pending_step
    if step is None:
        return
    deadline = time.monotonic() + timeout_s
    while not replies.reply_seen and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=min(0.01, max(0.0, deadline - time.monotonic())))
    replies.pending_step = None
    if replies.reply_seen:
        replies.answered += 1
        replies.misses_in_a_row = 0
        return
    replies.unanswered.append(step)
    replies.misses_in_a_row += 1
    log = node.get_logger()
    log.warning(f"{replies.command_topic}: no answer to step {step} of {replies.feedback_topic} within {timeout_s:g} s")
    if not _foreign_publishers(node, replies.command_topic):
        replies.gave_up = f"the controller left at step {step}"
    elif replies.misses_in_a_row >= REPLY_GIVE_UP:
        replies.gave_up = f"{REPLY_GIVE_UP} steps in a row unanswered, the last {step}"
    if replies.gave_up:
        log.warning(f"{replies.command_topic}: no longer paced by its reply: {replies.gave_up}")


def replay(node: Any, bag: str | Path, options: ReplayOptions) -> ReplayResult:
    """Publish the bag's messages through ``node``; returns the per-topic counts (over every pass) and, for a
    fast replay paced by a controller (module docstring), its answers.

    Waits (bounded) until a replayed topic has ``wait_for_subscribers`` matched
    readers and every node of ``wait_for_nodes`` reads one, then until every
    reader the graph lists on a replayed topic is matched, then publishes; the
    end waits again for late-listed readers before their acknowledgements. A
    truncated bag raises :class:`BagError` before anything is published, unless
    ``options.recover``.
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
    # a fast replay's controllers: a command reader per replayed feedback topic (matched while readers are
    # awaited; whether a controller publishes there is decided once discovery has settled)
    replies: dict[str, Replies] = {}
    reply_subs: list[Any] = []
    if options.fast:
        from traction_msgs.msg import TorqueCommand

        reply_qos = QoSProfile(depth=options.depth, reliability=ReliabilityPolicy.RELIABLE)
        for topic in sorted(selected):
            if find(topic) is DRIVE_FEEDBACK:
                command = _command_topic(target_topic(topic, options))
                r = Replies(topic, command)
                replies[command] = r
                reply_subs.append(node.create_subscription(TorqueCommand, command, r.on_command, reply_qos, raw=True))
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        # wait (bounded) until some replayed topic has a matched reader (and every --wait-for-node is in the
        # graph), let discovery settle, then until every reader the graph lists on a replayed topic is matched:
        # a reader matched only after the replay ended (its transient-local history leaves with this process)
        # once left a fresh monitor with 0 of 2501 samples, the test's own /clock reader having matched first
        need = options.wait_for_subscribers
        log = node.get_logger()

        def nobody() -> bool:
            """Fewer than ``need`` readers matched on every replayed topic."""
            return bool(need) and not any(_matched_others(p, replies) >= need for p in pubs.values())

        def ready() -> bool:
            return not nobody() and not _nodes_missing(node, options.wait_for_nodes, pubs)

        if not ready():
            log.info(
                f"waiting up to {options.wait_readers_s:g} s for {need} reader(s) of any of "
                f"{', '.join(target_topic(t, options) for t in sorted(selected))}"
                + (f" and for node(s) {', '.join(options.wait_for_nodes)}" if options.wait_for_nodes else "")
            )
            deadline = time.monotonic() + options.wait_readers_s
            while not ready():
                if time.monotonic() > deadline:
                    missing, alone = _nodes_missing(node, options.wait_for_nodes, pubs), nobody()
                    why = [f"no reader of node(s) {', '.join(missing)}"] if missing else []
                    why += ["no reader matched any replayed topic"] if alone else []
                    log.warning(
                        f"{'; '.join(why)} within {options.wait_readers_s:g} s (--wait-readers): "
                        + ("replaying to nobody" if alone else "replaying anyway")
                    )
                    break
                executor.spin_once(timeout_sec=0.02)
        settle = time.monotonic() + 0.5
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.02)
        _await_listed_readers(node, executor, pubs, replies, options.wait_readers_s)
        # a node is announced piecemeal: a reader that does not show itself as a controller (command publisher
        # and feedback reader) is given CONTROLLER_DISCOVERY_S before it is taken for a passive reader
        deadline = time.monotonic() + options.wait_readers_s + CONTROLLER_DISCOVERY_S
        first_seen: dict[str, float] = {}
        while replies and not _readers_known(node, replies, pubs, first_seen) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        paced = _pacing(node, replies, pubs, selected, options)
        by_feedback = {r.feedback_topic: r for r in paced.values()}
        counts: dict[str, int] = {}
        done = 0
        while options.passes == 0 or done < options.passes:
            t0_wall = time.monotonic()
            for i, m in enumerate(_window(bag, options, selected, lo_ns, hi_ns)):
                if m.topic not in pubs:
                    continue  # a paced controller's command topic: the controller answers, not the bag
                for r in paced.values():  # a later step waits for the controller's answer to the last feedback
                    if r.pending_step is not None and m.log_time_ns > r.pending_log_ns and not r.gave_up:
                        _await_reply(r, executor, options.reply_timeout_s, node)
                if options.fast:
                    # paced at fast_msgs_per_s: acknowledgements arrive only with the DDS
                    # heartbeats (seconds apart), so they cannot pace a fast replay
                    due = t0_wall + i / options.fast_msgs_per_s
                else:
                    due = t0_wall + ns_to_seconds(max(0, m.log_time_ns - lo_ns)) / options.rate
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                answered_by = by_feedback.get(m.topic)
                if answered_by is not None and not answered_by.gave_up:
                    answered_by.sent(step_from_cdr(m.data, m.topic), m.log_time_ns)
                pubs[m.topic].publish(m.data)
                counts[m.topic] = counts.get(m.topic, 0) + 1
                if i % 200 == 199:
                    executor.spin_once(timeout_sec=0)
            for r in paced.values():
                if not r.gave_up:
                    _await_reply(r, executor, options.reply_timeout_s, node)
            done += 1
        _await_listed_readers(node, executor, pubs, replies, options.match_timeout_s)
        unacked = [t for t, p in pubs.items() if not p.wait_for_all_acked(Duration(seconds=options.match_timeout_s))]
        if unacked:
            node.get_logger().warning(f"not acknowledged by every matched reader: {', '.join(sorted(unacked))}")
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        for r in paced.values():
            if r.unanswered:
                log.warning(
                    f"{r.command_topic}: {len(r.unanswered)} of {r.answered + len(r.unanswered)} feedback steps "
                    f"unanswered (first {r.unanswered[0]})"
                )
        return ReplayResult(counts, paced)
    finally:
        for sub in reply_subs:
            node.destroy_subscription(sub)
        executor.remove_node(node)
        executor.shutdown()


def _pacing(
    node: Any, replies: dict[str, Replies], pubs: dict[str, Any], selected: set[str], options: ReplayOptions
) -> dict[str, Replies]:
    """The command topics a fast replay is paced on: those another node publishes. The bag's own messages on
    them are left out (their publisher destroyed): the controller is the command source."""
    paced = {}
    for command, r in replies.items():
        controllers = _foreign_publishers(node, command)
        if not controllers:
            continue
        paced[command] = r
        for topic in sorted(selected):
            if topic in pubs and target_topic(topic, options) == command:
                node.destroy_publisher(pubs.pop(topic))
                node.get_logger().info(f"{topic}: not replayed, {', '.join(controllers)} answers on {command}")
        node.get_logger().info(f"--fast paced by the reply of {', '.join(controllers)} on {command}")
    return paced
