"""Recorder node: every topic of the graph (or a configured list) to one MCAP file.

Subscribes with ``raw=True`` and writes the CDR bytes as received
(:class:`traction_monitor.bag.BagWriter`). ``log_time`` is the message's header
stamp when its type starts with a ``std_msgs/Header`` or a
``builtin_interfaces/Time`` (simulation time in lockstep runs) and the receive
time otherwise (``time_source: receive`` forces receive time for all).
SIGINT or SIGTERM finishes the file; the per-topic counts are printed as one
JSON line on stdout.

Run: ``python -m traction_monitor.recorder_node --ros-args -p output:=bags/run.mcap``.
"""

from __future__ import annotations

import importlib
import sys
import time
from datetime import UTC, datetime
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from traction_contract import LATCHED_QOS, PLANT_STATE, RECORDER_STATUS
from traction_monitor.bag import BagWriter, qos_yaml, stamp_ns_from_cdr
from traction_plant.errors import BagError, ParameterError
from traction_plant.managed import ManagedNode, spin_managed

DEFAULT_EXCLUDE = ["/rosout", "/parameter_events"]


def message_class(type_name: str) -> Any:
    """``pkg/msg/Type`` to the generated Python class."""
    pkg, kind, name = type_name.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError):
        raise BagError(f"message type {type_name} is not installed") from None


class RecorderNode(ManagedNode):
    """Records raw messages of the graph into one bag (a managed node).

    *configure* opens the bag (an unwritable path fails the transition, naming it)
    and starts discovering topics; *activate* starts writing; *cleanup* and
    *shutdown* finish the file. While active it publishes its per-topic counts
    on ``recorder/status`` (latched ``diagnostic_msgs/DiagnosticStatus``, key =
    topic, value = messages written, every 0.1 s) so that a supervisor can wait
    until every message published has been written.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("recorder", **kwargs)
        stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
        self.declare_parameter("output", f"bags/record-{stamp}.mcap")
        self.declare_parameter("topics", [""])
        self.declare_parameter("exclude", DEFAULT_EXCLUDE)
        self.declare_parameter("time_source", "header")
        self.declare_parameter("discovery_period_s", 0.1)
        self.declare_parameter("chunk_size", 256 * 1024)
        self.declare_parameter("depth", 10000)
        self.bag: BagWriter | None = None

    def configure_node(self) -> None:
        output = str(self.get_parameter("output").value)
        self.topics = [t for t in self.get_parameter("topics").value if t]
        self.exclude = set(self.get_parameter("exclude").value)
        self.time_source = str(self.get_parameter("time_source").value)
        if self.time_source not in ("header", "receive"):
            raise ParameterError(f"parameter time_source must be 'header' or 'receive', got {self.time_source!r}")
        period = float(self.get_parameter("discovery_period_s").value)
        if not 0.001 <= period <= 60:
            raise ParameterError(f"parameter discovery_period_s must be in [0.001, 60], got {period!r}")
        self.depth = int(self.get_parameter("depth").value)
        self.bag = BagWriter(output, chunk_size=int(self.get_parameter("chunk_size").value))
        self.get_logger().info(f"recording to {output}")
        self._subs: dict[str, Any] = {}
        self.pub_status = self.create_publisher(DiagnosticStatus, RECORDER_STATUS.name, LATCHED_QOS)
        self.timer(period, self._discover)
        self.timer(0.1, self.publish_status)

    def activate_node(self) -> None:
        self._discover()
        self.publish_status()

    def cleanup_node(self) -> None:
        self.publish_status()
        if self.bag is not None:
            self.bag.close()

    def publish_status(self) -> None:
        """Per-topic counts on ``recorder/status`` (what a supervisor drains against)."""
        bag = self.bag
        if bag is None:
            return
        st = DiagnosticStatus(name=f"{self.get_fully_qualified_name()}: recorder", message=str(bag.path))
        st.level = DiagnosticStatus.OK
        st.values = [KeyValue(key=t, value=str(n)) for t, n in sorted(bag.counts.items())]
        self.pub_status.publish(st)

    def _qos_for(self, topic: str) -> tuple[QoSProfile, str]:
        infos = self.get_publishers_info_by_topic(topic)
        latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
        # keep all: the reader's queue never drops what the recorder has not yet written
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_ALL,
            depth=self.depth,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )
        # the offered profile as rosbag2 stores it: the publishers' own depth
        depth = max((int(i.qos_profile.depth) for i in infos), default=10) or 10
        return qos, qos_yaml(reliable=True, transient_local=latched, depth=depth)

    def _discover(self) -> None:
        bag = self.bag
        if bag is None:
            return
        graph = dict(self.get_topic_names_and_types())
        wanted = self.topics or sorted(graph)
        # plant/state last: the plant starts when it is matched, the others are by then
        wanted = sorted(wanted, key=PLANT_STATE.matches)
        for topic in wanted:
            if topic in self._subs or topic in self.exclude or topic not in graph:
                continue
            types = graph[topic]
            if len(types) != 1:
                self.get_logger().warning(f"not recording {topic}: several types {types}")
                self._subs[topic] = None
                continue
            type_name = types[0]
            try:
                cls = message_class(type_name)
                qos, qos_text = self._qos_for(topic)
                bag.add_topic(topic, type_name, qos_text)
            except BagError as exc:
                self.get_logger().error(f"not recording {topic}: {exc}")
                self._subs[topic] = None
                continue
            fields = list(cls.get_fields_and_field_types().values())
            stamped = (
                self.time_source == "header"
                and bool(fields)
                and fields[0]
                in (
                    "std_msgs/Header",
                    "builtin_interfaces/Time",
                )
            )
            self._subs[topic] = self.subscription(cls, topic, self._writer_for(topic, stamped), qos, raw=True)
            self.get_logger().info(f"recording {topic} [{type_name}]")

    def _writer_for(self, topic: str, stamped: bool) -> Any:
        bag = self.bag
        assert bag is not None

        def write(data: bytes) -> None:
            t = stamp_ns_from_cdr(data) if stamped else None
            bag.write(topic, data, time.time_ns() if t is None else t)

        return write

    def summary(self) -> dict[str, Any]:
        """Per-topic message counts and the output path."""
        if self.bag is None:
            return {"output": "", "counts": {}, "error": self.last_error}
        return {"output": str(self.bag.path), "counts": dict(sorted(self.bag.counts.items()))}


def _finish(node: RecorderNode) -> dict[str, Any]:
    if node.bag is not None:
        node.bag.close()
    return node.summary()


def main(args: list[str] | None = None, signal_exit_code: bool = False) -> int:
    """Entry point of ``python -m traction_monitor.recorder_node`` (and ``traction record``, which exits
    130 / 143 after SIGINT / SIGTERM with the bag finished)."""
    return spin_managed(RecorderNode, "recorder", args, _finish, signal_exit_code=signal_exit_code)


if __name__ == "__main__":
    sys.exit(main())
