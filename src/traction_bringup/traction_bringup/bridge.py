"""What the live Foxglove bridge decides, without ROS or the SDK: its settings, which topics it serves, at
which rate, which time it gives the viewers, what a viewer may publish, and the log lines it derives.

The node (:mod:`traction_bringup.bridge_node`) subscribes to the graph's topics raw and logs the CDR bytes
as received on one Foxglove channel per topic (message encoding ``cdr``, schema ``ros2msg``: the complete
definition the MCAP recorder writes, so the app decodes ``traction_msgs`` with no plugin). Here:

* :class:`BridgeSettings`: the node's parameters, validated (the error names the parameter and value). The
  bridge listens on the loopback interface unless ``allow_remote`` is given: it serves the drive's live data
  to whoever connects, with no authentication;
* :func:`in_scope`: every topic of the given namespaces (all, if none) and the contract's global ones
  (``/clock``, ``/diagnostics``), or exactly the given topics, minus ``/rosout`` and ``/parameter_events``;
* :class:`Decimator`: with ``max_rate_hz`` > 0, at most one message of a topic per ``1 / max_rate_hz`` of its
  header stamps (simulation time in lockstep runs: the same messages reach the viewer whatever the run's
  speed); with 0, the default, every message;
* :class:`ServerTime`: the viewer's timeline is ``/clock`` in lockstep runs, and the control-rate topics'
  header stamps in real-time runs (which publish no ``/clock``), sent at most every
  :data:`TIME_PERIOD_NS` of that time and never backwards; each message is logged at its header stamp (one
  without a step yet at the latest stamp seen);
* :func:`client_publish_refusal`: the bridge is read-only. With ``allow_client_publish`` a viewer may
  publish, but never onto ``drive/torque_command`` (the controller's alone: the drive takes one publisher
  as its command authority) nor ``/clock`` (the lockstep's one time owner);
* :class:`TransitionLog` and :class:`FindingLog`: the controller's state changes (with their cause) and every
  node's changed findings on ``/diagnostics``, as ``foxglove.Log`` lines on ``/log`` (:data:`LOG`), each
  named by its node.
"""

from __future__ import annotations

import ipaddress
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

from traction_contract import CLOCK, CONTROLLER_STATUS, DIAGNOSTICS, TOPICS, TORQUE_COMMAND
from traction_contract.errors import ParameterError

#: the derived topic: ``foxglove.Log`` lines of every controller's transitions and every node's findings, each
#: line named by its node (``/axle2/controller``: a viewer's log panel filters by axle)
LOG = "/log"
#: never served
DEFAULT_EXCLUDE = ("/rosout", "/parameter_events")
#: the contract's topics outside any namespace (served with every namespace)
GLOBAL_TOPICS = frozenset(t.name for t in TOPICS if not t.relative)
#: the viewer's time is sent at most once per this much of the graph's time, ns (100 Hz)
TIME_PERIOD_NS = 10_000_000
#: the documented rate when ``--max-rate-hz`` is given without a value, Hz
DEFAULT_MAX_RATE_HZ = 200.0

#: the bridge node's parameters: ``name: (default, description)``
PARAMETERS: dict[str, tuple[Any, str]] = {
    "host": ("127.0.0.1", "interface to listen on (another than loopback needs allow_remote)"),
    "port": (8765, "TCP port of the Foxglove WebSocket server (0: any free port)"),
    "allow_remote": (False, "listen on an interface other than loopback (no authentication: anyone may watch)"),
    "namespaces": ([""], "namespaces served, e.g. [/axle1, /axle2] ([''] = every topic of the graph)"),
    "topics": ([""], "topics served, fully qualified ([''] = by namespace)"),
    "exclude": (list(DEFAULT_EXCLUDE), "topics never served"),
    "max_rate_hz": (0.0, "at most this many messages a second per topic, by header stamp (0 = every message)"),
    "allow_client_publish": (False, "let viewers publish (never onto drive/torque_command or /clock)"),
    "backlog": (100_000, "messages queued per client before the oldest is dropped (1 s of an axle is 6000)"),
    "discovery_period_s": (0.2, "how often the graph is searched for new and vanished topics, s"),
}
#: the inclusive range of each numeric parameter
RANGES: dict[str, tuple[float, float]] = {
    "port": (0, 65535),
    "max_rate_hz": (0.0, 1e6),
    "backlog": (1, 10_000_000),
    "discovery_period_s": (0.01, 60.0),
}


def loopback(host: str) -> bool:
    """Whether ``host`` is reachable from this machine only (``localhost``, ``127.0.0.0/8``, ``::1``)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class BridgeSettings:
    """The bridge's parameters, validated (module docstring)."""

    host: str = "127.0.0.1"
    port: int = 8765
    allow_remote: bool = False
    namespaces: tuple[str, ...] = ()
    topics: tuple[str, ...] = ()
    exclude: tuple[str, ...] = DEFAULT_EXCLUDE
    max_rate_hz: float = 0.0
    allow_client_publish: bool = False
    backlog: int = 100_000
    discovery_period_s: float = 0.2

    def __post_init__(self) -> None:
        if not self.host:
            raise ParameterError("parameter host must be an interface address, got ''")
        if not loopback(self.host) and not self.allow_remote:
            raise ParameterError(
                f"parameter host {self.host!r} is reachable from other machines and the bridge has no "
                "authentication: give --allow-remote (parameter allow_remote) to listen there"
            )
        for name, lo, hi in (("port", 0, 65535), ("backlog", 1, 10_000_000)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
                raise ParameterError(f"parameter {name} must be an integer in [{lo}, {hi}], got {value!r}")
        if not (math.isfinite(self.max_rate_hz) and 0.0 <= self.max_rate_hz <= 1e6):
            raise ParameterError(
                f"parameter max_rate_hz must be in [0, 1e6] (0 = every message), got {self.max_rate_hz!r}"
            )
        if not 0.01 <= self.discovery_period_s <= 60.0:
            raise ParameterError(f"parameter discovery_period_s must be in [0.01, 60], got {self.discovery_period_s!r}")
        for name in self.namespaces + self.topics:
            if not name.startswith("/") or name.endswith("/") or "//" in name:
                raise ParameterError(f"parameters namespaces / topics must be fully qualified names, got {name!r}")

    @property
    def remote(self) -> bool:
        """Listening on an interface other machines reach."""
        return not loopback(self.host)

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any]) -> BridgeSettings:
        """From the node's parameter values (``['']`` lists: none)."""
        numeric = ("port", "max_rate_hz", "backlog", "discovery_period_s")
        try:
            port, rate, backlog, period = (
                int(values["port"]),
                float(values["max_rate_hz"]),
                int(values["backlog"]),
                float(values["discovery_period_s"]),
            )
        except (TypeError, ValueError):
            bad = {k: values[k] for k in numeric}
            raise ParameterError(f"bridge parameters {', '.join(numeric)} must be numbers, got {bad}") from None
        return cls(
            host=str(values["host"]),
            port=port,
            allow_remote=bool(values["allow_remote"]),
            namespaces=tuple("/" + str(n).strip("/") for n in values["namespaces"] if str(n).strip("/")),
            topics=tuple(str(t) for t in values["topics"] if t),
            exclude=tuple(str(t) for t in values["exclude"]),
            max_rate_hz=rate,
            allow_client_publish=bool(values["allow_client_publish"]),
            backlog=backlog,
            discovery_period_s=period,
        )

    @property
    def url(self) -> str:
        """``ws://host:port`` as a viewer opens it."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port}"


def in_scope(topic: str, settings: BridgeSettings) -> bool:
    """Whether ``topic`` is served (module docstring)."""
    if topic in settings.exclude:
        return False
    if settings.topics:
        return topic in settings.topics
    if not settings.namespaces:
        return True
    return topic in GLOBAL_TOPICS or any(topic.startswith(f"{ns}/") for ns in settings.namespaces)


def namespace_of(topic: str) -> str:
    """The namespace a contract topic lives in (``/axle1/drive/feedback`` -> ``/axle1``; a global one ->
    ``""``); for another topic, everything before its last segment."""
    for t in TOPICS:
        if t.relative and t.matches(topic):
            return topic[: -len(t.name) - 1]
    return topic.rsplit("/", 1)[0]


@dataclass
class Decimator:
    """At most one message per ``1 / rate_hz`` of header time (``rate_hz`` 0: every message).

    A message without a stamp (0: published before the first step, or no header) always passes.
    """

    rate_hz: float = 0.0
    #: the stamp of the last message passed, ns
    last_ns: int = field(default=-(1 << 62), init=False)

    def __post_init__(self) -> None:
        self._period_ns = round(1e9 / self.rate_hz) if self.rate_hz > 0 else 0

    def due(self, stamp_ns: int | None) -> bool:
        """Whether a message stamped ``stamp_ns`` is forwarded (and becomes the last one passed)."""
        if not self._period_ns or not stamp_ns:
            return True
        # a stamp earlier than the last (a restarted graph, a replay from its start) starts over
        if stamp_ns - self.last_ns < self._period_ns and stamp_ns >= self.last_ns:
            return False
        self.last_ns = stamp_ns
        return True


@dataclass
class ServerTime:
    """The time the viewers' timeline follows (module docstring): :meth:`on_clock` for ``/clock``,
    :meth:`on_stamp` for another topic's header stamp; each returns the time to send, or ``None``."""

    period_ns: int = TIME_PERIOD_NS
    #: a ``/clock`` was seen: header stamps no longer set the time
    clock: bool = False
    #: the last time sent, ns (-1: none)
    sent_ns: int = -1
    #: the latest header stamp seen on any topic, ns
    latest_ns: int = 0

    def log_time_ns(self, stamp_ns: int | None) -> int:
        """A message's log time: its header stamp; a message without one, or stamped 0 (no step yet), at the
        latest stamp seen (0 before any): the viewer's timeline has the graph's one time base."""
        if stamp_ns:
            self.latest_ns = max(self.latest_ns, stamp_ns)
            return stamp_ns
        return self.latest_ns

    def on_clock(self, stamp_ns: int) -> int | None:
        """A ``/clock`` at ``stamp_ns``."""
        self.clock = True
        return self._due(stamp_ns)

    def on_stamp(self, stamp_ns: int | None) -> int | None:
        """Another topic's header stamp (used only while no ``/clock`` has been seen)."""
        if self.clock or not stamp_ns:
            return None
        return self._due(stamp_ns)

    def _due(self, stamp_ns: int) -> int | None:
        if self.sent_ns >= 0 and stamp_ns - self.sent_ns < self.period_ns:
            return None  # also never backwards
        self.sent_ns = stamp_ns
        return stamp_ns


def client_publish_refusal(topic: str, allowed: bool) -> str | None:
    """Why a viewer may not publish on ``topic`` (``None``: it may)."""
    if not allowed:
        return f"{topic}: the bridge is read-only (start it with --allow-client-publish to let viewers publish)"
    if TORQUE_COMMAND.matches(topic):
        return (
            f"{topic}: drive/torque_command is the controller's alone (the drive takes its one publisher as the "
            "command authority); a viewer never publishes it"
        )
    if CLOCK.matches(topic):
        return f"{topic}: /clock has one owner, the lockstep plant; a viewer never publishes it"
    return None


class LogLevel(IntEnum):
    """``foxglove.Log`` levels (the SDK's ``LogLevel`` values)."""

    INFO = 2
    WARNING = 3
    ERROR = 4

    @property
    def foxglove(self) -> str:
        """The name of the SDK's ``foxglove.messages.LogLevel`` member."""
        return self.name.capitalize()


#: ``traction_msgs/ControllerStatus`` state -> name, and the log level of entering it
STATES: dict[int, tuple[str, LogLevel]] = {
    0: ("GO", LogLevel.INFO),
    1: ("PROCEED_WITH_CAUTION", LogLevel.WARNING),
    2: ("STOP", LogLevel.WARNING),
    3: ("FAULT", LogLevel.ERROR),
}


@dataclass(frozen=True)
class LogLine:
    """One derived ``foxglove.Log`` (on :data:`LOG`) from node ``name`` of axle ``namespace``."""

    namespace: str
    name: str
    level: LogLevel
    message: str
    stamp_ns: int

    @property
    def topic(self) -> str:
        """The derived channel it goes to."""
        return LOG


class TransitionLog:
    """The controller's state changes, from its ``controller/status`` messages (one per topic)."""

    def __init__(self) -> None:
        self._state: dict[str, int] = {}

    def observe(self, topic: str, state: int, step: int, cause: str, stamp_ns: int) -> LogLine | None:
        """A status of the controller publishing ``topic``: a line when its state differs from the last one
        seen (the first status seen gives a line too: the state a viewer joins in)."""
        if not CONTROLLER_STATUS.matches(topic):
            return None
        before = self._state.get(topic)
        if before == state:
            return None
        self._state[topic] = state
        name, level = STATES.get(state, (f"state {state}", LogLevel.ERROR))
        was = STATES.get(before, (f"state {before}", LogLevel.ERROR))[0] if before is not None else "start"
        ns = namespace_of(topic)
        text = f"{was} -> {name} at step {step}" + (f": {cause}" if cause else "")
        return LogLine(ns, f"{ns}/controller", level, text, stamp_ns)


class FindingLog:
    """Every node's findings on ``/diagnostics`` whose level or message changed (REP-107 statuses named
    ``<node>: <finding>``)."""

    def __init__(self) -> None:
        self._last: dict[str, tuple[int, str]] = {}

    def observe(self, statuses: Iterable[tuple[str, int, str]], stamp_ns: int) -> list[LogLine]:
        """``(name, level, message)`` of the statuses of one ``DiagnosticArray``: a line for each that is new
        or changed."""
        out: list[LogLine] = []
        for name, level, message in statuses:
            if self._last.get(name) == (level, message):
                continue
            self._last[name] = (level, message)
            node = name.split(":", 1)[0].strip()
            ns = node.rsplit("/", 1)[0] if node.count("/") > 1 else ""
            lvl = LogLevel.ERROR if level >= 2 else LogLevel.WARNING if level == 1 else LogLevel.INFO
            out.append(LogLine(ns, node, lvl, f"{name}: {message}", stamp_ns))
        return out


#: topics whose messages the node decodes for the derived logs
LOGGED_TOPICS = (CONTROLLER_STATUS, DIAGNOSTICS)
