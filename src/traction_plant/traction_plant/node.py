"""Plant node: the rclpy adapter of :class:`traction_plant.drive.DriveSession` (which holds the policy: lockstep
handshake, command decisions, authority, watchdog, ramp to zero, health); this module converts, asks the graph and
publishes. Run: ``python -m traction_plant.node --ros-args --params-file plant.yaml``.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from std_msgs.msg import Header
from traction_msgs.msg import TorqueCommand

import traction_contract as tc
from traction_contract import convert
from traction_plant.config import PLANT_PARAMETER_DEFAULTS, PLANT_PARAMETER_DESCRIPTIONS, plant_config_from_parameters
from traction_plant.drive import NO_RUN, DriveSession
from traction_plant.errors import TractionError
from traction_plant.lockstep import Decision
from traction_plant.managed import ManagedNode, endpoints_of, spin_managed
from traction_plant.timebase import step_to_ns


class PlantNode(ManagedNode[DriveSession]):
    """Simulated drive on the topic contract (a managed node): *configure* builds the session, *activate*
    starts the lockstep handshake or the real-time timer, *deactivate* mid-run ramps the torque to zero
    (every step published); a finished run deactivates itself."""

    UNCONFIGURED_SUMMARY = NO_RUN

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("plant", **kwargs)
        self.declare_table({n: (d, PLANT_PARAMETER_DESCRIPTIONS[n]) for n, d in PLANT_PARAMETER_DEFAULTS.items()})
        self._t_node = time.monotonic()

    def configure_node(self) -> None:
        cfg, settings = plant_config_from_parameters(self.values_of(PLANT_PARAMETER_DEFAULTS))
        self.session = DriveSession(cfg, settings, self._t_node)
        self.pub_clock, self.pub_feedback = self.publisher(tc.CLOCK), self.publisher(tc.DRIVE_FEEDBACK)
        self.pub_speed, self.pub_state = self.publisher(tc.VEHICLE_SPEED), self.publisher(tc.PLANT_STATE)
        self.pub_info = self.publisher(tc.DRIVE_INFO)
        self.create_diagnostics()
        self.sub_command = self.subscribe(tc.TORQUE_COMMAND, self._on_command, tc.COMMAND_SUB_QOS)
        self.timer(0.02, self._watch)
        if not self.s.lockstep_mode:
            self.timer(cfg.dt_s, self._realtime_tick)
        self.timer(1.0, self._diagnose, active_only=False)

    def activate_node(self) -> None:
        self.s.activate(time.monotonic(), self.sub_command.topic_name)
        cfg, gear_ratio = self.s.cfg, self.s.sim.model.dt.gear_ratio()
        self.pub_info.publish(convert.drive_train_info(cfg.drivetrain, cfg.dt_s, gear_ratio, self._header()))

    def deactivate_node(self) -> None:
        """The drive is switched off mid-run: the torque ramps to zero (every step published)."""
        if not self.s.done and self.s.started:
            steps = self.s.ramp(self._publish_outputs)
            self.get_logger().info(f"deactivated at step {self.s.step}: torque ramped to zero in {steps} steps")
        self.s.done = True
        self._diagnose()

    def _header(self) -> Header:
        ns = self.s.stamp_ns  # simulation time in lockstep, the wall clock in real time
        return Header(stamp=self.get_clock().now().to_msg() if ns is None else convert.stamp(ns))

    def _publish_outputs(self) -> None:
        # the controller's inputs first (speed, then feedback: it answers at once), then the passive readers'
        out, header = self.s.sim.outputs(), self._header()
        self.pub_speed.publish(convert.vehicle_speed(out, header))
        self.pub_feedback.publish(convert.drive_feedback(out, header))
        self.s.published(time.monotonic())
        self.pub_clock.publish(convert.clock(convert.stamp(step_to_ns(out.step, self.s.cfg.dt_s))))
        self.pub_state.publish(convert.drive_train_state(out, header))

    def _diagnose(self) -> None:
        self.publish_health(self._header().stamp)

    def _fail(self, message: str) -> None:
        """A fault: lockstep stops the run (torque ramped to zero, every step published); real time ramps on."""
        if not self.s.fail(message):
            return
        self.exit_code = max(self.exit_code, self.s.exit_code)
        self.get_logger().error(message)
        if not self.s.lockstep_mode:
            return self._diagnose()
        if not self.s.started:
            self._publish_outputs()  # the step the fault stopped at
        self.s.ramp(self._publish_outputs)
        self._finish()

    def _finish(self) -> None:
        """The run is over: final diagnostics (``done``), then the drive deactivates itself."""
        self.s.done = True
        self._diagnose()
        if self.lifecycle_label == "active":
            self.trigger_deactivate()

    def _watch(self) -> None:
        """Every 20 ms: the authority rule, then (lockstep) the start handshake or the command timeout."""
        s, now = self.s, time.monotonic()
        if (message := s.doubt(endpoints_of(self, self.sub_command.topic_name), now)) is not None:
            self._fail(message)
        if s.done or s.doubt_since_s is not None or not s.lockstep_mode:
            return
        try:
            if s.started:
                return s.check_timeout(now)
            readers = [p.get_subscription_count() for p in (self.pub_clock, self.pub_feedback, self.pub_speed)]
            readers += [self.pub_state.get_subscription_count(), self.sub_command.get_publisher_count()]
            matched = s.readers_matched(*readers)
            clocks = lambda: endpoints_of(self, self.pub_clock.topic_name)  # noqa: E731
            started = s.try_start(now, matched, clocks, self.get_fully_qualified_name(), self.context.get_domain_id())
        except TractionError as exc:
            return self._fail(str(exc))
        if started is not None:
            self.get_logger().info(started)
            self._publish_outputs()

    def _advanced(self) -> None:
        """One step simulated: publish it; the end of the scenario finishes the run."""
        self._publish_outputs()
        if self.s.complete:
            self.get_logger().info(f"run complete: {self.s.step} steps")
            self._finish()

    def _on_command(self, msg: TorqueCommand) -> None:
        decision, reason = self.s.command(int(msg.step), float(msg.torque_reference_nm), time.monotonic())
        if decision.is_fault:
            self._fail(reason)
        elif decision is Decision.APPLY and self.s.lockstep_mode:
            self._advanced()
        elif decision is Decision.DUPLICATE:
            self.get_logger().warning(f"ignoring {reason}")

    def _realtime_tick(self) -> None:
        if self.s.done:
            return
        if self.s.tick(time.monotonic()):
            self.get_logger().error("watchdog: torque commands late, torque ramped to zero")
            self._diagnose()
        self._advanced()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m traction_plant.node``; the last stdout line is :meth:`PlantNode.summary`."""
    return spin_managed(PlantNode, "plant", args)


if __name__ == "__main__":
    sys.exit(main())
