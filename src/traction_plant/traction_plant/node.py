"""Plant node: the thin rclpy adapter around :class:`traction_plant.simulation.Simulator`.

Lockstep (default): at step k publish ``/clock``, ``drive/feedback``,
``vehicle/speed`` and ``plant/state``; wait for ``drive/torque_command`` with
``step == k``; advance one period. A command for a future step, a non-finite
torque, or no command within ``lockstep.timeout_s`` stops the run with an
error and a final ``plant/state``; a duplicate of an already applied step is
ignored and counted. Real time: a wall-clock timer applies the latest
command; a watchdog ramps the torque to zero and reports ERROR on
``/diagnostics`` when commands are late.

Run: ``python -m traction_plant.node --ros-args --params-file plant.yaml``.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from traction_msgs.msg import (
    DriveFeedback,
    DriveTrainInfo,
    DriveTrainState,
    TorqueCommand,
    VehicleSpeed,
)

from traction_plant.config import (
    PLANT_PARAMETER_DEFAULTS,
    PLANT_PARAMETER_DESCRIPTIONS,
    PlantMode,
    plant_config_from_parameters,
)
from traction_plant.errors import LockstepError, ParameterError, TractionError
from traction_plant.jsonout import dumps as json_dumps
from traction_plant.node_runner import make_executor
from traction_plant.simulation import PlantOutputs, Simulator
from traction_plant.timebase import split_ns, step_to_ns

#: Control-rate topics: reliable, keep last 10 000 (10 s at 1 kHz). The deep *writer* history
#: matters: a reader that falls behind (a recorder starved of CPU on a 2-core machine while the
#: lockstep loop runs) gets the samples retransmitted; with keep-last 10 they were gone after
#: 10 ms, with 1000 after 1 s (both seen in test runs).
#: Writers are also transient-local: a reader whose side of discovery completes late (seen
#: under CPU load, after the writer already counted it) still gets the samples from step 0.
#: Volatile readers (a controller, a probe) are compatible with it.
CONTROL_QOS = QoSProfile(
    depth=10_000,
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: Readers of control-rate topics: volatile, so any reliable writer matches.
COMMAND_SUB_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Passive readers of the control-rate topics (monitor, estimator): deep queue, transient local (they get the
#: writer's history, so a late discovery loses nothing).
INPUT_QOS = QoSProfile(depth=5000, reliability=CONTROL_QOS.reliability, durability=CONTROL_QOS.durability)


class PlantNode(Node):
    """Simulated drive-train, actuator, adhesion and train on the topic contract."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("plant", **kwargs)
        for name, default in PLANT_PARAMETER_DEFAULTS.items():
            desc = ParameterDescriptor(description=PLANT_PARAMETER_DESCRIPTIONS[name], dynamic_typing=True)
            self.declare_parameter(name, default, desc)
        values = {name: self.get_parameter(name).value for name in PLANT_PARAMETER_DEFAULTS}
        self.cfg, self.settings = plant_config_from_parameters(values)
        self.sim = Simulator(self.cfg)
        self.done = False
        self.exit_code = 0
        self.error = ""
        self.stale_commands = 0
        self.steps_total = round(self.settings.duration_s / self.cfg.dt_s) if self.settings.duration_s > 0 else None
        self.pub_clock = self.create_publisher(Clock, "/clock", CONTROL_QOS)
        self.pub_feedback = self.create_publisher(DriveFeedback, "drive/feedback", CONTROL_QOS)
        self.pub_speed = self.create_publisher(VehicleSpeed, "vehicle/speed", CONTROL_QOS)
        self.pub_state = self.create_publisher(DriveTrainState, "plant/state", CONTROL_QOS)
        self.pub_info = self.create_publisher(DriveTrainInfo, "drive/info", LATCHED_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", CONTROL_QOS)
        self.sub_command = self.create_subscription(
            TorqueCommand, "drive/torque_command", self._on_command, COMMAND_SUB_QOS
        )
        self._publish_info()
        self._t_created = time.monotonic()
        self._t_published = math.inf
        self.stepping_first_s: float | None = None
        self.stepping_last_s = 0.0
        self.started = False
        self._ready_since: float | None = None
        # real-time state
        self._latest_cmd: float | None = None
        self._latest_cmd_time = -math.inf
        self._applied_nm = 0.0
        self.fault = False  # invalid command seen (sticky)
        self.watchdog_tripped = False
        if self.settings.mode is PlantMode.LOCKSTEP:
            self.create_timer(0.02, self._lockstep_watch)
        else:
            self.create_timer(self.cfg.dt_s, self._realtime_tick)
        self.create_timer(1.0, self._publish_diagnostics)

    # --- publishing --------------------------------------------------------------------
    def _stamp(self, msg: Any, out: PlantOutputs) -> None:
        if self.settings.mode is PlantMode.LOCKSTEP:
            msg.header.stamp.sec, msg.header.stamp.nanosec = split_ns(step_to_ns(out.step, self.cfg.dt_s))
        else:
            msg.header.stamp = self.get_clock().now().to_msg()

    def _publish_outputs(self) -> None:
        out = self.sim.outputs()
        # the controller's two inputs first (speed, then feedback: it answers on the feedback without waiting),
        # then what only the passive readers take; the lockstep wait for step k's command starts with the
        # feedback, so /clock and plant/state go out while the controller computes
        state = DriveTrainState()
        self._stamp(state, out)
        speed = VehicleSpeed(header=state.header, step=out.step, speed_m_s=out.train_speed_m_s)
        speed.acceleration_m_s2 = out.train_acceleration_m_s2
        fb = DriveFeedback(header=state.header, step=out.step)
        fb.motor_speed_rad_s = out.measured_motor_speed_rad_s
        fb.electromagnetic_torque_nm = out.estimated_torque_nm
        self.pub_speed.publish(speed)
        self.pub_feedback.publish(fb)
        self._t_published = time.monotonic()
        # /clock carries simulation time in both modes (in real time it advances with the wall clock)
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = split_ns(step_to_ns(out.step, self.cfg.dt_s))
        self.pub_clock.publish(clock)
        state.step = out.step
        state.inertia_speeds_rad_s = out.inertia_speeds_rad_s.tolist()
        state.shaft_torques_nm = out.shaft_torques_nm.tolist()
        state.electromagnetic_torque_nm = out.electromagnetic_torque_nm
        state.hollow_shaft_torque_nm = out.hollow_shaft_torque_nm
        state.wheelset_shaft_torque_nm = out.wheelset_shaft_torque_nm
        state.direct_wheel_slip_m_s = out.direct_wheel_slip_m_s
        state.indirect_wheel_slip_m_s = out.indirect_wheel_slip_m_s
        state.direct_adhesion_coefficient = out.direct_adhesion_coefficient
        state.indirect_adhesion_coefficient = out.indirect_adhesion_coefficient
        state.direct_adhesion_gradient_s_m = out.direct_adhesion_gradient_s_m
        state.indirect_adhesion_gradient_s_m = out.indirect_adhesion_gradient_s_m
        state.train_speed_m_s = out.train_speed_m_s
        state.adhesion_condition = out.adhesion_condition
        self.pub_state.publish(state)

    def _publish_info(self) -> None:
        p = self.cfg.drivetrain
        info = DriveTrainInfo(drivetrain=p.name, control_period_s=self.cfg.dt_s)
        self._stamp(info, self.sim.outputs())
        info.inertia_names = [f"{i} {n}" for i, n in enumerate(p.inertia_names, start=1)]
        info.shaft_names = list(p.shaft_names)
        info.wheel_radius_m = p.wheel_radius_m
        info.wheel_radius_ratio = p.wheel_radius_ratio
        info.rubber_stiffness_ratio = p.rubber_stiffness_ratio
        info.gear_ratio = self.sim.model.dt.gear_ratio()
        self.pub_info.publish(info)

    def _publish_diagnostics(self) -> None:
        status = DiagnosticStatus(name=f"{self.get_fully_qualified_name()}: plant", hardware_id="simulation")
        if self.error or self.fault or self.watchdog_tripped:
            status.level = DiagnosticStatus.ERROR
            status.message = self.error or "watchdog: torque commands late, torque ramped to zero"
        else:
            status.level = DiagnosticStatus.OK
            status.message = "running" if self.started or self.settings.mode is PlantMode.REALTIME else "waiting"
        status.values = [
            KeyValue(key="mode", value=self.settings.mode.value),
            KeyValue(key="step", value=str(self.sim.step_index)),
            KeyValue(key="stale_commands", value=str(self.stale_commands)),
            KeyValue(key="applied_torque_nm", value=f"{self._applied_nm:.1f}"),
        ]
        arr = DiagnosticArray(status=[status])
        if self.settings.mode is PlantMode.LOCKSTEP:
            arr.header.stamp.sec, arr.header.stamp.nanosec = split_ns(step_to_ns(self.sim.step_index, self.cfg.dt_s))
        else:
            arr.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(arr)

    # --- lockstep ------------------------------------------------------------------------
    def _fail(self, message: str) -> None:
        """Stop the run: log, final plant/state, ERROR diagnostics, non-zero exit."""
        if self.done:
            return
        self.error = message
        self.get_logger().error(message)
        self._publish_outputs()
        self._publish_diagnostics()
        self.exit_code = 1
        self.done = True

    def _lockstep_watch(self) -> None:
        if self.done:
            return
        now = time.monotonic()
        if not self.started:
            need = self.settings.min_subscribers
            ready = (
                # matched endpoints, not just graph entries
                self.pub_clock.get_subscription_count() >= need[0]
                and self.pub_feedback.get_subscription_count() >= max(1, need[1])
                and self.pub_speed.get_subscription_count() >= need[2]
                and self.pub_state.get_subscription_count() >= max(need[3], self.settings.wait_for_state_subscribers)
                and self.sub_command.get_publisher_count() >= 1
            )
            if ready and self._ready_since is None:
                self._ready_since = now
            if not ready:
                self._ready_since = None
            elif self._ready_since is not None and now - self._ready_since >= self.settings.start_delay_s:
                # DDS discovery is asymmetric: the writer may count a reader before the
                # reader has matched the writer; the delay lets both sides finish
                self.started = True
                self.get_logger().info(
                    f"lockstep start: readers matched {self._ready_since - self._t_created:.2f} s after the node "
                    f"came up, first step {now - self._t_created:.2f} s after"
                )
                self._publish_outputs()
            elif now - self._t_created > self.settings.start_timeout_s:
                self._fail(
                    f"lockstep: no controller on drive/feedback + drive/torque_command within "
                    f"{self.settings.start_timeout_s:g} s"
                )
            return
        if now - self._t_published > self.settings.lockstep_timeout_s:
            self._fail(
                f"lockstep: no drive/torque_command for step {self.sim.step_index} within "
                f"{self.settings.lockstep_timeout_s:g} s"
            )

    def _on_command(self, msg: TorqueCommand) -> None:
        if self.done:
            return
        if self.settings.mode is PlantMode.REALTIME:
            # a command older than the watchdog allows (e.g. a transient-local history) is stale
            if (self.sim.step_index - msg.step) * self.cfg.dt_s > self.settings.watchdog_timeout_s:
                self.stale_commands += 1
                return
            if math.isfinite(msg.torque_reference_nm):
                self._latest_cmd = float(msg.torque_reference_nm)
                self._latest_cmd_time = time.monotonic()
            else:
                value = msg.torque_reference_nm
                self.error = f"torque_reference_nm = {value!r} (step {msg.step}) is not finite"
                self.fault = True
            return
        k = self.sim.step_index
        if not self.started:
            return
        if msg.step < k:
            self.stale_commands += 1
            self.get_logger().warning(f"ignoring duplicate drive/torque_command for step {msg.step} (at {k})")
            return
        try:
            if msg.step > k:
                raise LockstepError(f"lockstep: drive/torque_command for step {msg.step} while at step {k}")
            if not math.isfinite(msg.torque_reference_nm):
                raise LockstepError(
                    f"lockstep: drive/torque_command step {k}: torque_reference_nm = "
                    f"{msg.torque_reference_nm!r} is not finite"
                )
            self._applied_nm = float(msg.torque_reference_nm)
            self.sim.advance(self._applied_nm)
        except TractionError as exc:
            self._fail(str(exc))
            return
        self._publish_outputs()
        self._mark_step()
        if self.steps_total is not None and self.sim.step_index >= self.steps_total:
            self.get_logger().info(f"run complete: {self.sim.step_index} steps")
            self._publish_diagnostics()
            self.done = True

    # --- real time -----------------------------------------------------------------------------
    def _realtime_tick(self) -> None:
        if self.done:
            return
        age = time.monotonic() - self._latest_cmd_time
        late = self._latest_cmd is not None and age > self.settings.watchdog_timeout_s
        if late and not self.watchdog_tripped:
            self.get_logger().error(f"watchdog: last torque command {age * 1e3:.1f} ms old")
            self._publish_diagnostics()
        self.watchdog_tripped = late
        if late or self.fault or self._latest_cmd is None:
            # no controller yet, late commands or invalid input: ramp the torque to zero
            dec = self.settings.watchdog_ramp_nm_per_s * self.cfg.dt_s
            self._applied_nm = math.copysign(max(0.0, abs(self._applied_nm) - dec), self._applied_nm)
        else:
            self._applied_nm = self._latest_cmd
        self.sim.advance(self._applied_nm)
        self._publish_outputs()
        self._mark_step()
        if self.steps_total is not None and self.sim.step_index >= self.steps_total:
            self.done = True

    def _mark_step(self) -> None:
        self.stepping_last_s = time.monotonic()
        if self.stepping_first_s is None:
            self.stepping_first_s = self.stepping_last_s

    @property
    def stepping_wall_s(self) -> float | None:
        """Wall time from the first to the last step (start-up and linger excluded); ``None`` before two steps."""
        if self.stepping_first_s is None or self.stepping_last_s <= self.stepping_first_s:
            return None
        return self.stepping_last_s - self.stepping_first_s


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m traction_plant.node`` / the ``plant_node`` executable."""
    rclpy.init(args=args)
    node: PlantNode | None = None
    try:
        node = PlantNode()
        executor = make_executor()
        executor.add_node(node)
        while rclpy.ok() and not node.done:
            executor.spin_once(timeout_sec=0.1)
        # linger so that the final plant/state and diagnostics reach every subscriber
        linger_end = time.monotonic() + 0.3
        while rclpy.ok() and time.monotonic() < linger_end:
            executor.spin_once(timeout_sec=0.05)
        # the last stdout line: the supervisor's summary takes the lockstep loop's wall time from it
        print(json_dumps({"steps": node.sim.step_index, "stepping_wall_s": node.stepping_wall_s}), flush=True)
        return node.exit_code
    except ParameterError as exc:
        print(f"plant: error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
