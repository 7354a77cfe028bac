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

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rosgraph_msgs.msg import Clock
from traction_msgs.msg import (
    DriveFeedback,
    DriveTrainInfo,
    DriveTrainState,
    TorqueCommand,
    VehicleSpeed,
)

from traction_contract import (
    CLOCK,
    COMMAND_SUB_QOS,
    CONTROL_QOS,
    DIAGNOSTICS,
    DRIVE_FEEDBACK,
    DRIVE_INFO,
    LATCHED_QOS,
    PLANT_STATE,
    TORQUE_COMMAND,
    VEHICLE_SPEED,
)
from traction_plant.authority import (
    NAME_WAIT_S,
    CommandAuthority,
    Endpoint,
    conflicting_command,
    describe,
    names_known,
)
from traction_plant.config import (
    PLANT_PARAMETER_DEFAULTS,
    PLANT_PARAMETER_DESCRIPTIONS,
    PlantMode,
    plant_config_from_parameters,
)
from traction_plant.errors import LockstepError, TractionError
from traction_plant.managed import ManagedNode, spin_managed
from traction_plant.simulation import PlantOutputs, Simulator
from traction_plant.timebase import split_ns, step_to_ns


class PlantNode(ManagedNode):
    """Simulated drive-train, actuator, adhesion and train on the topic contract (a managed node).

    *configure* builds the simulator from the parameters; *activate* starts the
    lockstep handshake (or the real-time timer); *deactivate* during a run ramps
    the applied torque to zero at ``watchdog.ramp_nm_per_s``, publishing every
    ramp step; a finished lockstep run deactivates itself.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("plant", **kwargs)
        for name, default in PLANT_PARAMETER_DEFAULTS.items():
            desc = ParameterDescriptor(description=PLANT_PARAMETER_DESCRIPTIONS[name], dynamic_typing=True)
            self.declare_parameter(name, default, desc)
        self.done = False
        self.error = ""
        self.started = False
        self.published_steps = 0
        self.stepping_first_s: float | None = None
        self.stepping_last_s = 0.0
        self.authority = CommandAuthority()
        self._t_node = time.monotonic()  # the participant's age decides when discovery has settled

    def configure_node(self) -> None:
        values = {name: self.get_parameter(name).value for name in PLANT_PARAMETER_DEFAULTS}
        self.cfg, self.settings = plant_config_from_parameters(values)
        self.sim = Simulator(self.cfg)
        self.done = False
        self.exit_code = 0
        self.error = ""
        self.stale_commands = 0
        self.published_steps = 0
        self.steps_total = round(self.settings.duration_s / self.cfg.dt_s) if self.settings.duration_s > 0 else None
        self.pub_clock = self.create_lifecycle_publisher(Clock, CLOCK.name, CONTROL_QOS)
        self.pub_feedback = self.create_lifecycle_publisher(DriveFeedback, DRIVE_FEEDBACK.name, CONTROL_QOS)
        self.pub_speed = self.create_lifecycle_publisher(VehicleSpeed, VEHICLE_SPEED.name, CONTROL_QOS)
        self.pub_state = self.create_lifecycle_publisher(DriveTrainState, PLANT_STATE.name, CONTROL_QOS)
        self.pub_info = self.create_lifecycle_publisher(DriveTrainInfo, DRIVE_INFO.name, LATCHED_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS.name, CONTROL_QOS)
        self.sub_command = self.subscription(TorqueCommand, TORQUE_COMMAND.name, self._on_command, COMMAND_SUB_QOS)
        self.stepping_first_s = None
        self.stepping_last_s = 0.0
        self.started = False
        self._ready_since: float | None = None
        self._applied_step = -1
        self._applied_step_nm = 0.0
        self._doubt_since: float | None = None
        # real-time state
        self._latest_cmd: float | None = None
        self._latest_cmd_time = -math.inf
        self._applied_nm = 0.0
        self.fault = False  # invalid or unauthorised command seen (sticky)
        self.watchdog_tripped = False
        if self.settings.mode is PlantMode.LOCKSTEP:
            self.timer(0.02, self._lockstep_watch)
        else:
            self.timer(self.cfg.dt_s, self._realtime_tick)
            self.timer(0.02, self._check_authority)
        self.timer(1.0, self._publish_diagnostics, active_only=False)

    def activate_node(self) -> None:
        self.authority = CommandAuthority(self.sub_command.topic_name)
        self._t_created = time.monotonic()
        self._t_published = math.inf
        self._publish_info()

    def deactivate_node(self) -> None:
        """The drive interface is switched off mid-run: ramp the applied torque to zero (every step published)."""
        if self.done:
            return
        if self.started:
            steps = self._ramp_to_zero()
            self.get_logger().info(f"deactivated at step {self.sim.step_index}: torque ramped to zero in {steps} steps")
        self.done = True
        self._publish_diagnostics()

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
        self.published_steps += 1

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
            status.message = self.error or (
                "command authority: a second publisher on drive/torque_command (being named), torque ramped to zero"
                if self._doubt_since is not None
                else "watchdog: torque commands late, torque ramped to zero"
            )
        else:
            status.level = DiagnosticStatus.OK
            status.message = "running" if self.started or self.settings.mode is PlantMode.REALTIME else "waiting"
        status.values = [
            KeyValue(key="mode", value=self.settings.mode.value),
            KeyValue(key="step", value=str(self.sim.step_index)),
            KeyValue(key="stale_commands", value=str(self.stale_commands)),
            KeyValue(key="applied_torque_nm", value=f"{self._applied_nm:.1f}"),
            # what a supervisor drains the recorder against, and whether the run is over
            KeyValue(key="published_steps", value=str(self.published_steps)),
            KeyValue(key="done", value=str(self.done).lower()),
            KeyValue(key="lifecycle", value=self.lifecycle_label),
        ]
        arr = DiagnosticArray(status=[status])
        if self.settings.mode is PlantMode.LOCKSTEP:
            arr.header.stamp.sec, arr.header.stamp.nanosec = split_ns(step_to_ns(self.sim.step_index, self.cfg.dt_s))
        else:
            arr.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(arr)

    # --- command authority (traction_plant.authority) ---------------------------------------
    def _endpoints(self, topic: str) -> list[Endpoint]:
        return [
            Endpoint(f"{i.node_namespace.rstrip('/')}/{i.node_name}", bytes(i.endpoint_gid).hex())
            for i in self.get_publishers_info_by_topic(topic)
        ]

    def _check_authority(self) -> bool:
        """Fault (and False) while ``drive/torque_command`` has a publisher other than the authorised one.

        The doubt acts at once: no further command is applied (lockstep) and the torque ramps down (real
        time, :attr:`fault`). The report waits up to :data:`~traction_plant.authority.NAME_WAIT_S` for
        discovery to name every publisher's node.
        """
        if self.done:
            return True
        endpoints = self._endpoints(self.sub_command.topic_name)
        problem = self.authority.check(endpoints)
        if problem is None:
            return True
        now = time.monotonic()
        if self._doubt_since is None:
            self._doubt_since = now
            self.fault = True
        if not names_known(endpoints) and now - self._doubt_since < NAME_WAIT_S:
            return False
        self._fault(f"command authority: {problem}")
        return False

    def _fault(self, message: str) -> None:
        """Lockstep: stop the run with ``message``; real time: FAULT, torque ramp to zero, ERROR diagnostics."""
        if self.settings.mode is PlantMode.LOCKSTEP:
            self._fail(message)
        elif not self.error:
            self.fault = True
            self.error = message
            self.get_logger().error(message)
            self._publish_diagnostics()

    # --- lockstep ------------------------------------------------------------------------
    def _ramp_to_zero(self) -> int:
        """Advance with the applied torque ramped to zero at ``watchdog.ramp_nm_per_s``; returns the steps taken."""
        dec = self.settings.watchdog_ramp_nm_per_s * self.cfg.dt_s
        steps = 0
        while self._applied_nm != 0.0 and steps < 1_000_000:
            self._applied_nm = math.copysign(max(0.0, abs(self._applied_nm) - dec), self._applied_nm)
            self.sim.advance(self._applied_nm)
            self._publish_outputs()
            self._mark_step()
            steps += 1
        return steps

    def _fail(self, message: str) -> None:
        """Stop the run: log, torque ramped to zero (every step published), ERROR diagnostics, non-zero exit."""
        if self.done:
            return
        self.error = message
        self.fault = True
        self.get_logger().error(message)
        if self.started:
            self._ramp_to_zero()
        else:
            self._publish_outputs()
        self.exit_code = 1
        self._finish()

    def _finish(self) -> None:
        """The run is over: final diagnostics (``done``), then the drive deactivates itself."""
        self.done = True
        self._publish_diagnostics()
        if self.lifecycle_label == "active":
            self.trigger_deactivate()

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
            elif (
                self._ready_since is not None
                and now - self._ready_since >= self.settings.start_delay_s
                and now - self._t_node >= self.settings.discovery_settle_s
            ):
                # DDS discovery is asymmetric: the writer may count a reader before the
                # reader has matched the writer; the delay lets both sides finish
                me = self.get_fully_qualified_name()
                clocks = [e for e in self._endpoints(self.pub_clock.topic_name) if e.node != me]
                if clocks:
                    self._fail(
                        f"lockstep: refusing to start: another /clock publisher on ROS_DOMAIN_ID "
                        f"{self.context.get_domain_id()}: {describe(clocks)} (one time owner per domain)"
                    )
                    return
                if not self._check_authority():
                    return
                self.started = True
                self.get_logger().info(
                    f"lockstep start: readers matched {self._ready_since - self._t_created:.2f} s after "
                    f"activation, first step {now - self._t_created:.2f} s after; commanded by "
                    f"{describe([self.authority.authorised] if self.authority.authorised else [])}"
                )
                self._publish_outputs()
            elif now - self._t_created > self.settings.start_timeout_s:
                self._fail(
                    f"lockstep: no controller on drive/feedback + drive/torque_command within "
                    f"{self.settings.start_timeout_s:g} s"
                )
            return
        if not self._check_authority():
            return
        if now - self._t_published > self.settings.lockstep_timeout_s:
            self._fail(
                f"lockstep: no drive/torque_command for step {self.sim.step_index} within "
                f"{self.settings.lockstep_timeout_s:g} s"
            )

    def _on_command(self, msg: TorqueCommand) -> None:
        if self.done:
            return
        if self.fault and self.settings.mode is PlantMode.LOCKSTEP:
            return  # an authority doubt: no command is applied until the run stops with the report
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
                self._fault(f"torque_reference_nm = {value!r} (step {msg.step}) is not finite")
            return
        k = self.sim.step_index
        if not self.started:
            return
        if msg.step < k:
            if msg.step == self._applied_step:
                conflict = conflicting_command(msg.step, self._applied_step_nm, float(msg.torque_reference_nm))
                if conflict is not None:
                    self._fail(f"command authority: {conflict}")
                    return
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
            self._applied_step, self._applied_step_nm = k, self._applied_nm
            self.sim.advance(self._applied_nm)
        except TractionError as exc:
            self._fail(str(exc))
            return
        self._publish_outputs()
        self._mark_step()
        if self.steps_total is not None and self.sim.step_index >= self.steps_total:
            self.get_logger().info(f"run complete: {self.sim.step_index} steps")
            self._finish()

    # --- real time -----------------------------------------------------------------------------
    def _realtime_tick(self) -> None:
        if self.done:
            return
        self.started = True
        age = time.monotonic() - self._latest_cmd_time
        late = self._latest_cmd is not None and age > self.settings.watchdog_timeout_s
        if late and not self.watchdog_tripped:
            self.get_logger().error(f"watchdog: last torque command {age * 1e3:.1f} ms old")
            self._publish_diagnostics()
        self.watchdog_tripped = late
        if late or self.fault or self._latest_cmd is None:
            # no controller yet, late commands, invalid input or a second commander: ramp the torque to zero
            dec = self.settings.watchdog_ramp_nm_per_s * self.cfg.dt_s
            self._applied_nm = math.copysign(max(0.0, abs(self._applied_nm) - dec), self._applied_nm)
        else:
            self._applied_nm = self._latest_cmd
        self.sim.advance(self._applied_nm)
        self._publish_outputs()
        self._mark_step()
        if self.steps_total is not None and self.sim.step_index >= self.steps_total:
            self._finish()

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

    def summary(self) -> dict[str, Any]:
        """Steps, messages published per control topic, the lockstep loop's wall time, the error (if any)."""
        sim = getattr(self, "sim", None)
        return {
            "steps": 0 if sim is None else sim.step_index,
            "published_steps": self.published_steps,
            "stepping_wall_s": self.stepping_wall_s,
            "error": self.error,
            "exit_code": self.exit_code,
        }


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m traction_plant.node`` / the ``plant_node`` executable.

    The last stdout line is :meth:`PlantNode.summary` (the supervisor's run summary takes the lockstep
    loop's wall time and the published step count from it).
    """
    return spin_managed(PlantNode, "plant", args, lambda node: node.summary())


if __name__ == "__main__":
    sys.exit(main())
