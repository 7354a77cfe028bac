"""What the recorder decides, without ROS: its settings, which topics to record, with which QoS and time.

:class:`RecorderSettings` validates the recorder node's parameters (the error names the
parameter and the value). :class:`RecordingPlan` decides, from the graph as discovery
reports it (topic name -> types, and the QoS the publishers offer), which topics to
subscribe and how:

* every topic (or the configured list), minus ``exclude`` and topics already taken;
  a topic with several types is refused (named), ``plant/state`` last (the plant starts
  when it is matched, the others are matched by then);
* the reader's QoS follows the offer (:func:`reader_profile`): reliable unless a
  publisher is best effort (a reliable reader would not match it), transient local when
  every publisher is (a latched topic's last sample reaches the bag), keep-all history;
* ``log_time`` is the message's header stamp when its type starts with a
  ``std_msgs/Header`` or ``builtin_interfaces/Time`` (simulation time in lockstep runs),
  the receive time otherwise (``time_source: receive`` forces receive time).
"""

from __future__ import annotations

import enum
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from traction_contract import PLANT_STATE
from traction_monitor.bag import BagWriter
from traction_plant.diagnosis import Finding, Level
from traction_plant.errors import ParameterError

DEFAULT_EXCLUDE = ("/rosout", "/parameter_events")


class TimeSource(enum.Enum):
    """Where a recorded message's ``log_time`` comes from."""

    HEADER = "header"
    RECEIVE = "receive"


@dataclass(frozen=True)
class RecorderSettings:
    """The recorder's parameters, validated (``topics`` empty = every topic of the graph)."""

    output: str
    topics: tuple[str, ...] = ()
    exclude: tuple[str, ...] = DEFAULT_EXCLUDE
    time_source: TimeSource = TimeSource.HEADER
    discovery_period_s: float = 0.1
    chunk_size: int = 256 * 1024
    depth: int = 10_000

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
    def from_parameters(cls, values: Mapping[str, Any]) -> RecorderSettings:
        """From the node's parameter values (``time_source``: ``header`` or ``receive``)."""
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
            exclude=tuple(str(t) for t in values["exclude"]),
            time_source=time_source,
            discovery_period_s=numbers[0],
            chunk_size=numbers[1],
            depth=numbers[2],
        )


@dataclass(frozen=True)
class Offer:
    """What one publisher offers (from ``get_publishers_info_by_topic``)."""

    reliable: bool
    transient_local: bool
    depth: int


@dataclass(frozen=True)
class ReaderProfile:
    """The recorder's reader on one topic, and the offer as the bag stores it (``offered_qos_profiles``)."""

    reliable: bool
    transient_local: bool
    depth: int
    offered_depth: int


def reader_profile(offers: Sequence[Offer], depth: int) -> ReaderProfile:
    """The reader that matches every offer and loses nothing it can get: reliable unless a publisher is best
    effort, transient local only when every publisher is (a volatile one would not match), keep-all ``depth``."""
    reliable = all(o.reliable for o in offers)
    latched = bool(offers) and all(o.transient_local for o in offers)
    offered_depth = max((o.depth for o in offers), default=10) or 10
    return ReaderProfile(reliable, latched, depth, offered_depth)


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

    def new_topics(self, graph: Mapping[str, Sequence[str]]) -> list[tuple[str, str | None, str]]:
        """``(topic, type or None, reason)`` for each topic not decided before; ``None`` = refused (the reason
        names it). Marks each as decided; ``plant/state`` comes last."""
        wanted = list(self.settings.topics) or sorted(graph)
        out: list[tuple[str, str | None, str]] = []
        for topic in sorted(wanted, key=PLANT_STATE.matches):
            if topic in self.decided or topic in self.settings.exclude or topic not in graph:
                continue
            types = list(graph[topic])
            if len(types) != 1:
                out.append((topic, None, f"several types {types}"))
            else:
                out.append((topic, types[0], ""))
            self.decided[topic] = out[-1][1]
        return out

    def refuse(self, topic: str) -> None:
        """A topic that could not be recorded after all (its type is not installed)."""
        self.decided[topic] = None


class Recording:
    """One bag being recorded: the file (:class:`~traction_monitor.bag.BagWriter`), the plan, the counts.

    Opening it creates the file (an existing or unwritable path raises :class:`~traction_plant.errors.BagError`
    naming it); :meth:`close` finishes it (idempotent).
    """

    def __init__(self, settings: RecorderSettings) -> None:
        self.settings = settings
        self.plan = RecordingPlan(settings)
        self.bag = BagWriter(settings.output, chunk_size=settings.chunk_size)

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
