"""Plant node: the thin rclpy adapter around :class:`traction_plant.drive.DriveSession`.

Lockstep (default): at step k publish ``/clock``, ``drive/feedback``, ``vehicle/speed`` and ``plant/state``;
wait for ``drive/torque_command`` with ``step == k``; advance one period. Real time: a wall-clock timer applies
the latest command under the watchdog. What a command means, when a run starts, the authority rule and the ramp
to zero are the session's (:mod:`traction_plant.drive`); this module converts, asks the graph and publishes.

Run: ``python -m traction_plant.node --ros-args --params-file plant.yaml``.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterDescriptor
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header
from traction_msgs.msg import DriveFeedback, DriveTrainInfo, DriveTrainState, TorqueCommand, VehicleSpeed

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
    convert,
)
from traction_plant.authority import CommandAuthority, describe, names_known
from traction_plant.config import PLANT_PARAMETER_DEFAULTS, PLANT_PARAMETER_DESCRIPTIONS, plant_config_from_parameters
from traction_plant.drive import DriveSession, Start
from traction_plant.errors import TractionError
from traction_plant.lockstep import Decision
from traction_plant.managed import ManagedNode, endpoints_of, spin_managed
from traction_plant.timebase import split_ns, step_to_ns


class PlantNode(ManagedNode):
    """Simulated drive on the topic contract (a managed node): *configure* builds the session, *activate*
    starts the lockstep handshake or the real-time timer, *deactivate* mid-run ramps the torque to zero
    (every step published); a finished run deactivates itself."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("plant", **kwargs)
        for name, default in PLANT_PARAMETER_DEFAULTS.items():
            desc = ParameterDescriptor(description=PLANT_PARAMETER_DESCRIPTIONS[name], dynamic_typing=True)
            self.declare_parameter(name, default, desc)
        self.session: DriveSession | None = None
        self.published_steps = 0
        self.stepping_first_s: float | None = None
        self.stepping_last_s = 0.0
        self._t_node = time.monotonic()

    def configure_node(self) -> None:
        cfg, settings = plant_config_from_parameters({n: self.get_parameter(n).value for n in PLANT_PARAMETER_DEFAULTS})
        self.session = s = DriveSession(cfg, settings, self._t_node)
        self.published_steps, self.stepping_first_s = 0, None
        self.pub_clock = self.create_lifecycle_publisher(Clock, CLOCK.name, CONTROL_QOS)
        self.pub_feedback = self.create_lifecycle_publisher(DriveFeedback, DRIVE_FEEDBACK.name, CONTROL_QOS)
        self.pub_speed = self.create_lifecycle_publisher(VehicleSpeed, VEHICLE_SPEED.name, CONTROL_QOS)
        self.pub_state = self.create_lifecycle_publisher(DriveTrainState, PLANT_STATE.name, CONTROL_QOS)
        self.pub_info = self.create_lifecycle_publisher(DriveTrainInfo, DRIVE_INFO.name, LATCHED_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS.name, CONTROL_QOS)
        self.sub_command = self.subscription(TorqueCommand, TORQUE_COMMAND.name, self._on_command, COMMAND_SUB_QOS)
        self.authority = CommandAuthority(self.sub_command.topic_name)
        self.timer(0.02, self._watch)
        if not s.lockstep_mode:
            self.timer(cfg.dt_s, self._realtime_tick)
        self.timer(1.0, self._publish_diagnostics, active_only=False)

    def activate_node(self) -> None:
        self.authority = CommandAuthority(self.sub_command.topic_name)
        self.s.activate(time.monotonic())
        p, dt = self.s.cfg.drivetrain, self.s.cfg.dt_s
        info = DriveTrainInfo(
            header=self._header(), drivetrain=p.name, control_period_s=dt, gear_ratio=self.s.sim.model.dt.gear_ratio()
        )
        info.inertia_names = [f"{i} {n}" for i, n in enumerate(p.inertia_names, start=1)]
        info.shaft_names, info.wheel_radius_m = list(p.shaft_names), p.wheel_radius_m
        info.wheel_radius_ratio, info.rubber_stiffness_ratio = p.wheel_radius_ratio, p.rubber_stiffness_ratio
        self.pub_info.publish(info)

    def deactivate_node(self) -> None:
        """The drive is switched off mid-run: the torque ramps to zero (every step published)."""
        if self.s.done:
            return
        if self.s.started:
            steps = self._ramp()
            self.get_logger().info(f"deactivated at step {self.s.step}: torque ramped to zero in {steps} steps")
        self.s.done = True
        self._publish_diagnostics()

    @property
    def s(self) -> DriveSession:
        assert self.session is not None, "not configured"
        return self.session

    # --- publishing --------------------------------------------------------------------------
    def _stamp(self) -> Time:
        if self.s.lockstep_mode:  # simulation time; real time: the wall clock (/clock carries simulation time)
            sec, nanosec = split_ns(step_to_ns(self.s.step, self.s.cfg.dt_s))
            return Time(sec=sec, nanosec=nanosec)
        return self.get_clock().now().to_msg()

    def _header(self) -> Header:
        return Header(stamp=self._stamp())

    def _publish_outputs(self) -> None:
        # the controller's inputs first (speed, then feedback: it answers the feedback at once), then what only
        # the passive readers take: /clock and plant/state go out while the controller computes
        out, header = self.s.sim.outputs(), self._header()
        self.pub_speed.publish(convert.vehicle_speed(out, header))
        self.pub_feedback.publish(convert.drive_feedback(out, header))
        self.s.last_published_s = self.stepping_last_s = time.monotonic()
        self.stepping_first_s = self.stepping_first_s or self.stepping_last_s
        sec, nanosec = split_ns(step_to_ns(out.step, self.s.cfg.dt_s))
        self.pub_clock.publish(convert.clock(Time(sec=sec, nanosec=nanosec)))
        self.pub_state.publish(convert.drive_train_state(out, header))
        self.published_steps += 1

    def _publish_diagnostics(self) -> None:
        s = self.s
        ok = not (s.error or s.fault or s.watchdog_tripped)
        message = s.error or (
            "command authority: a second publisher on drive/torque_command (being named), torque ramped to zero"
            if s.doubt_since_s is not None
            else "watchdog: torque commands late, torque ramped to zero"
        )
        values = {
            "mode": s.settings.mode.value,
            "step": s.step,
            "stale_commands": s.lockstep.duplicates,
            "applied_torque_nm": f"{s.applied_nm:.1f}",
            "published_steps": self.published_steps,  # what a supervisor drains the recorder against
            "done": str(s.done).lower(),
            "lifecycle": self.lifecycle_label,
        }
        name = f"{self.get_fully_qualified_name()}: plant"
        level = DiagnosticStatus.OK if ok else DiagnosticStatus.ERROR
        text = message if not ok else ("running" if s.started or not s.lockstep_mode else "waiting")
        st = convert.diagnostic_status(name, level, text, values, hardware_id="simulation")
        self.pub_diag.publish(convert.diagnostic_array([st], self._stamp()))

    # --- decisions of the session ------------------------------------------------------------------
    def _ramp(self) -> int:
        n = 0
        for _ in self.s.ramp():
            self._publish_outputs()
            n += 1
        return n

    def _fail(self, message: str) -> None:
        """A fault: lockstep stops the run (torque ramped to zero, every step published); real time ramps on."""
        s = self.s
        if s.done or (s.error and not s.lockstep_mode):
            return
        s.fail(message)
        self.exit_code = max(self.exit_code, s.exit_code)
        self.get_logger().error(message)
        if s.lockstep_mode:
            if s.started:
                self._ramp()
            else:
                self._publish_outputs()
            self._finish()
        else:
            self._publish_diagnostics()

    def _finish(self) -> None:
        """The run is over: final diagnostics (``done``), then the drive deactivates itself."""
        self.s.done = True
        self._publish_diagnostics()
        if self.lifecycle_label == "active":
            self.trigger_deactivate()

    def _check_authority(self) -> bool:
        endpoints = endpoints_of(self, self.sub_command.topic_name)
        message = self.s.doubt(self.authority.check(endpoints), names_known(endpoints), time.monotonic())
        if message is not None:
            self._fail(message)
        return self.s.doubt_since_s is None

    def _watch(self) -> None:
        """Every 20 ms: the authority rule, then (lockstep) the start handshake or the command timeout."""
        s, now = self.s, time.monotonic()
        if s.done or not self._check_authority() or not s.lockstep_mode:
            return
        try:
            if s.started:
                s.check_timeout(now)
                return
            matched = (
                self.pub_clock.get_subscription_count() >= s.settings.min_subscribers[0]
                and self.pub_feedback.get_subscription_count() >= max(1, s.settings.min_subscribers[1])
                and self.pub_speed.get_subscription_count() >= s.settings.min_subscribers[2]
                and self.pub_state.get_subscription_count()
                >= max(s.settings.min_subscribers[3], s.settings.wait_for_state_subscribers)
                and self.sub_command.get_publisher_count() >= 1
            )
            if s.readiness(matched, now) is Start.WAITING:
                return
        except TractionError as exc:
            self._fail(str(exc))
            return
        me = self.get_fully_qualified_name()
        clocks = [e for e in endpoints_of(self, self.pub_clock.topic_name) if e.node != me]
        if clocks:
            domain = self.context.get_domain_id()
            self._fail(
                f"lockstep: refusing to start: another /clock publisher on ROS_DOMAIN_ID {domain}: "
                f"{describe(clocks)} (one time owner per domain)"
            )
            return
        s.started = True
        matched_s, first_s = s.waited_s(now)
        commander = describe([self.authority.authorised] if self.authority.authorised else [])
        self.get_logger().info(
            f"lockstep start: readers matched {matched_s:.2f} s after activation, first step "
            f"{first_s:.2f} s after; commanded by {commander}"
        )
        self._publish_outputs()

    def _on_command(self, msg: TorqueCommand) -> None:
        decision, reason = self.s.command(int(msg.step), float(msg.torque_reference_nm), time.monotonic())
        if decision.is_fault:
            self._fail(reason)
        elif decision is Decision.APPLY and self.s.lockstep_mode:
            self._publish_outputs()
            if self.s.complete:
                self.get_logger().info(f"run complete: {self.s.step} steps")
                self._finish()
        elif decision is Decision.DUPLICATE and self.s.started and self.s.lockstep_mode and not self.s.fault:
            self.get_logger().warning(f"ignoring {reason}")

    def _realtime_tick(self) -> None:
        if self.s.done:
            return
        if self.s.tick(time.monotonic()):
            self.get_logger().error("watchdog: torque commands late, torque ramped to zero")
            self._publish_diagnostics()
        self._publish_outputs()
        if self.s.complete:
            self._finish()

    # --- what the supervisor and the summary read ----------------------------------------------------
    @property
    def done(self) -> bool:
        return self.session is not None and self.session.done

    @property
    def error(self) -> str:
        return "" if self.session is None else self.session.error

    @property
    def stepping_wall_s(self) -> float | None:
        """Wall time from the first to the last step (start-up and linger excluded); ``None`` before two steps."""
        first = self.stepping_first_s
        return None if first is None or self.stepping_last_s <= first else self.stepping_last_s - first

    def summary(self) -> dict[str, Any]:
        """Steps, messages published per control topic, the lockstep loop's wall time, the error (if any)."""
        s = self.session
        return {
            "steps": 0 if s is None else s.step,
            "published_steps": self.published_steps,
            "stepping_wall_s": self.stepping_wall_s,
            "error": self.error or self.last_error,
            "exit_code": self.exit_code,
        }


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m traction_plant.node``; the last stdout line is :meth:`PlantNode.summary`."""
    return spin_managed(PlantNode, "plant", args, lambda node: node.summary())


if __name__ == "__main__":
    sys.exit(main())
