"""The bridge benchmark's floor: a process that reads every topic of the graph raw, as the bridge does (the same
QoS rule, the same executor, niced 10), and does nothing with the bytes. What any rclpy bridge pays before it
forwards a message. Stops on SIGINT or when its parent exits; prints its counts as one JSON line.

Usage: ``python benchmarks/_raw_reader.py``.
"""

from __future__ import annotations

import json
import os
import signal
import sys
from typing import Any

import rclpy

from traction_bringup.bridge_node import viewer_reader_qos
from traction_monitor.bag import message_class
from traction_runtime.executor import make_executor
from traction_runtime.follow import NO_EVENT_HANDLERS


def main() -> int:
    os.nice(10)
    rclpy.init()
    node = rclpy.create_node("bench_raw_reader")
    ex = make_executor()
    ex.add_node(node)
    counts: dict[str, int] = {}
    subs: dict[str, Any] = {}
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    parent = os.getppid()

    def discover() -> None:
        for topic, types in node.get_topic_names_and_types():
            infos = node.get_publishers_info_by_topic(topic)
            if topic in subs or len(types) != 1 or not infos or topic in ("/rosout", "/parameter_events"):
                continue
            qos = viewer_reader_qos(topic, infos)  # the bridge's own reader
            counts[topic] = 0

            def count(_data: bytes, topic: str = topic) -> None:
                counts[topic] += 1

            subs[topic] = node.create_subscription(
                message_class(types[0]), topic, count, qos, raw=True, event_callbacks=NO_EVENT_HANDLERS
            )

    node.create_timer(0.2, discover)
    while not stop and os.getppid() == parent:
        ex.spin_once(timeout_sec=0.1)
    print(json.dumps({"counts": counts}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
