"""Plant node: the rclpy adapter of :class:`traction_plant.drive.DriveSession` (the lockstep handshake, command
decisions, authority, watchdog, ramp to zero and health). ``python -m traction_plant.node --params-file plant.yaml``.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from std_msgs.msg import Header
from traction_msgs.msg import TorqueCommand

import traction_contract as tc
from traction_contract import convert
from traction_contract.errors import TractionError
from traction_plant.config import (
    PLANT_PARAMETER_DEFAULTS,
    PLANT_PARAMETER_DESCRIPTIONS,
    PLANT_PARAMETER_RANGES,
    plant_config_from_parameters,
)
from traction_plant.drive import NO_RUN, DriveSession
from traction_runtime.authority import Endpoint
from traction_runtime.follow import Decode, endpoints_of
from traction_runtime.lifecycle import ManagedNode
from traction_runtime.spin import spin_managed


class PlantNode(ManagedNode[DriveSession]):
    """Simulated drive on the topic contract (a managed node): *configure* builds the session, *activate*
    starts the lockstep handshake or the real-time timer, *deactivate* mid-run ramps the torque to zero
    (every step published); a finished run deactivates itself. It is the session's
    :class:`~traction_plant.drive.DriveIO`."""

    UNCONFIGURED_SUMMARY = NO_RUN

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("plant", **kwargs)
        descriptions = PLANT_PARAMETER_DESCRIPTIONS
        self.declare_table(
            {n: (d, descriptions[n]) for n, d in PLANT_PARAMETER_DEFAULTS.items()}, PLANT_PARAMETER_RANGES
        )
        self._t_node = time.monotonic()

    def configure_node(self) -> None:
        cfg, settings = plant_config_from_parameters(self.values_of(PLANT_PARAMETER_DEFAULTS))
        self.session = DriveSession(cfg, settings, self._t_node)
        self._msgs = convert.DriveMessages(len(cfg.drivetrain.inertia_names), len(cfg.drivetrain.shaft_names))
        self.pub_clock, self.pub_feedback = self.publisher(tc.CLOCK), self.publisher(tc.DRIVE_FEEDBACK)
        self.pub_speed, self.pub_state = self.publisher(tc.VEHICLE_SPEED), self.publisher(tc.PLANT_STATE)
        self.pub_info = self.publisher(tc.DRIVE_INFO)
        self.create_diagnostics()
        # with history: a step-0 command sent before this reader's side of discovery completed still arrives
        self.sub_command = self.follow(
            tc.TORQUE_COMMAND, self._on_command, tc.COMMAND_SUB_QOS.depth, decode=Decode.SCALARS
        )
        self.timer(0.02, self._watch)
        if not self.configured_session.lockstep_mode:
            self.timer(cfg.dt_s, lambda: self.configured_session.on_tick(time.monotonic(), self))
        self.timer(1.0, self.report_health, active_only=False)

    def activate_node(self) -> None:
        self.configured_session.activate(time.monotonic(), self.sub_command.topic_name)
        cfg, gear_ratio = self.configured_session.cfg, self.configured_session.sim.model.dt.gear_ratio()
        self.pub_info.publish(convert.drive_train_info(cfg.drivetrain, cfg.dt_s, gear_ratio, self._header()))
        if not self.configured_session.lockstep_mode and not self.configured_session.started:
            self.publish_step()  # real time: step 0 too (the timer publishes 1, 2, ...), as lockstep does

    def deactivate_node(self) -> None:
        """The drive is switched off mid-run: the torque ramps to zero (every step published)."""
        if not self.configured_session.done and self.configured_session.started:
            steps = self.configured_session.ramp(self.publish_step)
            self.get_logger().info(
                f"deactivated at step {self.configured_session.step}: torque ramped to zero in {steps} steps"
            )
        self.configured_session.done = True
        self.report_health()

    # --- the session's DriveIO ------------------------------------------------------------------------
    @property
    def logger(self) -> Any:
        return self.get_logger()

    def publish_step(self) -> None:
        # the controller's inputs first (speed, then feedback: it answers at once), then the passive readers'
        msgs = self._msgs  # reused: filled in place, nothing allocated per step
        msgs.fill(self.configured_session.sim.outputs(), self.configured_session.stamp_ns)
        self.pub_speed.publish(msgs.speed)
        self.pub_feedback.publish(msgs.feedback)
        self.configured_session.published(time.monotonic())
        if (
            self.configured_session.lockstep_mode
        ):  # /clock paces a lockstep graph; in real time every node runs on wall time
            self.pub_clock.publish(msgs.clock)
        self.pub_state.publish(msgs.state)

    def report_health(self) -> None:
        self.publish_health(self._header().stamp)

    def end_run(self) -> None:
        self.exit_code = max(self.exit_code, self.configured_session.exit_code)
        if self.lifecycle_label == "active":
            self.trigger_deactivate()

    # --- callbacks ------------------------------------------------------------------------------------
    def _header(self) -> Header:
        return Header(
            stamp=convert.stamp(self.configured_session.stamp_ns)
        )  # simulation time, as /clock, in both modes

    def _on_command(self, msg: TorqueCommand) -> None:
        self.configured_session.on_command(int(msg.step), float(msg.torque_reference_nm), time.monotonic(), self)

    def _clocks(self) -> list[Endpoint]:
        return endpoints_of(self, self.pub_clock.topic_name)

    def _watch(self) -> None:
        """Every 20 ms: the authority rule, then (lockstep) the start handshake or the command timeout."""
        s, now = self.configured_session, time.monotonic()
        if (message := s.check_authority(endpoints_of(self, self.sub_command.topic_name), now)) is not None:
            s.on_fault(message, self)
        if (message := s.check_command_source(self.sub_command.publisher_count, now)) is not None:
            s.on_fault(message, self)
        if s.done or s.authority_fault_since_s is not None or not s.lockstep_mode:
            return
        try:
            if s.started:
                return s.check_timeout(now)
            readers = [p.get_subscription_count() for p in (self.pub_clock, self.pub_feedback, self.pub_speed)]
            readers += [self.pub_state.get_subscription_count(), self.sub_command.publisher_count]
            me, domain = self.get_fully_qualified_name(), self.context.get_domain_id()
            started = s.try_start(now, s.readers_matched(*readers), self._clocks, me, domain)
        except TractionError as exc:
            return s.on_fault(str(exc), self)
        if started is not None:
            self.get_logger().info(started)
            self.publish_step()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m traction_plant.node``; the last stdout line is :meth:`PlantNode.summary`."""
    return spin_managed(PlantNode, "plant", args)


if __name__ == "__main__":
    sys.exit(main())
