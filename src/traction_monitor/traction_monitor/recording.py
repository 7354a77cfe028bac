"""What the recorder decides, without ROS: its settings, which topics to record, with which QoS and time.

:class:`RecorderSettings` validates the recorder node's parameters (the error names the
parameter and the value). :class:`RecordingPlan` decides, from the graph as discovery
reports it (topic name -> types, and the QoS the publishers offer), which topics to
subscribe and how:

* every topic (or the configured list), minus ``exclude`` and topics already taken; a
  recorder in a namespace (``/axle1``) takes that namespace's topics and the contract's
  global ones (``/clock``, ``/diagnostics``) only; a topic with several types is refused
  (named), ``plant/state`` last (the plant starts when it is matched, the others are
  matched by then);
* a topic is taken once it has a publisher (a topic seen through its subscribers only,
  ``drive/info`` before the plant, would get a reader of the wrong durability);
* the reader's QoS follows the offer (:func:`reader_profile`): reliable unless a
  publisher is best effort (a reliable reader would not match it), transient local when
  every publisher is (a latched topic's last sample reaches the bag), keep-all history;
  when a later publisher offers less (best effort, volatile), :meth:`RecordingPlan.adapt`
  gives the reader that matches it and the node re-subscribes (new reader first, so
  nothing is lost; a sample may be written twice in the changeover, as rosbag2 does);
* ``log_time`` (:class:`LogClock`) is the message's header stamp when its type starts with a
  ``std_msgs/Header`` or ``builtin_interfaces/Time`` (simulation time in simulated runs); a
  message without one (the recorder's own ``recorder/status``, a lifecycle transition event)
  is logged at the latest stamp written so far, so that a bag has one time base whatever
  it holds (one stamped 0 or unstamped before the first later stamp waits for the time base:
  :class:`LogClock`); ``time_source: receive`` logs every message at its receive time.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from traction_contract import CONTROL_QOS, LATCHED_QOS, PLANT_STATE, TOPICS, find
from traction_contract.errors import ParameterError
from traction_contract.qos import Offer, ReaderProfile, reader_profile
from traction_monitor.bag import BagWriter
from traction_runtime.findings import Finding, Level

DEFAULT_EXCLUDE = ("/rosout", "/parameter_events")
#: the contract's topics outside any namespace (recorded by a namespaced recorder too)
GLOBAL_TOPICS = frozenset(t.name for t in TOPICS if not t.relative)


#: the recorder node's parameters: ``name: (default, description)``
PARAMETERS: dict[str, tuple[Any, str]] = {
    "output": ("", "the MCAP file to write (refused if it exists; '' = bags/record-<UTC>.mcap)"),
    "topics": ([""], "topics to record (fully qualified; [''] = every topic of the graph)"),
    "exclude": (list(DEFAULT_EXCLUDE), "topics never recorded"),
    "time_source": ("header", "log_time: 'header' (the message's stamp, if it has one) or 'receive'"),
    "discovery_period_s": (0.1, "how often the graph is searched for new topics, s"),
    "chunk_size": (256 * 1024, "MCAP chunk size, bytes"),
    "depth": (10_000, "the reader's queue depth per topic (keep all)"),
    "provenance_file": (
        "",
        "a YAML file of what produced the run (traction run writes it): written into the bag "
        "as its 'traction' metadata record and attachments ('' = none)",
    ),
}
#: the inclusive range of each numeric parameter (declared as the ROS range; :class:`RecorderSettings` checks)
RANGES: dict[str, tuple[float, float]] = {
    "discovery_period_s": (0.001, 60.0),
    "chunk_size": (1024, 1 << 30),
    "depth": (1, 1_000_000),
}


class TimeSource(enum.Enum):
    """Where a recorded message's ``log_time`` comes from."""

    HEADER = "header"
    RECEIVE = "receive"


@dataclass(frozen=True)
class RecorderSettings:
    """The recorder's parameters, validated (``topics`` empty = every topic of the graph)."""

    output: str
    topics: tuple[str, ...] = ()
    #: the recorder's namespace: with no ``topics``, only topics under it and the contract's global ones
    namespace: str = "/"
    exclude: tuple[str, ...] = DEFAULT_EXCLUDE
    time_source: TimeSource = TimeSource.HEADER
    discovery_period_s: float = 0.1
    chunk_size: int = 256 * 1024
    depth: int = 10_000
    #: what produced the run (:mod:`traction_monitor.provenance`), '' for none
    provenance_file: str = ""

    def __post_init__(self) -> None:
        if not self.output:
            raise ParameterError("parameter output must be a file path, got ''")
        if not 0.001 <= self.discovery_period_s <= 60:
            raise ParameterError(
                f"parameter discovery_period_s must be in [0.001, 60], got {self.discovery_period_s!r}"
            )
        if not 1024 <= self.chunk_size <= 1 << 30:
            raise ParameterError(f"parameter chunk_size must be in [1024, 2**30] bytes, got {self.chunk_size!r}")
        if not 1 <= self.depth <= 1_000_000:
            raise ParameterError(f"parameter depth must be in [1, 1000000], got {self.depth!r}")

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any], namespace: str = "/") -> RecorderSettings:
        """From the node's parameter values (``time_source``: ``header`` or ``receive``) and its namespace."""
        source = str(values["time_source"])
        try:
            time_source = TimeSource(source)
        except ValueError:
            raise ParameterError(f"parameter time_source must be 'header' or 'receive', got {source!r}") from None
        try:
            numbers = (float(values["discovery_period_s"]), int(values["chunk_size"]), int(values["depth"]))
        except (TypeError, ValueError):
            bad = {k: values[k] for k in ("discovery_period_s", "chunk_size", "depth")}
            raise ParameterError(
                f"parameters discovery_period_s, chunk_size, depth must be numbers, got {bad}"
            ) from None
        return cls(
            output=str(values["output"]),
            topics=tuple(str(t) for t in values["topics"] if t),
            namespace=namespace or "/",
            exclude=tuple(str(t) for t in values["exclude"]),
            time_source=time_source,
            discovery_period_s=numbers[0],
            chunk_size=numbers[1],
            depth=numbers[2],
            provenance_file=str(values.get("provenance_file", "")),
        )


def offered_depth(topic: str, discovered: int, transient_local: bool) -> int:
    """The history depth the bag records as offered: discovery's when it knows it, else the contract's for the
    topic (``LATCHED_QOS`` 1, ``CONTROL_QOS`` 10 000: discovery reports depth 0 for these writers, and a bag
    that says 10 would be replayed with the wrong history), else rosbag2's default 10."""
    if discovered > 0:
        return discovered
    contract = find(topic)
    if contract is not None:
        return int(LATCHED_QOS.depth if contract.latched else CONTROL_QOS.depth)
    return 1 if transient_local else 10


#: header stamps from here on are wall-clock time (10**18 ns after the epoch: September 2001): a graph on wall time
#: (an external drive stamping with its clock); below it, simulation time, which starts at 0
WALL_CLOCK_NS = 10**18


class LogClock:
    """The log time of each recorded message: one time base per bag (module docstring).

    A message stamped 0 (published before the graph's first step: the estimator's start-up
    ``reduced_model``, the first ``controller/status``) or without a header, before any message stamped
    later than 0, waits (:meth:`log_time_ns` returns ``None``: the caller holds it): once the first later
    stamp comes, it is logged at 0 if that stamp is simulation time (the graph's start) and at that first
    stamp if it is wall-clock time (:data:`WALL_CLOCK_NS`) - never at 0 beside wall-clock stamps.

    Parameters
    ----------
    source
        ``HEADER``: a stamped message at its stamp, one without a header at the latest stamp written so far;
        ``RECEIVE``: every message at its receive time.
    """

    def __init__(self, source: TimeSource) -> None:
        self.source = source
        #: the latest header stamp written, ns
        self.latest_stamp_ns = 0

    @property
    def wall_clock(self) -> bool:
        """The graph's stamps are wall-clock time."""
        return self.latest_stamp_ns >= WALL_CLOCK_NS

    @property
    def held_log_time_ns(self) -> int:
        """Where the held messages go once the time base is known: 0 (simulation time), else the first stamp."""
        return self.latest_stamp_ns if self.wall_clock else 0

    def log_time_ns(self, stamp_ns: int | None, receive_ns: int) -> int | None:
        """The log time of a message with header stamp ``stamp_ns`` (``None``: it has none) received at
        ``receive_ns``; ``None`` while the time base is not known (the message is to be held)."""
        if self.source is TimeSource.RECEIVE:
            return receive_ns
        if not stamp_ns:  # no header, or a stamp of 0: no step yet
            if self.latest_stamp_ns == 0:
                return None
            return self.latest_stamp_ns if stamp_ns is None or self.wall_clock else 0
        self.latest_stamp_ns = max(self.latest_stamp_ns, stamp_ns)
        return stamp_ns


def header_stamped(field_types: Iterable[str], time_source: TimeSource) -> bool:
    """Whether messages of a type with these field types (in order) are logged at their header stamp."""
    first = next(iter(field_types), None)
    return time_source is TimeSource.HEADER and first in ("std_msgs/Header", "builtin_interfaces/Time")


class RecordingPlan:
    """Which discovered topics to record (module docstring); remembers what it decided."""

    def __init__(self, settings: RecorderSettings) -> None:
        self.settings = settings
        #: topic -> type recorded, or ``None`` if refused
        self.decided: dict[str, str | None] = {}
        #: topic -> the reader it is recorded with
        self.readers: dict[str, ReaderProfile] = {}

    def in_scope(self, topic: str) -> bool:
        """Recorded without a topic list: under the recorder's namespace, or a global contract topic."""
        ns = self.settings.namespace.rstrip("/")
        return not ns or topic.startswith(f"{ns}/") or topic in GLOBAL_TOPICS

    def new_topics(
        self, graph: Mapping[str, Sequence[str]], has_publisher: Callable[[str], bool] = lambda _t: True
    ) -> list[tuple[str, str | None, str]]:
        """``(topic, type or None, reason)`` for each topic not decided before that has a publisher;
        ``None`` = refused (the reason names it). Marks each as decided; ``plant/state`` comes last."""
        wanted = list(self.settings.topics) or [t for t in sorted(graph) if self.in_scope(t)]
        out: list[tuple[str, str | None, str]] = []
        for topic in sorted(wanted, key=PLANT_STATE.matches):
            if topic in self.decided or topic in self.settings.exclude or topic not in graph:
                continue
            if not has_publisher(topic):
                continue  # seen through its subscribers only: wait for the offer
            types = list(graph[topic])
            if len(types) != 1:
                out.append((topic, None, f"several types {types}"))
            else:
                out.append((topic, types[0], ""))
            self.decided[topic] = out[-1][1]
        return out

    def subscribed(self, topic: str, profile: ReaderProfile) -> None:
        """The node subscribed ``topic`` with ``profile``."""
        self.readers[topic] = profile

    def adapt(self, topic: str, offers: Sequence[Offer]) -> ReaderProfile | None:
        """The reader to re-subscribe with when ``topic``'s publishers now offer less than its reader needs (a
        best-effort publisher for a reliable reader, a volatile one for a transient-local reader); else ``None``."""
        current = self.readers.get(topic)
        if current is None or not offers:
            return None
        needed = reader_profile(offers, self.settings.depth)
        return needed if current.asks_more_than(needed) else None

    def refuse(self, topic: str) -> None:
        """A topic that could not be recorded after all (its type is not installed)."""
        self.decided[topic] = None


class Recording:
    """One bag being recorded: the file (:class:`~traction_monitor.bag.BagWriter`), the plan, the counts.

    Opening it creates the file (an existing or unwritable path raises :class:`~traction_contract.errors.BagError`
    naming it); :meth:`close` finishes it (idempotent).
    """

    def __init__(self, settings: RecorderSettings) -> None:
        from traction_monitor.provenance import load_provenance_file

        self.settings = settings
        self.plan = RecordingPlan(settings)
        # read before the file is created: a bad provenance file leaves no bag behind
        provenance = load_provenance_file(settings.provenance_file) if settings.provenance_file else None
        self.bag = BagWriter(settings.output, chunk_size=settings.chunk_size)
        if provenance is not None:
            self.bag.add_provenance(provenance)

    def findings(self) -> list[Finding]:
        """``recorder/status``: the bag's path and the messages written per topic (what a supervisor drains
        against)."""
        counts = {t: n for t, n in sorted(self.bag.counts.items())}
        return [Finding("recorder", Level.OK, str(self.bag.path), counts)]

    def summary(self) -> dict[str, Any]:
        """The output path and the per-topic counts."""
        return {"output": str(self.bag.path), "counts": dict(sorted(self.bag.counts.items()))}

    def close(self) -> None:
        """Finish the file (summary, index, footer)."""
        self.bag.close()
