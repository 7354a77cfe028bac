"""Bridge node: the running graph, live, over the Foxglove WebSocket protocol (``traction bridge``).

The rclpy and foxglove-sdk adapter of :mod:`traction_bringup.bridge` (what is served, at which rate and
time, what a viewer may publish). A managed node: *configure* starts the SDK's server on an ephemeral
loopback port and the :class:`~traction_bringup.bridge_front.SubprotocolFront` on the operator's host and
port (both subprotocol names); *activate* starts discovering the graph's topics; *cleanup* and *shutdown*
close both. Each topic with a publisher becomes one channel (``cdr``, ``ros2msg`` schema); a topic whose
last publisher goes is unadvertised. A topic is read while a viewer is subscribed to its channel (checked
with the discovery, every ``discovery_period_s``; a latched topic always): a channel nobody watches costs the
graph no reader. Subscriptions are raw: the CDR bytes go to the SDK as received, logged
at their header stamp, and fanned out to the clients by the SDK's own threads. Latched topics (reliable,
transient local) are read transient local, and a client that subscribes to one is sent its last sample at
once (the other subscribers of that channel get it a second time: the SDK has no per-client send).

Run: ``traction bridge`` (or ``python -m traction_bringup.bridge_node --ros-args -p port:=8765``).
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from foxglove.websocket import ServerListener
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import deserialize_message

from traction_bringup.bridge import (
    LOG,
    LOGGED_TOPICS,
    PARAMETERS,
    RANGES,
    BridgeSettings,
    Decimator,
    FindingLog,
    LogLine,
    ServerTime,
    TransitionLog,
    client_publish_refusal,
    in_scope,
)
from traction_bringup.bridge_front import CURRENT, LEGACY, SubprotocolFront
from traction_contract import CLOCK, CONTROLLER_STATUS, find
from traction_contract.cdr import stamp_ns_from_cdr
from traction_contract.errors import BagError, TractionError
from traction_contract.qos import ReaderProfile, offers_of, reader_profile, reader_qos
from traction_runtime.findings import Finding, Level
from traction_runtime.follow import NO_EVENT_HANDLERS
from traction_runtime.lifecycle import ManagedNode
from traction_runtime.spin import spin_managed


@dataclass
class Served:
    """One topic served: its channel, its reader and what went through."""

    channel: Any
    #: the message class and QoS of its reader (created while a viewer is subscribed)
    reader: tuple[Any, QoSProfile]
    latched: bool
    decimator: Decimator
    #: the ROS subscription, while it is read
    subscription: Any = None
    forwarded: int = 0
    decimated: int = 0
    #: a latched topic's last sample and its stamp (sent to a client that subscribes later)
    last: tuple[bytes, int] | None = None


@dataclass
class BridgeSession:
    """What the bridge serves (the node's core state): the servers, the channels, the counts."""

    settings: BridgeSettings
    server: Any
    front: SubprotocolFront
    served: dict[str, Served] = field(default_factory=dict)
    #: derived ``foxglove.Log`` channels by topic (:data:`~traction_bringup.bridge.LOG`)
    logs: dict[str, Any] = field(default_factory=dict)
    time: ServerTime = field(default_factory=ServerTime)
    transitions: TransitionLog = field(default_factory=TransitionLog)
    findings_log: FindingLog = field(default_factory=FindingLog)
    #: every client-publish attempt refused: ``topic: reason``
    refused: list[str] = field(default_factory=list)
    #: topics a client advertised and was allowed to publish -> ROS publisher
    client_publishers: dict[tuple[int, int], Any] = field(default_factory=dict)
    #: topics whose type is not installed here (logged once)
    unservable: set[str] = field(default_factory=set)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def findings(self) -> list[Finding]:
        """One finding: where it serves, and how much."""
        return [
            Finding(
                "bridge",
                Level.OK,
                f"serving {len(self.served)} topics on {self.settings.url} to {len(self.front.served)} clients",
                {"url": self.settings.url, "clients": len(self.front.served)},
            )
        ]

    def summary(self) -> dict[str, Any]:
        """The exit summary: the URL, the clients by subprotocol, and per topic what was forwarded."""
        return {
            "url": self.settings.url,
            "clients": list(self.front.served),
            "forwarded": {t: s.forwarded for t, s in sorted(self.served.items())},
            "decimated": {t: s.decimated for t, s in sorted(self.served.items()) if s.decimated},
            "refused_client_publish": list(self.refused),
        }

    def close(self) -> None:
        """Stop both servers (idempotent)."""
        self.front.stop()
        self.server.stop()


def viewer_reader_qos(topic: str, infos: Any) -> QoSProfile:
    """The bridge's reader of ``topic`` whose publishers are ``infos`` (``get_publishers_info_by_topic``): the
    compatible-reader rule (:func:`traction_contract.qos.reader_profile`: reliable unless a publisher is best
    effort), transient local with depth 1 only for a latched topic whose every publisher is (its last sample
    waits for the next viewer), else volatile, keep last 10 000 (a viewer wants the live stream, not the writers'
    10 s of history)."""
    offered = reader_profile(offers_of(infos), 10_000)
    contract = find(topic)
    latched = offered.transient_local and (contract is None or contract.latched)
    return reader_qos(ReaderProfile(offered.reliable, latched, 1 if latched else 10_000, 0), keep_all=False)


class BridgeNode(ManagedNode[BridgeSession]):
    """Serves the graph's topics to Foxglove viewers (module docstring)."""

    UNCONFIGURED_SUMMARY: ClassVar[Mapping[str, object]] = {"url": "", "forwarded": {}}

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("bridge", **kwargs)
        self.declare_table(PARAMETERS, RANGES)

    def configure_node(self) -> None:
        import foxglove
        from foxglove import Capability

        settings = BridgeSettings.from_parameters(self.values_of(PARAMETERS))
        capabilities = [Capability.Time] + ([Capability.ClientPublish] if settings.allow_client_publish else [])
        server = foxglove.start_server(
            name=f"traction bridge {self.get_fully_qualified_name()}",
            host="127.0.0.1",
            port=0,
            capabilities=capabilities,
            supported_encodings=["cdr"],
            server_listener=_Listener(self),
            message_backlog_size=settings.backlog,
        )
        front = SubprotocolFront(settings.host, settings.port, server.port)
        try:
            port = front.start()
        except TractionError:
            server.stop()
            raise
        if settings.port == 0:
            settings = BridgeSettings(**{**settings.__dict__, "port": port})
        from foxglove.channels import LogChannel

        self.session = BridgeSession(settings, server, front)
        self.session.logs[LOG] = LogChannel(LOG)  # advertised from the start: a viewer subscribes before a line
        if settings.remote:
            self.get_logger().warning(
                f"listening on {settings.host}: every machine that reaches it can watch the drive live "
                "(the bridge has no authentication)"
            )
        self.get_logger().info(f"serving {settings.url} (subprotocols {CURRENT} and {LEGACY})")
        self.timer(settings.discovery_period_s, self._discover)

    def activate_node(self) -> None:
        self._discover()

    def cleanup_node(self) -> None:
        self.at_exit()

    def at_exit(self) -> None:
        if self.session is not None:
            self.session.close()

    # --- discovery -----------------------------------------------------------------------------
    def _discover(self) -> None:
        from foxglove import Channel, Schema

        from traction_monitor.bag import message_class, message_definition

        s = self.configured_session
        graph = dict(self.get_topic_names_and_types())
        own = f"{self.get_fully_qualified_name()}/"
        for topic, types in sorted(graph.items()):
            if topic in s.served or topic in s.unservable or topic.startswith(own) or len(types) != 1:
                continue
            if not in_scope(topic, s.settings):
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue  # seen through its subscribers only: wait for the offer
            try:
                cls = message_class(types[0])
                schema = Schema(name=types[0], encoding="ros2msg", data=message_definition(types[0]).encode())
            except BagError as exc:
                self.get_logger().error(f"not serving {topic}: {exc}")
                s.unservable.add(topic)
                continue
            qos = viewer_reader_qos(topic, infos)
            latched = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
            channel = Channel(topic, message_encoding="cdr", schema=schema)
            s.served[topic] = Served(channel, (cls, qos), latched, Decimator(s.settings.max_rate_hz))
            self.get_logger().info(f"serving {topic} [{types[0]}]")
        for topic, served in list(s.served.items()):
            if topic in graph and self.count_publishers(topic) > 0:
                self._read(topic, served)
                continue
            if served.subscription is not None:
                self.destroy_subscription(served.subscription)
            served.channel.close()  # unadvertised to every client
            del s.served[topic]
            self.get_logger().info(f"{topic} has no publisher any more: unadvertised")

    def _read(self, topic: str, served: Served) -> None:
        """Read ``topic`` while a viewer is subscribed to it (a latched topic always: its last sample waits for
        the next viewer); a topic nobody watches costs the graph no reader."""
        log = self.configured_session.logs[LOG]
        derived = any(t.matches(topic) for t in LOGGED_TOPICS)
        wanted = served.latched or served.channel.has_sinks() or (derived and log.has_sinks())
        if wanted and served.subscription is None:
            cls, qos = served.reader
            served.subscription = self.create_subscription(
                cls, topic, self._forward(topic, served, cls), qos, raw=True, event_callbacks=NO_EVENT_HANDLERS
            )
        elif not wanted and served.subscription is not None:
            self.destroy_subscription(served.subscription)
            served.subscription = None

    def _forward(self, topic: str, served: Served, cls: Any) -> Any:
        s = self.configured_session
        decimator, server, log = served.decimator, s.server, served.channel.base.log  # the SDK's own, no wrapper
        clock = CLOCK.matches(topic)
        derived = any(t.matches(topic) for t in LOGGED_TOPICS)
        every = s.settings.max_rate_hz == 0

        def forward(data: bytes) -> None:
            stamp = stamp_ns_from_cdr(data)
            if not every and not decimator.due(stamp):
                served.decimated += 1
                return
            log_time = s.time.log_time_ns(stamp)
            log(data, log_time, None)
            served.forwarded += 1
            if served.latched:
                served.last = (data, log_time)
            now = s.time.on_clock(stamp or 0) if clock else s.time.on_stamp(stamp)
            if now is not None:
                server.broadcast_time(now)
            if derived:
                self._derive(topic, deserialize_message(data, cls), log_time)

        return forward

    def _derive(self, topic: str, msg: Any, stamp_ns: int) -> None:
        s = self.configured_session
        if CONTROLLER_STATUS.matches(topic):
            line = s.transitions.observe(topic, int(msg.state), int(msg.step), str(msg.transition_cause), stamp_ns)
            lines = [line] if line is not None else []
        else:
            lines = s.findings_log.observe(((st.name, _level(st.level), st.message) for st in msg.status), stamp_ns)
        for line in lines:
            self._log_line(line)

    def _log_line(self, line: LogLine) -> None:
        from foxglove.messages import Log, LogLevel, Timestamp

        channel = self.configured_session.logs[line.topic]
        sec, nsec = divmod(line.stamp_ns, 1_000_000_000)
        channel.log(
            Log(
                timestamp=Timestamp(sec, nsec),
                level=getattr(LogLevel, line.level.foxglove),
                message=line.message,
                name=line.name,
            ),
            log_time=line.stamp_ns,
        )

    # --- viewers' requests (called on the SDK's threads) ----------------------------------------
    def on_subscribe(self, topic: str) -> None:
        served = self.configured_session.served.get(topic)
        if served is not None and served.latched and served.last is not None:
            data, log_time = served.last
            served.channel.log(data, log_time=log_time)

    def on_client_advertise(self, client_id: int, channel: Any) -> None:
        from traction_monitor.bag import message_class

        s = self.configured_session
        reason = client_publish_refusal(channel.topic, s.settings.allow_client_publish)
        if reason is None and channel.encoding != "cdr":
            reason = f"{channel.topic}: encoding {channel.encoding!r} (the bridge publishes cdr only)"
        if reason is None:
            try:
                cls = message_class(channel.schema_name)
            except BagError as exc:
                reason = f"{channel.topic}: {exc}"
        if reason is not None:
            with s.lock:
                s.refused.append(reason)
            self.get_logger().warning(f"client {client_id}: refused: {reason}")
            self._status(reason)
            return
        with s.lock:
            s.client_publishers[(client_id, channel.id)] = self.create_publisher(cls, channel.topic, 10)
        self.get_logger().info(f"client {client_id} publishes {channel.topic}")

    def on_message_data(self, client_id: int, channel_id: int, data: bytes) -> None:
        publisher = self.configured_session.client_publishers.get((client_id, channel_id))
        if publisher is not None:
            publisher.publish(data)

    def _status(self, message: str) -> None:
        from foxglove import StatusLevel

        self.configured_session.server.publish_status(message, StatusLevel.Error)


def _level(level: bytes | int) -> int:
    """``DiagnosticStatus.level`` (rclpy gives a one-byte ``bytes``) as an integer."""
    return level[0] if isinstance(level, bytes) else int(level)


class _Listener(ServerListener):
    """The SDK's ``ServerListener``: forwards to the node (the SDK calls it on its own threads); the other
    requests keep the protocol's defaults (ignored: no services, parameters or playback are offered)."""

    def __init__(self, node: BridgeNode) -> None:
        self.node = node

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.node.on_subscribe(channel.topic)

    def on_client_advertise(self, client: Any, channel: Any) -> None:
        self.node.on_client_advertise(int(client.id), channel)

    def on_message_data(self, client: Any, client_channel_id: int, data: bytes) -> None:
        self.node.on_message_data(int(client.id), int(client_channel_id), data)


def main(args: list[str] | None = None, signal_exit_code: bool = False) -> int:
    """Entry point of ``python -m traction_bringup.bridge_node`` (and ``traction bridge``)."""
    return spin_managed(BridgeNode, "bridge", args, signal_exit_code=signal_exit_code)


if __name__ == "__main__":
    sys.exit(main())
