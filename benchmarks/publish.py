"""The writer's cost of one ``publish`` to readers in other processes, per QoS (the contract's CPU floor).

Three reader processes subscribe to three topics; this process publishes ``TorqueCommand`` on each, one
message every 0.5 ms, and times every ``publish`` call (the caller's thread: rclpy's conversion, the CDR
serialisation and Fast DDS's delivery to each matched reader). Rows: the contract's control-rate writer
(reliable, transient local, keep last 10 000), reliable volatile depth 100, and best effort (the baseline):
p50 / p99 in microseconds and the ratio to the best-effort p50. Run it with other ``RMW_FASTRTPS_*`` /
``FASTDDS_BUILTIN_TRANSPORTS`` settings to compare them. Usage:
``python benchmarks/publish.py [--json] [--messages N] [--readers N]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from typing import Any

import numpy as np

TOPICS = ("control", "reliable", "best_effort")


def _qos(kind: str) -> Any:
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from traction_contract import CONTROL_QOS, INPUT_QOS

    return {
        "control": (CONTROL_QOS, INPUT_QOS),
        "reliable": (QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE),) * 2,
        "best_effort": (QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT),) * 2,
    }[kind]


def reader(seconds: float) -> None:
    """Subscribe to every topic and take what comes, for ``seconds``."""
    import rclpy
    from traction_msgs.msg import TorqueCommand

    from traction_runtime.executor import make_executor

    rclpy.init()
    node = rclpy.create_node(f"bench_publish_reader_{os.getpid()}")
    for kind in TOPICS:
        node.create_subscription(TorqueCommand, f"/bench/publish/{kind}", lambda _m: None, _qos(kind)[1])
    ex = make_executor()
    ex.add_node(node)
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        ex.spin_once(timeout_sec=0.1)
    rclpy.try_shutdown()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--messages", type=int, default=4000)
    ap.add_argument("--readers", type=int, default=3)
    ap.add_argument("--role", choices=("reader",), help=argparse.SUPPRESS)
    ap.add_argument("--seconds", type=float, default=0.0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.role == "reader":
        reader(args.seconds)
        return 0
    import rclpy
    from traction_msgs.msg import TorqueCommand

    env = {**os.environ, "ROS_DOMAIN_ID": os.environ.get("TRACTION_BENCH_DOMAIN_ID", "74")}
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.update(env)
    seconds = 20.0 + 3 * args.messages * 0.0006
    readers = [
        subprocess.Popen([sys.executable, __file__, "--role", "reader", "--seconds", str(seconds)], env=env)
        for _ in range(args.readers)
    ]
    rclpy.init()
    node = rclpy.create_node("bench_publish_writer")
    pubs = {k: node.create_publisher(TorqueCommand, f"/bench/publish/{k}", _qos(k)[0]) for k in TOPICS}
    deadline = time.monotonic() + 30.0
    while any(p.get_subscription_count() < args.readers for p in pubs.values()) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    time.sleep(1.0)
    msg = TorqueCommand()
    rows: dict[str, Any] = {}
    try:
        for kind, pub in pubs.items():
            times = np.empty(args.messages)
            for k in range(args.messages):
                msg.step = k
                t0 = time.perf_counter_ns()
                pub.publish(msg)
                times[k] = (time.perf_counter_ns() - t0) / 1e3
                time.sleep(0.0005)
            rows[kind] = {
                "p50_us": round(float(np.percentile(times, 50)), 1),
                "p99_us": round(float(np.percentile(times, 99)), 1),
                "readers": pub.get_subscription_count(),
            }
    finally:
        for r in readers:
            r.kill()
            r.wait(10)
        rclpy.try_shutdown()
    base = rows["best_effort"]["p50_us"]
    for row in rows.values():
        row["p50_over_best_effort"] = round(row["p50_us"] / base, 2)
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for kind, row in rows.items():
            print(
                f"{kind:12s} publish to {row['readers']} readers: p50 {row['p50_us']:6.1f} us, "
                f"p99 {row['p99_us']:7.1f} us, {row['p50_over_best_effort']:.2f}x best effort"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
