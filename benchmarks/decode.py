"""A control-rate reader's cost in the executor, by who builds its messages.

One process, rclpy's EventsExecutor (the nodes' default): a publisher of ``drive/feedback`` messages and
``--readers`` subscriptions on it, all of one kind; each round publishes one message and spins until every
reader has run its callback. Kinds: ``rclpy`` (typed: rclpy builds a ``DriveFeedback`` per reader),
``cdr`` (raw bytes through ``traction_contract.cdr.FlatDecoder``, what ``ManagedNode.follow(decode=Decode.CDR)``
does), ``scalars`` (the same without the header, ``Decode.SCALARS``) and ``raw`` (the bytes, nothing read: the
floor). Rows: p50 / p99 per round in microseconds, per reader above the ``--readers 0`` round (publish alone),
and the ratio to ``raw``; the kinds are interleaved over ``--repeats`` blocks so that the machine's drift hits
each alike. Also the decoder alone against ``rclpy.serialization.deserialize_message``.
Usage: ``python benchmarks/decode.py [--json] [--rounds N] [--readers N] [--repeats N]``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import timeit
from typing import Any

import numpy as np

KINDS = ("rclpy", "cdr", "scalars", "raw")


def rounds_us(kind: str, readers: int, rounds: int) -> np.ndarray:
    """Publish -> every reader's callback, ``rounds`` times, microseconds each (after 200 unmeasured)."""
    import rclpy
    from rclpy.experimental.events_executor import EventsExecutor
    from traction_msgs.msg import DriveFeedback

    from traction_contract import CONTROL_QOS, INPUT_QOS
    from traction_contract.cdr import FlatDecoder

    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("bench_decode", context=context)
        executor = EventsExecutor(context=context)
        executor.add_node(node)
        got = [0]

        def count(_: Any) -> None:
            got[0] += 1

        def callback() -> Any:
            if kind in ("cdr", "scalars"):
                decode = FlatDecoder(DriveFeedback, "drive/feedback", header=kind == "cdr")
                return lambda data: count(decode(data))
            return count

        pub = node.create_publisher(DriveFeedback, "bench/feedback", CONTROL_QOS)
        for _ in range(readers):
            node.create_subscription(DriveFeedback, "bench/feedback", callback(), INPUT_QOS, raw=kind != "rclpy")
        deadline = time.monotonic() + 30.0
        while pub.get_subscription_count() < readers and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        msg = DriveFeedback(motor_speed_rad_s=100.0, electromagnetic_torque_nm=-2.0e3)
        out = np.empty(rounds)
        for k in range(-200, rounds):
            t0 = time.perf_counter_ns()
            msg.step = k + 200
            pub.publish(msg)
            want = got[0] + readers
            while got[0] < want:
                executor.spin_once(timeout_sec=1.0)
            if k >= 0:
                out[k] = (time.perf_counter_ns() - t0) / 1e3
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    return out


def decoder_alone_us() -> dict[str, float]:
    """One ``drive/feedback`` sample: FlatDecoder (with and without the header) against rclpy's deserialiser."""
    from rclpy.serialization import deserialize_message, serialize_message
    from traction_msgs.msg import DriveFeedback

    from traction_contract.cdr import FlatDecoder

    data = serialize_message(DriveFeedback(step=12345, motor_speed_rad_s=100.0))
    n = 20000
    decode, scalars = FlatDecoder(DriveFeedback), FlatDecoder(DriveFeedback, header=False)
    return {
        "flat_decoder_us": 1e6 * timeit.timeit(lambda: decode(data), number=n) / n,
        "flat_decoder_scalars_us": 1e6 * timeit.timeit(lambda: scalars(data), number=n) / n,
        "deserialize_message_us": 1e6 * timeit.timeit(lambda: deserialize_message(data, DriveFeedback), number=n) / n,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--rounds", type=int, default=2000)
    ap.add_argument("--readers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    from traction_bringup.processes import ros_isolation_env

    os.environ.update(ros_isolation_env())  # a private domain: nothing else on the topic
    runs: dict[str, list[np.ndarray]] = {k: [] for k in ("publish_alone", *KINDS)}
    for _ in range(args.repeats):
        runs["publish_alone"].append(rounds_us("raw", 0, args.rounds))
        for kind in KINDS:
            runs[kind].append(rounds_us(kind, args.readers, args.rounds))
    alone = float(np.median(np.concatenate(runs["publish_alone"])))
    out: dict[str, Any] = {"readers": args.readers, "publish_alone_p50_us": alone}
    print(f"publish with no reader: p50 {alone:.1f} us")
    raw = float(np.median(np.concatenate(runs["raw"])))
    for kind in KINDS:
        t = np.concatenate(runs[kind])
        p50 = float(np.median(t))
        out[kind] = row = {
            "p50_us": p50,
            "p99_us": float(np.percentile(t, 99)),
            "per_reader_us": (p50 - alone) / args.readers,
            "over_raw": (p50 - alone) / (raw - alone),
        }
        print(
            f"{kind:8s} {args.readers} readers: p50 {p50:6.1f} us, p99 {row['p99_us']:6.1f} us, "
            f"{row['per_reader_us']:5.1f} us per reader ({row['over_raw']:.2f}x raw)"
        )
    out["decoder_alone"] = alone_row = decoder_alone_us()
    print(
        "decoder alone: FlatDecoder {flat_decoder_us:.2f} us ({flat_decoder_scalars_us:.2f} us without the header), "
        "rclpy deserialize_message {deserialize_message_us:.2f} us".format(**alone_row)
    )
    if args.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
