"""CPU of ``traction watch`` against a feeder at the graph's rates, in one run on this machine.

A viewer must not disturb the control loop: target <= 10 % of a core at the 5 Hz redraw. One feeder
process publishes what a real-time axle publishes (``/axle1/drive/feedback`` and
``/axle1/estimator/virtual_sensors`` at 1 kHz, ``controller/status`` at 10 Hz, the three histograms and
``/diagnostics`` at 1 Hz); against it, one after the other, each for ``--seconds``:

* ``floor``: a process with the watch's subscriptions (same types and QoS) that never takes a message -
  the DDS receive cost no viewer with these queues can go below;
* ``executor``: every message taken, a callback per message on rclpy's SingleThreadedExecutor, the same
  screen rendered at 5 Hz (a watch that takes every message: 41-57 % of a core);
* ``watch``: ``traction watch --namespace /axle1`` itself, on a 160x50 pseudo-terminal (its real redraw).

Each viewer's CPU (user + system, ``/proc/<pid>/stat``) is sampled every second after a warm-up; printed:
mean, p50 and p95 of the per-second share of one core, and the ratios. Usage:
``python benchmarks/watch.py [--json] [--seconds S] [--rate-hz R]``.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import pty
import select
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path
from typing import Any

import numpy as np
from _timing import process_cpu_s

HERE = Path(__file__).resolve()
TRACTION = str(Path(sys.executable).parent / "traction")
NS = "/axle1"


def feeder(seconds: float) -> None:
    """Publish at the graph's rates for ``seconds`` (a timer per rate, no busy wait)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from traction_msgs.msg import ControllerStatus, DriveFeedback, Histogram, VirtualSensors

    from traction_contract import (
        CONTROL_QOS,
        CONTROLLER_STATUS,
        DIAGNOSTICS,
        DRIVE_FEEDBACK,
        GRADIENT_SPECTRUM,
        LATCHED_QOS,
        LOAD_CYCLES,
        LOAD_SPECTRUM,
        VIRTUAL_SENSORS,
    )

    rclpy.init()
    node = rclpy.create_node("bench_watch_feeder")
    fb_pub = node.create_publisher(DriveFeedback, DRIVE_FEEDBACK.resolve(NS), CONTROL_QOS)
    vs_pub = node.create_publisher(VirtualSensors, VIRTUAL_SENSORS.resolve(NS), CONTROL_QOS)
    st_pub = node.create_publisher(ControllerStatus, CONTROLLER_STATUS.resolve(NS), LATCHED_QOS)
    hists = [
        node.create_publisher(Histogram, h.resolve(NS), LATCHED_QOS)
        for h in (LOAD_SPECTRUM, GRADIENT_SPECTRUM, LOAD_CYCLES)
    ]
    diag_pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS.name, LATCHED_QOS)
    fb, vs = DriveFeedback(), VirtualSensors()
    st = ControllerStatus(scheme=ControllerStatus.SCHEME_VIRTUAL_ABSORBER, tolerance_band_nm=30e3)
    hist = Histogram(unit="N*m", bin_edges=[float(k) * 5e3 for k in range(41)], counts=[float(k) for k in range(40)])
    diags = DiagnosticArray(
        status=[
            DiagnosticStatus(name=f"{NS}/{n}: {n}", message="running", level=b"\x00")
            for n in ("plant", "estimator", "controller", "monitor", "recorder")
        ]
    )
    k = [0]

    def control() -> None:
        k[0] += 1
        fb.step = vs.step = k[0]
        fb.header.stamp.sec, fb.header.stamp.nanosec = divmod(k[0] * 1_000_000, 1_000_000_000)
        fb.motor_speed_rad_s = 300.0
        vs.wheelset_shaft_torque_nm = 20e3 + 5e3 * np.sin(0.4 * k[0])
        fb_pub.publish(fb)
        vs_pub.publish(vs)

    def status() -> None:
        st.step = k[0]
        st.vibration_envelope_nm = 5e3
        st_pub.publish(st)

    def slow() -> None:
        for p in hists:
            p.publish(hist)
        diag_pub.publish(diags)

    node.create_timer(0.001, control)
    node.create_timer(0.1, status)
    node.create_timer(1.0, slow)
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        rclpy.spin_once(node, timeout_sec=0.1)
    print(json.dumps({"published_control_steps": k[0], "seconds": seconds}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def viewer(kind: str, seconds: float, rate_hz: float) -> None:
    """``floor``: the watch's subscriptions, never taken; ``executor``: a callback per message, redraw at 5 Hz."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rich.console import Console
    from traction_msgs.msg import ControllerStatus, DriveFeedback, Histogram, VirtualSensors

    from traction_bringup.watch import FEEDBACK_DEPTH, VIRTUAL_SENSORS_DEPTH, WatchModel, render
    from traction_contract import (
        CONTROLLER_STATUS,
        DIAGNOSTICS,
        DRIVE_FEEDBACK,
        LATCHED_QOS,
        LOAD_SPECTRUM,
        VIRTUAL_SENSORS,
    )

    rclpy.init()
    node = rclpy.create_node(f"bench_watch_{kind}")
    model = WatchModel(namespace=NS)
    # floor: the watch's own queues; executor: a watch that takes every message (a callback for every message)
    depths = (FEEDBACK_DEPTH, VIRTUAL_SENSORS_DEPTH) if kind == "floor" else (1000, 1000)
    fb_qos, feed = (
        QoSProfile(depth=d, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT) for d in depths
    )
    latched = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(DriveFeedback, DRIVE_FEEDBACK.resolve(NS), model.on_feedback, fb_qos)
    node.create_subscription(VirtualSensors, VIRTUAL_SENSORS.resolve(NS), model.on_virtual, feed)
    node.create_subscription(ControllerStatus, CONTROLLER_STATUS.resolve(NS), model.on_status, latched)
    node.create_subscription(
        Histogram, LOAD_SPECTRUM.resolve(NS), lambda m: model.on_histogram("load_spectrum", m), LATCHED_QOS
    )
    node.create_subscription(DiagnosticArray, DIAGNOSTICS.name, model.on_diagnostics, latched)
    t_end = time.monotonic() + seconds
    if kind == "floor":
        while time.monotonic() < t_end:
            time.sleep(0.2)
    else:
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        console = Console(file=open(os.devnull, "w"), force_terminal=True, width=160, height=50)  # noqa: SIM115
        period = 1.0 / rate_hz
        while time.monotonic() < t_end:
            t_next = time.monotonic() + period
            while time.monotonic() < t_next:
                ex.spin_once(timeout_sec=max(0.0, t_next - time.monotonic()))
            console.print(render(model))
    print(json.dumps({"messages": model.messages}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def _measure(proc: subprocess.Popen[Any], warmup_s: float, seconds: float, master: int | None) -> list[float]:
    """Per-second CPU share of one core of ``proc`` after ``warmup_s`` (draining a pty master if given)."""

    def wait(dt: float) -> None:
        t_end = time.monotonic() + dt
        while (left := t_end - time.monotonic()) > 0:
            if master is None:
                time.sleep(left)
                continue
            ready, _, _ = select.select([master], [], [], left)
            if ready:
                try:
                    os.read(master, 1 << 16)
                except OSError:
                    return

    wait(warmup_s)
    shares: list[float] = []
    last_cpu, last_t = process_cpu_s(proc.pid), time.monotonic()
    for _ in range(int(seconds)):
        wait(1.0)
        cpu, t = process_cpu_s(proc.pid), time.monotonic()
        shares.append((cpu - last_cpu) / (t - last_t))
        last_cpu, last_t = cpu, t
    return shares


def run_viewer(kind: str, seconds: float, rate_hz: float, env: dict[str, str]) -> dict[str, float]:
    """One viewer against the running feeder: its CPU share statistics (percent of one core)."""
    warmup_s = 4.0
    total = warmup_s + seconds + 2.0
    master: int | None = None
    if kind == "watch":
        master, slave = pty.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 50, 160, 0, 0))
        cmd = [TRACTION, "watch", "--namespace", NS, "--rate-hz", str(rate_hz), "--duration-s", str(total)]
        proc = subprocess.Popen(cmd, env={**env, "TERM": "xterm-256color"}, stdin=slave, stdout=slave, stderr=slave)
        os.close(slave)
    else:
        cmd = [sys.executable, str(HERE), "--role", kind, "--seconds", str(total), "--rate-hz", str(rate_hz)]
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL)
    try:
        shares = np.array(_measure(proc, warmup_s, seconds, master)) * 100.0
    finally:
        proc.terminate()
        proc.wait(timeout=30)
        if master is not None:
            os.close(master)
    return {
        "cpu_mean_pct": round(float(shares.mean()), 1),
        "cpu_p50_pct": round(float(np.percentile(shares, 50)), 1),
        "cpu_p95_pct": round(float(np.percentile(shares, 95)), 1),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--seconds", type=float, default=20.0, help="measured seconds per viewer (after a 4 s warm-up)")
    ap.add_argument("--rate-hz", type=float, default=5.0, help="redraw rate of the viewers (default 5)")
    ap.add_argument("--role", choices=("feeder", "floor", "executor"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.role == "feeder":
        feeder(args.seconds)
        return 0
    if args.role is not None:
        viewer(args.role, args.seconds, args.rate_hz)
        return 0
    env = {**os.environ, "ROS_DOMAIN_ID": os.environ.get("TRACTION_BENCH_DOMAIN_ID", "73")}
    per_viewer = 4.0 + args.seconds + 4.0
    feed = subprocess.Popen(
        [sys.executable, str(HERE), "--role", "feeder", "--seconds", str(3 * per_viewer + 4.0)],
        env=env,
        stdout=subprocess.PIPE,
        text=True,
    )
    time.sleep(2.0)
    rows: dict[str, Any] = {}
    try:
        for kind in ("floor", "executor", "watch"):
            rows[kind] = run_viewer(kind, args.seconds, args.rate_hz, env)
    finally:
        feed.terminate()
        feed.communicate(timeout=30)
    floor, naive, watch = (rows[k]["cpu_mean_pct"] for k in ("floor", "executor", "watch"))
    rows["ratios"] = {
        "watch_over_executor": round(watch / naive, 3) if naive else None,
        "watch_over_floor": round(watch / floor, 2) if floor else None,
        "watch_above_floor_pct": round(watch - floor, 1),
    }
    rows["target"] = {"watch_cpu_mean_pct_max": 10.0, "met": watch <= 10.0}
    rows["setup"] = {"seconds": args.seconds, "rate_hz": args.rate_hz, "feeder": "1 kHz feedback + virtual sensors"}
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for kind in ("floor", "executor", "watch"):
            r = rows[kind]
            mean, p50, p95 = r["cpu_mean_pct"], r["cpu_p50_pct"], r["cpu_p95_pct"]
            print(f"{kind:10s} CPU mean {mean:5.1f} %  p50 {p50:5.1f} %  p95 {p95:5.1f} % of a core")
        ratios = rows["ratios"]
        print(f"watch / executor {ratios['watch_over_executor']}, watch / floor {ratios['watch_over_floor']}")
        print(f"target <= 10 % of a core: {'met' if rows['target']['met'] else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
