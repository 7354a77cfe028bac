"""Recorder node: every topic of the graph (or a configured list) to one MCAP file; the rclpy adapter of
:class:`traction_monitor.recording.Recording` (which topics, which QoS, which time: :mod:`traction_monitor.recording`).

Subscribes with ``raw=True`` and writes the CDR bytes as received (:class:`traction_monitor.bag.BagWriter`).
SIGINT or SIGTERM finishes the file; the per-topic counts are printed as one JSON line on stdout.
Run: ``python -m traction_monitor.recorder_node --ros-args -p output:=bags/run.mcap``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping
from datetime import UTC, datetime
from typing import Any, ClassVar

from diagnostic_msgs.msg import DiagnosticStatus

from traction_contract import LATCHED_QOS, RECORDER_STATUS, convert
from traction_contract.cdr import stamp_ns_from_cdr
from traction_contract.errors import BagError
from traction_contract.qos import ReaderProfile, offers_of, reader_qos
from traction_monitor.bag import message_class, qos_yaml
from traction_monitor.recording import (
    PARAMETERS,
    RANGES,
    LogClock,
    RecorderSettings,
    Recording,
    header_stamped,
    offered_depth,
    reader_profile,
)
from traction_runtime.follow import NO_EVENT_HANDLERS
from traction_runtime.lifecycle import ManagedNode
from traction_runtime.spin import spin_managed


class RecorderNode(ManagedNode[Recording]):
    """Records raw messages of the graph into one bag (a managed node): *configure* opens the bag (an existing
    or unwritable path fails the transition, naming it) and starts discovering topics; *activate* starts writing;
    *cleanup* and *shutdown* finish the file. ``recorder/status`` (latched ``diagnostic_msgs/DiagnosticStatus``,
    key = topic, value = messages written, every 0.1 s) lets a supervisor wait until every message is written."""

    UNCONFIGURED_SUMMARY: ClassVar[Mapping[str, object]] = {"output": "", "counts": {}}

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("recorder", **kwargs)
        self.declare_table(PARAMETERS, RANGES)

    def configure_node(self) -> None:
        values = self.values_of(PARAMETERS)
        values["output"] = values["output"] or f"bags/record-{datetime.now(UTC):%Y%m%dT%H%M%SZ}.mcap"
        self.session = Recording(RecorderSettings.from_parameters(values, self.get_namespace()))
        self._subs: dict[str, tuple[Any, Any, bool, int]] = {}
        self.get_logger().info(f"recording to {self.configured_session.bag.path}")
        self.pub_status = self.create_publisher(DiagnosticStatus, RECORDER_STATUS.name, LATCHED_QOS)
        self.timer(self.configured_session.settings.discovery_period_s, self._discover)
        self.timer(0.1, self.publish_status)
        self.create_diagnostics()
        # every log time, and the health's stamp, on the bag's one time base (simulation time in a simulated run)
        self._log_clock = LogClock(self.configured_session.settings.time_source)
        self.timer(1.0, lambda: self.publish_health(convert.stamp(self._log_clock.latest_stamp_ns)), active_only=False)

    def activate_node(self) -> None:
        self._discover()
        self.publish_status()

    def cleanup_node(self) -> None:
        self.publish_status()
        self.at_exit()

    def at_exit(self) -> None:
        if self.session is not None:
            self.session.close()

    def draining(self) -> bool:
        """Still writing what was received before the stop signal (the count grew since the last call)."""
        total = 0 if self.session is None else sum(self.session.bag.counts.values())
        grew, self._drained = total > getattr(self, "_drained", -1), total
        return grew

    def publish_status(self) -> None:
        """Per-topic counts on ``recorder/status`` (what a supervisor drains against)."""
        if self.session is not None:
            f = self.session.findings()[0]
            name = f"{self.get_fully_qualified_name()}: {f.name}"
            self.pub_status.publish(convert.diagnostic_status(name, bytes([int(f.level)]), f.message, f.values))

    def _subscribe(self, topic: str, cls: Any, p: ReaderProfile, stamped: bool) -> Any:
        self.configured_session.plan.subscribed(topic, p)
        writer = self._writer_for(topic, stamped)  # re-subscribed from a callback: no QoS event handlers
        return self.subscription(cls, topic, writer, reader_qos(p), raw=True, event_callbacks=NO_EVENT_HANDLERS)

    def _discover(self) -> None:
        s = self.configured_session
        graph = dict(self.get_topic_names_and_types())
        for topic, type_name, reason in s.plan.new_topics(graph, lambda t: self.count_publishers(t) > 0):
            try:
                if type_name is None:
                    raise BagError(reason)
                cls = message_class(type_name)
                p = reader_profile(offers_of(self.get_publishers_info_by_topic(topic)), s.settings.depth)
                depth = offered_depth(topic, p.offered_depth, p.transient_local)
                s.bag.add_topic(topic, type_name, qos_yaml(p.reliable, p.transient_local, depth))
            except BagError as exc:
                self.get_logger().error(f"not recording {topic}: {exc}")
                s.plan.refuse(topic)
                continue
            stamped = header_stamped(cls.get_fields_and_field_types().values(), s.settings.time_source)
            self._subs[topic] = (self._subscribe(topic, cls, p, stamped), cls, stamped, self.count_publishers(topic))
            self.get_logger().info(f"recording {topic} [{type_name}]")
        for topic, (sub, cls, stamped, publishers) in list(self._subs.items()):
            if (n := self.count_publishers(topic)) == publishers:
                continue
            self._subs[topic] = (sub, cls, stamped, n)
            if (q := s.plan.adapt(topic, offers_of(self.get_publishers_info_by_topic(topic)))) is not None:
                self._subs[topic] = (self._subscribe(topic, cls, q, stamped), cls, stamped, n)  # it offers less
                self.destroy_subscription(sub)  # after the new reader exists: nothing lost in between
                self.get_logger().warning(f"{topic}: a publisher offers less; re-subscribed {q}")

    def _writer_for(self, topic: str, stamped: bool) -> Callable[[bytes], None]:
        bag, clock = self.configured_session.bag, self._log_clock

        def write(data: bytes) -> None:
            log_time_ns = clock.log_time_ns(stamp_ns_from_cdr(data) if stamped else None, time.time_ns())
            if log_time_ns is None:
                bag.hold(topic, data)  # counted now, written once the time base is known
                return
            if bag.held:
                bag.release(clock.held_log_time_ns)
            bag.write(topic, data, log_time_ns)

        return write


def main(args: list[str] | None = None, signal_exit_code: bool = False) -> int:
    """Entry point of ``python -m traction_monitor.recorder_node`` (and ``traction record``, which exits
    130 / 143 after SIGINT / SIGTERM with the bag finished)."""
    return spin_managed(RecorderNode, "recorder", args, signal_exit_code=signal_exit_code)


if __name__ == "__main__":
    sys.exit(main())
