"""The graph's message skeleton, with no work in it: one role per process (benchmarks/graph.py, ``skeleton``).

Each role has exactly the publishers, subscriptions, message types and QoS of
the node it stands for on the lockstep contract (docs/design.md, *The contract*) and
does nothing else: the plant publishes ``/clock``, ``plant/state``,
``vehicle/speed`` and ``drive/feedback`` of step k (in the plant node's order)
and waits for ``drive/torque_command`` of step k; the controller answers a
feedback once it has the speed of the same step; the estimator answers every
feedback with ``estimator/virtual_sensors``; the monitor takes ``plant/state``
and the virtual sensors; the recorder takes every control-rate topic raw (as
the recorder node does), without writing. Every reader takes the raw bytes and
reads only the ``step`` from them (the cheapest read rclpy offers: the nodes
themselves read raw or through ``traction_contract.cdr.FlatDecoder``).
Whatever a real node computes comes on top, so the skeleton's real-time factor
bounds what any implementation of the contract in rclpy reaches with this
process layout on this machine.

The ``echo`` role is the ping-pong partner of ``ping_pong`` (the smallest node
that does what the controller does on the contract: one command per feedback,
same ``step``), so the round trip through it is the middleware floor.

``$SKELETON_WORK_US`` (default 0): CPU time each process spends once a step on top, spun on the thread's own
CPU clock (``time.thread_time``, so a preemption does not shorten it), where its node's step work lies: the
controller's feedback, the estimator's feedback, the monitor's virtual sensors, the real-time plant's tick.
It stands in for a graph's own work (``benchmarks/graph.py``'s *loaded floor*: the messages with the CPU
the graph's nodes spend), never a wait.

``plant_rt`` is the plant in real time (a 1 ms wall-clock timer, as ``--realtime``): it also prints the
latency from publishing a step's feedback to receiving its command (p50, p99, the share within 2 ms).
``drive_rt`` is an external drive in real time (``RealTimeDrive``: ``examples/minimal_drive.py``'s topics, and
its latency counted from before its publish calls, as that drive counts it).

``vehicle`` is ``traction_plant.vehicle_node``'s skeleton with every axle's controller, estimator and monitor
(under ``/axle<i>``) and the vehicle's recorder on its executor: the ``vehicle_embedded`` graph
(``python _skeleton_node.py vehicle STEPS AXLES``). ``vehicle_group`` is the same under group axle control,
the ``vehicle_group_embedded`` graph (``python _skeleton_node.py vehicle_group STEPS AXLES GROUPS``): each
axle's ``plant/state`` and monitor under ``/axle<i>``, each inverter group's ``vehicle/speed``,
``drive/feedback``, command and controller under ``/group<g>`` (consecutive axles per group: the pairing
changes no message), no estimator.

Usage: ``python _skeleton_node.py ROLE[+ROLE...] [STEPS]``; roles joined by ``+`` are
composed in one process on one executor (a graph file's process: ``controller+estimator``
is the onboard control unit; ``plant+controller+estimator+monitor+recorder`` the embedded graph).
The plant prints ``{"steps": N, "wall_s": ..., "cpu_s": ...}``
(first to last step; ``cpu_s`` its own process's CPU over them) and exits; the others run
until SIGINT. The executor is ``$TRACTION_EXECUTOR`` (``single`` | ``events``).
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from traction_msgs.msg import (
    DriveFeedback,
    DriveTrainState,
    TorqueCommand,
    VehicleSpeed,
    VehicleTraction,
    VirtualSensors,
)

from traction_contract import COMMAND_SUB_QOS, CONTROL_QOS, INPUT_QOS
from traction_contract.cdr import step_from_cdr
from traction_plant.lockstep import CommandLatency
from traction_runtime.executor import make_executor

#: CPU time spent once a step on top of the messages, s (``$SKELETON_WORK_US``)
WORK_S = float(os.environ.get("SKELETON_WORK_US", "0")) * 1e-6


def _work() -> None:
    """Spend :data:`WORK_S` of this thread's CPU time (the stand-in for a node's step work)."""
    if WORK_S > 0.0:
        end = time.thread_time() + WORK_S
        while time.thread_time() < end:
            pass


#: The recorder's control-rate topics (the latched ones carry no per-step load).
RECORDED = (
    ("/clock", Clock),
    ("drive/feedback", DriveFeedback),
    ("drive/torque_command", TorqueCommand),
    ("vehicle/speed", VehicleSpeed),
    ("plant/state", DriveTrainState),
    ("estimator/virtual_sensors", VirtualSensors),
)


class Plant(Node):
    """Lockstep driver: step k's four topics out, step k's command in."""

    def __init__(self, steps: int) -> None:
        super().__init__("skeleton_plant")
        self.steps = steps
        self.k = -1
        self.t_first = self.t_last = self.cpu_first = self.cpu_last = 0.0
        self.done = False
        self.pub_clock = self.create_publisher(Clock, "/clock", CONTROL_QOS)
        self.pub_state = self.create_publisher(DriveTrainState, "plant/state", CONTROL_QOS)
        self.pub_speed = self.create_publisher(VehicleSpeed, "vehicle/speed", CONTROL_QOS)
        self.pub_feedback = self.create_publisher(DriveFeedback, "drive/feedback", CONTROL_QOS)
        self.create_subscription(TorqueCommand, "drive/torque_command", self._on_command, COMMAND_SUB_QOS, raw=True)
        self.inertias = [0.0] * 10  # the branched drive's ten inertias, nine shafts
        self.shafts = [0.0] * 9

    def ready(self) -> bool:
        """Every reader of the contract has matched (controller, estimator, monitor, recorder)."""
        return (
            self.pub_feedback.get_subscription_count() >= 3
            and self.pub_state.get_subscription_count() >= 2
            and self.pub_speed.get_subscription_count() >= 2
            and self.pub_clock.get_subscription_count() >= 1
            and self.count_publishers("drive/torque_command") >= 1
            and self.count_subscribers("estimator/virtual_sensors") >= 2
        )

    #: ``/clock`` paces lockstep only; the real-time drive publishes none (as the plant node)
    publishes_clock = True

    def publish_step(self) -> None:
        self.k += 1
        k = self.k
        if self.publishes_clock:
            self.pub_clock.publish(Clock())
        state = DriveTrainState(step=k)
        state.inertia_speeds_rad_s = self.inertias
        state.shaft_torques_nm = self.shafts
        self.pub_state.publish(state)
        self.pub_speed.publish(VehicleSpeed(header=state.header, step=k, speed_m_s=10.0))
        self.pub_feedback.publish(DriveFeedback(header=state.header, step=k, motor_speed_rad_s=100.0))

    def _on_command(self, data: bytes) -> None:
        if step_from_cdr(data) != self.k or self.done:
            return
        if self.k == 0:
            self.t_first, self.cpu_first = time.perf_counter(), time.process_time()
        if self.k == self.steps:
            self.t_last, self.cpu_last = time.perf_counter(), time.process_time()
            self.done = True
            return
        self.publish_step()


class RealTimePlant(Plant):
    """The plant on a wall-clock timer (``--realtime``): step k's three topics every period, whatever came back;
    the latency from publishing step k's feedback to receiving step k's command, at the plant, measured as the
    plant node measures it (:class:`traction_plant.lockstep.CommandLatency`), so the floor and the graph's
    rows compare like with like."""

    publishes_clock = False

    def __init__(self, steps: int) -> None:
        super().__init__(steps)
        self.latency_meter = CommandLatency()
        self.timer = None

    def start(self) -> None:
        """First step now, then one per millisecond."""
        self.t_first, self.cpu_first = time.perf_counter(), time.process_time()
        self._tick()
        self.timer = self.create_timer(1e-3, self._tick)

    def _tick(self) -> None:
        if self.k >= self.steps:
            if not self.done:
                self.t_last, self.cpu_last = time.perf_counter(), time.process_time()
                self.done = True
            return
        self._send()
        _work()

    def _send(self) -> None:
        """Step k+1's topics out, its time sent recorded (after the publish calls, as the plant node does)."""
        self.publish_step()
        self.latency_meter.sent(self.k, time.monotonic())

    def _on_command(self, data: bytes) -> None:
        self.latency_meter.answered(step_from_cdr(data), time.monotonic())

    def latency(self) -> dict[str, float]:
        """Feedback published -> command received, ms: p50, p99, the steps answered and the share of the steps
        sent answered within 2 ms."""
        got = self.latency_meter.summary()
        return {
            "p50_ms": float(got["p50_ms"]),
            "p99_ms": float(got["p99_ms"]),
            "answered": float(got["steps_answered"]),
            "within_2_ms_percent": float(got["within_limit_percent"]),
        }


class RealTimeDrive(RealTimePlant):
    """An external drive in real time (``examples/minimal_drive.py``'s messages and measurement, no work): step
    k's ``vehicle/speed`` then ``drive/feedback`` every period, no ``plant/state``, and the latency counted, as
    that drive counts it, from just before it publishes (its own publish calls inside); also how long those
    calls took. The floor of ``benchmarks/graph.py --external-drive-only``."""

    def __init__(self, steps: int) -> None:
        super().__init__(steps)
        self.publish_s = [0.0] * (steps + 1)

    def ready(self) -> bool:
        """Every reader the control unit's graph has matched (controller, estimator, recorder; controller and
        recorder on the speed) and the command has a publisher."""
        return (
            self.pub_feedback.get_subscription_count() >= 3
            and self.pub_speed.get_subscription_count() >= 2
            and self.count_publishers("drive/torque_command") >= 1
        )

    def _send(self) -> None:
        """Step k+1's speed and feedback out, its time sent recorded before the publish calls (as the drive)."""
        self.k += 1
        k = self.k
        t_pub = time.monotonic()
        self.latency_meter.sent(k, t_pub)
        self.pub_speed.publish(VehicleSpeed(step=k, speed_m_s=10.0))
        self.pub_feedback.publish(DriveFeedback(step=k, motor_speed_rad_s=100.0))
        self.publish_s[k] = time.monotonic() - t_pub

    def latency(self) -> dict[str, float]:
        """:meth:`RealTimePlant.latency` and the publish calls' p99 and maximum, ms, and the steps where they
        took over 1 ms."""
        pub_ms = sorted(1e3 * x for x in self.publish_s[: self.k + 1])
        return {
            **super().latency(),
            "publish_p99_ms": pub_ms[min(len(pub_ms) - 1, int(0.99 * len(pub_ms)))],
            "publish_max_ms": pub_ms[-1],
            "publish_over_1ms_steps": float(sum(x > 1.0 for x in pub_ms)),
        }


class Controller(Node):
    """One command per feedback, once the speed of the same step is in."""

    def __init__(self, namespace: str = "") -> None:
        super().__init__("skeleton_controller", namespace=namespace)
        self.pub = self.create_publisher(TorqueCommand, "drive/torque_command", CONTROL_QOS)
        self.create_subscription(DriveFeedback, "drive/feedback", self._on_feedback, COMMAND_SUB_QOS, raw=True)
        self.create_subscription(VehicleSpeed, "vehicle/speed", self._on_speed, COMMAND_SUB_QOS, raw=True)
        self.speed_step = -1
        self.pending = -1
        self.command = TorqueCommand(torque_reference_nm=1.0)

    def _on_speed(self, data: bytes) -> None:
        self.speed_step = step_from_cdr(data)
        if self.pending == self.speed_step:
            self._answer(self.pending)

    def _on_feedback(self, data: bytes) -> None:
        step = step_from_cdr(data)
        _work()
        if self.speed_step == step:
            self._answer(step)
        else:
            self.pending = step

    def _answer(self, step: int) -> None:
        self.pending = -1
        self.command.step = step
        self.pub.publish(self.command)


class Estimator(Node):
    """Virtual sensors for every feedback."""

    def __init__(self, namespace: str = "") -> None:
        super().__init__("skeleton_estimator", namespace=namespace)
        self.pub = self.create_publisher(VirtualSensors, "estimator/virtual_sensors", CONTROL_QOS)
        self.create_subscription(DriveFeedback, "drive/feedback", self._on_feedback, INPUT_QOS, raw=True)
        self.sensors = VirtualSensors()

    def _on_feedback(self, data: bytes) -> None:
        self.sensors.step = step_from_cdr(data)
        _work()
        self.pub.publish(self.sensors)


class Monitor(Node):
    """Takes plant/state and the virtual sensors."""

    def __init__(self, namespace: str = "") -> None:
        super().__init__("skeleton_monitor", namespace=namespace)
        self.count = 0
        self.create_subscription(DriveTrainState, "plant/state", self._on_any, INPUT_QOS, raw=True)
        self.create_subscription(VirtualSensors, "estimator/virtual_sensors", self._on_sensors, INPUT_QOS, raw=True)

    def _on_any(self, data: bytes) -> None:
        self.count += step_from_cdr(data) >= 0

    def _on_sensors(self, data: bytes) -> None:
        self._on_any(data)
        _work()


class Recorder(Node):
    """Every control-rate topic, raw, not written."""

    def __init__(self) -> None:
        super().__init__("skeleton_recorder")
        self.count = 0
        for topic, cls in RECORDED:
            self.create_subscription(cls, topic, self._on_raw, INPUT_QOS, raw=True)

    def _on_raw(self, _: bytes) -> None:
        self.count += 1


class VehiclePlant(Plant):
    """A vehicle's lockstep driver (``traction_plant.vehicle_node``'s topics): one ``/clock``, each axle's
    ``plant/state``, ``vehicle/speed`` and ``drive/feedback`` under ``/axle<i>/``, ``/vehicle/traction``; step
    k+1 once every axle's command of step k is in."""

    def __init__(self, steps: int, axles: int, groups: int = 0) -> None:
        Node.__init__(self, "skeleton_vehicle")
        self.steps, self.axles, self.k = steps, axles, -1
        self.t_first = self.t_last = self.cpu_first = self.cpu_last = 0.0
        self.done = False
        #: the command channels: each axle's namespace, or under group control each inverter group's
        self.channels = [f"/group{g}" for g in range(1, groups + 1)] or [f"/axle{i}" for i in range(1, axles + 1)]
        self.answered = [False] * len(self.channels)
        self.feedback_readers = 2 if groups else 3  # no estimator under group control
        self.pub_clock = self.create_publisher(Clock, "/clock", CONTROL_QOS)
        self.pub_traction = self.create_publisher(VehicleTraction, "/vehicle/traction", CONTROL_QOS)
        self.pub_states = [
            self.create_publisher(DriveTrainState, f"/axle{i}/plant/state", CONTROL_QOS) for i in range(1, axles + 1)
        ]
        self.pubs = [
            (
                self.create_publisher(VehicleSpeed, f"{ns}/vehicle/speed", CONTROL_QOS),
                self.create_publisher(DriveFeedback, f"{ns}/drive/feedback", CONTROL_QOS),
            )
            for ns in self.channels
        ]
        for i, ns in enumerate(self.channels):
            self.create_subscription(
                TorqueCommand, f"{ns}/drive/torque_command", self._answer_of(i), COMMAND_SUB_QOS, raw=True
            )
        self.inertias = [0.0] * 10
        self.shafts = [0.0] * 9
        self.traction = VehicleTraction(axle_loads_n=[0.0] * axles, axle_tractive_forces_n=[0.0] * axles)

    def ready(self) -> bool:
        return (
            all(state.get_subscription_count() >= 2 for state in self.pub_states)
            and all(
                speed.get_subscription_count() >= 2
                and fb.get_subscription_count() >= self.feedback_readers
                and self.count_publishers(f"{ns}/drive/torque_command") >= 1
                for ns, (speed, fb) in zip(self.channels, self.pubs, strict=True)
            )
            and self.pub_clock.get_subscription_count() >= 1
        )

    def publish_step(self) -> None:
        self.k += 1
        k = self.k
        states = []
        for state_pub in self.pub_states:
            state = DriveTrainState(step=k)
            state.inertia_speeds_rad_s = self.inertias
            state.shaft_torques_nm = self.shafts
            states.append((state_pub, state))
        for speed_pub, fb_pub in self.pubs:  # the control units' inputs first, as the vehicle node
            speed_pub.publish(VehicleSpeed(header=states[0][1].header, step=k, speed_m_s=10.0))
            fb_pub.publish(DriveFeedback(header=states[0][1].header, step=k, motor_speed_rad_s=100.0))
        self.pub_clock.publish(Clock())
        for state_pub, state in states:
            state_pub.publish(state)
        self.traction.step = k
        self.pub_traction.publish(self.traction)

    def _answer_of(self, axle: int) -> Callable[[bytes], None]:
        def on_command(data: bytes) -> None:
            if step_from_cdr(data) != self.k or self.done:
                return
            self.answered[axle] = True
            if not all(self.answered):
                return
            self.answered = [False] * len(self.channels)
            Plant._on_command(self, data)

        return on_command


class VehicleRecorder(Node):
    """Every control-rate topic of a vehicle of ``axles`` axles, raw, not written."""

    def __init__(self, axles: int, groups: int = 0) -> None:
        super().__init__("skeleton_recorder")
        self.count = 0
        topics = [(t, c) for t, c in RECORDED if t.startswith("/")] + [("/vehicle/traction", VehicleTraction)]
        if groups:  # each axle's state, each group's drive topics; no virtual sensors
            topics += [(f"/axle{i}/plant/state", DriveTrainState) for i in range(1, axles + 1)]
            per_group = [(t, c) for t, c in RECORDED if not t.startswith("/") and t not in ("plant/state",)]
            topics += [
                (f"/group{g}/{t}", c) for g in range(1, groups + 1) for t, c in per_group if "estimator" not in t
            ]
        else:
            topics += [(f"/axle{i}/{t}", c) for i in range(1, axles + 1) for t, c in RECORDED if not t.startswith("/")]
        for topic, cls in topics:
            self.create_subscription(cls, topic, self._on_raw, INPUT_QOS, raw=True)

    def _on_raw(self, _: bytes) -> None:
        self.count += 1


class Echo(Node):
    """``bench/ping`` -> ``bench/pong``: the lockstep exchange alone, for the raw round trip (``ping_pong``)."""

    def __init__(self) -> None:
        super().__init__("bench_echo")
        self.pub = self.create_publisher(TorqueCommand, "bench/pong", CONTROL_QOS)
        self.create_subscription(DriveFeedback, "bench/ping", self._on_ping, COMMAND_SUB_QOS)

    def _on_ping(self, m: DriveFeedback) -> None:
        self.pub.publish(TorqueCommand(header=m.header, step=m.step, torque_reference_nm=m.motor_speed_rad_s))


ROLES = {"controller": Controller, "estimator": Estimator, "monitor": Monitor, "recorder": Recorder, "echo": Echo}


def main() -> int:
    first, *others = sys.argv[1].split("+")
    rclpy.init()
    executor = make_executor()
    try:
        if first in ("plant", "plant_rt", "drive_rt", "vehicle", "vehicle_group"):
            if first == "vehicle":  # the vehicle_embedded graph: every axle's readers on the plant's executor
                axles = int(sys.argv[3])
                plant = VehiclePlant(int(sys.argv[2]), axles)
                executor.add_node(plant)
                executor.add_node(VehicleRecorder(axles))
                for i in range(1, axles + 1):
                    for role in (Controller, Estimator, Monitor):
                        executor.add_node(role(f"/axle{i}"))
            elif first == "vehicle_group":  # vehicle_group_embedded: a controller per group, a monitor per axle
                axles, groups = int(sys.argv[3]), int(sys.argv[4])
                plant = VehiclePlant(int(sys.argv[2]), axles, groups)
                executor.add_node(plant)
                executor.add_node(VehicleRecorder(axles, groups))
                for g in range(1, groups + 1):
                    executor.add_node(Controller(f"/group{g}"))
                for i in range(1, axles + 1):
                    executor.add_node(Monitor(f"/axle{i}"))
            else:
                kinds = {"plant": Plant, "plant_rt": RealTimePlant, "drive_rt": RealTimeDrive}
                plant = kinds[first](int(sys.argv[2]))
                executor.add_node(plant)
            for name in others:  # the embedded graph: the readers on the plant's executor
                executor.add_node(ROLES[name]())
            deadline = time.monotonic() + 60
            while not plant.ready():
                executor.spin_once(timeout_sec=0.05)
                if time.monotonic() > deadline:
                    raise TimeoutError("the skeleton's readers did not match within 60 s")
            end = time.monotonic() + 1.0  # as the plant node: the readers' readers match too
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
            if isinstance(plant, RealTimePlant):
                plant.start()
            else:
                plant.publish_step()
            while not plant.done:
                executor.spin_once(timeout_sec=1.0)
            out: dict[str, float] = {
                "steps": plant.steps,
                "wall_s": plant.t_last - plant.t_first,
                "cpu_s": plant.cpu_last - plant.cpu_first,
            }
            if isinstance(plant, RealTimePlant):
                out.update(plant.latency())
            print(json.dumps(out), flush=True)
            return 0
        for name in (first, *others):
            executor.add_node(ROLES[name]())
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
