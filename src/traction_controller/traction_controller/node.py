"""Controller node: the rclpy adapter of :class:`traction_controller.session.ControllerSession`.

Answers every ``drive/feedback`` with a ``drive/torque_command`` of the same step (the plant's lockstep), from
the slip reference, the ground speed of ``vehicle/speed`` and the wheel radius and gear ratio of ``drive/info``;
publishes ``controller/status`` (latched) on every state change and every ``status_period_s``, and
``/diagnostics``. The scheme, the speed join, NaN handling, the bumpless switch and the feedback authority (a
second drive on ``drive/feedback`` latches FAULT) are the session's; its parameters: ``PARAMETERS`` there.
A FAULT stays latched (also across *deactivate* / *activate*) until ``controller/reset_fault``
(``std_srvs/srv/Trigger``) clears it once its cause has cleared, on the same command publisher.
Run: ``python -m traction_controller.node --ros-args --params-file controller.yaml``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping
from typing import Any, ClassVar

from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger
from traction_msgs.msg import DriveFeedback, DriveTrainInfo, ReducedModel, TorqueCommand, VehicleSpeed

import traction_contract as tc
from traction_contract import convert
from traction_contract.errors import ParameterError
from traction_controller.core import State
from traction_controller.session import (
    PARAMETERS,
    RANGES,
    RUNTIME_PARAMETERS,
    STATE_LEVEL,
    Answer,
    ControllerSession,
    FaultResetError,
)
from traction_runtime.follow import Decode, endpoints_of
from traction_runtime.lifecycle import ManagedNode
from traction_runtime.spin import spin_managed
from traction_runtime.timebase import stamp_seconds


class ControllerNode(ManagedNode[ControllerSession]):
    """Traction controller of one axle (a managed node): *configure* builds the session (a bad parameter
    fails the transition, naming it), *activate* answers ``drive/feedback``, *deactivate* stops commanding."""

    UNCONFIGURED_SUMMARY: ClassVar[Mapping[str, object]] = {"steps": 0, "state": "UNCONFIGURED", "transitions": []}

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("controller", **kwargs)
        self.declare_table(PARAMETERS, RANGES, RUNTIME_PARAMETERS)
        self.add_on_set_parameters_callback(self._on_set_parameters)

    def configure_node(self) -> None:
        self.session = ControllerSession(self.values_of(PARAMETERS))
        self._last_stamp: Any = None
        self._cmd = TorqueCommand()  # reused: filled in place, nothing allocated per step
        self.pub_cmd, self.pub_status = self.publisher(tc.TORQUE_COMMAND), self.publisher(tc.CONTROLLER_STATUS)
        self.create_diagnostics()
        self._feedback_sub = self.follow(
            tc.DRIVE_FEEDBACK, self._on_feedback, tc.COMMAND_SUB_QOS.depth, history=False, decode=Decode.CDR
        )
        self._speed_sub = self.follow(
            tc.VEHICLE_SPEED, self._on_speed, tc.COMMAND_SUB_QOS.depth, history=False, decode=Decode.SCALARS
        )
        self.follow(tc.DRIVE_INFO, self._on_info, tc.LATCHED_QOS.depth)
        self.follow(tc.REDUCED_MODEL, self._on_model, tc.LATCHED_QOS.depth)
        self.create_service(Trigger, "controller/reset_fault", self._on_reset_fault)
        self.timer(float(self.configured_session.values["status_period_s"]), self._on_status_timer)
        self.timer(1.0, self._diagnose, active_only=False)

    def activate_node(self) -> None:
        self.configured_session.activate(self._feedback_sub.topic_name)
        self._publish_status()

    def deactivate_node(self) -> None:
        self._publish_status()
        self._diagnose()

    def on_fault(self, cause: str) -> None:
        """FAULT and its cause on ``controller/status`` before the error transition."""
        self.configured_session.fault(cause)
        self._publish_status()

    # --- inputs ---------------------------------------------------------------------------------------
    def _on_speed(self, m: VehicleSpeed) -> None:
        self._send(self.configured_session.on_speed(int(m.step), float(m.speed_m_s)))

    def _on_feedback(self, m: DriveFeedback) -> None:
        s = self.configured_session
        s.feedback_seen(time.monotonic())
        t = stamp_seconds(m.header.stamp.sec, m.header.stamp.nanosec)
        skip, line = s.skip_stale(t, time.time())
        if line is not None:
            self.get_logger().warning(line)
        if skip:
            return
        present = self._speed_sub.publisher_count > 0
        speed, torque = m.motor_speed_rad_s, m.electromagnetic_torque_nm
        self._send(s.on_feedback(int(m.step), t, speed, torque, present, tag=m.header))

    def _send(self, answers: list[Answer]) -> None:
        for a in answers:  # each answer carries the header of the feedback it answers
            self._last_stamp = a.tag.stamp
            cmd = self._cmd
            cmd.header, cmd.step, cmd.torque_reference_nm, cmd.saturated = a.tag, a.step, a.torque_nm, a.saturated
            self.pub_cmd.publish(cmd)
            if a.state_changed:  # FAULT an error, caution or STOP a warning, back to GO news
                core = self.configured_session.core
                self.log_at(STATE_LEVEL[core.state], f"{core.state.name}: {core.cause}")
                self._publish_status()

    def _on_info(self, m: DriveTrainInfo) -> None:
        s = self.configured_session
        was = s.core.state
        line = s.on_info(float(m.gear_ratio), float(m.wheel_radius_m), str(m.drivetrain), float(m.control_period_s))
        if line is None:
            return
        if s.core.state is State.FAULT and was is not State.FAULT:
            self.get_logger().error(f"FAULT: {line}")
            self._publish_status()
            self._diagnose()
        elif s.core.state is not State.FAULT:
            self.get_logger().info(line)

    def _on_model(self, m: ReducedModel) -> None:
        rw, cr = float(m.wheel_radius_ratio), float(m.rubber_stiffness_ratio)
        try:
            note = self.configured_session.on_wear(int(m.revision), rw, cr)
        except ParameterError as exc:
            self.get_logger().error(f"estimator/reduced_model revision {m.revision} refused: {exc}")
            return
        self.get_logger().info(f"estimator/reduced_model revision {m.revision} (r_w' {rw:.4f}, c_r' {cr:.3f}): {note}")

    def _on_reset_fault(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """``controller/reset_fault``: back to GO from a FAULT whose cause has cleared
        (:meth:`ControllerSession.reset_fault`), on the same command publisher; refused with the reason."""
        if not self.active:
            response.success, response.message = False, f"controller is {self.lifecycle_label}, not active"
            return response
        s = self.configured_session
        publishers = endpoints_of(self, self._feedback_sub.topic_name)
        try:
            response.message = s.reset_fault(time.monotonic(), publishers)
        except FaultResetError as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().warning(str(exc))
            return response
        response.success = True
        self.get_logger().info(f"GO: {response.message}")
        self._publish_status()
        self._diagnose()
        return response

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Scheme and gains at run time, bumpless (:meth:`ControllerSession.reconfigure`); refused with the reason."""
        if self.session is None or not self.configured:
            return SetParametersResult(successful=True)  # read and validated by the configure transition
        last = self.configured_session.core._last
        try:
            text = self.configured_session.reconfigure({p.name: p.value for p in params})
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.get_logger().info(
            f"reconfigured at step {self.configured_session.step}: {text} (continuing from {last:.0f} N*m)"
        )
        return SetParametersResult(successful=True)

    # --- outputs --------------------------------------------------------------------------------------
    def _on_status_timer(self) -> None:
        """Periodic status; a second drive on ``drive/feedback`` (named once discovered) or lost feedback latch
        FAULT first."""
        cause = self.configured_session.check_feedback(endpoints_of(self, self._feedback_sub.topic_name))
        cause = cause or self.configured_session.check_feedback_timeout(time.monotonic())
        if cause is not None:
            self.get_logger().error(f"FAULT: {cause}")
        self._publish_status()

    def _publish_status(self) -> None:
        self.pub_status.publish(convert.controller_status(self.configured_session.status(), self._last_stamp))

    def _diagnose(self) -> None:
        self.publish_health(self._last_stamp or convert.stamp(0))


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m traction_controller.node``."""
    return spin_managed(ControllerNode, "controller", args)


if __name__ == "__main__":
    sys.exit(main())
