"""Controller node: the thin rclpy adapter around :class:`traction_controller.session.ControllerSession`.

Answers every ``drive/feedback`` with a ``drive/torque_command`` of the same step (the plant's lockstep), from
the slip reference, the ground speed of ``vehicle/speed`` and the wheel radius and gear ratio of ``drive/info``;
publishes ``controller/status`` (latched) on every state change and every ``status_period_s``, and
``/diagnostics``. The scheme, the speed join, NaN handling and the bumpless switch are the session's
(:mod:`traction_controller.session`); schemes and their parameters: ``PARAMETERS`` there. Only one drive may
publish ``drive/feedback``: a second one latches FAULT (the command ramps to zero, the status names both).

Run: ``python -m traction_controller.node --ros-args --params-file controller.yaml``.
"""

from __future__ import annotations

import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.parameter import Parameter
from traction_msgs.msg import ControllerStatus, DriveFeedback, DriveTrainInfo, ReducedModel, TorqueCommand, VehicleSpeed

from traction_contract import (
    COMMAND_SUB_QOS,
    CONTROL_QOS,
    CONTROLLER_STATUS,
    DIAGNOSTICS,
    DRIVE_FEEDBACK,
    DRIVE_INFO,
    LATCHED_QOS,
    REDUCED_MODEL,
    TORQUE_COMMAND,
    VEHICLE_SPEED,
    convert,
)
from traction_controller.core import Scheme, State
from traction_controller.session import PARAMETERS, Answer, ControllerSession
from traction_plant.authority import CommandAuthority, names_known
from traction_plant.errors import ParameterError
from traction_plant.managed import ManagedNode, endpoints_of, spin_managed

STATUS_SCHEME = {
    Scheme.STANDARD: ControllerStatus.SCHEME_STANDARD_PI,
    Scheme.PASSIVE: ControllerStatus.SCHEME_STANDARD_PI,
    Scheme.MODAL_STATE: ControllerStatus.SCHEME_MODAL_STATE,
    Scheme.VIRTUAL_ABSORBER: ControllerStatus.SCHEME_VIRTUAL_ABSORBER,
    Scheme.VIRTUAL_FILTERS: ControllerStatus.SCHEME_VIRTUAL_FILTERS,
}


class ControllerNode(ManagedNode):
    """Traction controller of one axle (a managed node): *configure* builds the session (a bad parameter
    fails the transition, naming it), *activate* answers ``drive/feedback``, *deactivate* stops commanding."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("controller", **kwargs)
        for name, (default, desc) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=desc, dynamic_typing=True))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.session: ControllerSession | None = None

    def configure_node(self) -> None:
        self.session = ControllerSession({name: self.get_parameter(name).value for name in PARAMETERS})
        self._last_stamp: Any = None
        self._named = False
        self.pub_cmd = self.create_lifecycle_publisher(TorqueCommand, TORQUE_COMMAND.name, CONTROL_QOS)
        self.pub_status = self.create_lifecycle_publisher(ControllerStatus, CONTROLLER_STATUS.name, LATCHED_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS.name, CONTROL_QOS)
        self._feedback_sub = self.subscription(DriveFeedback, DRIVE_FEEDBACK.name, self._on_feedback, COMMAND_SUB_QOS)
        self._speed_sub = self.subscription(VehicleSpeed, VEHICLE_SPEED.name, self._on_speed, COMMAND_SUB_QOS)
        self.subscription(DriveTrainInfo, DRIVE_INFO.name, self._on_info, LATCHED_QOS)
        self.subscription(ReducedModel, REDUCED_MODEL.name, self._on_model, LATCHED_QOS)
        self.authority = CommandAuthority(self._feedback_sub.topic_name)
        self.timer(float(self.s.values["status_period_s"]), self._on_status_timer)
        self.timer(1.0, self._publish_diagnostics, active_only=False)

    @property
    def s(self) -> ControllerSession:
        assert self.session is not None, "not configured"
        return self.session

    def activate_node(self) -> None:
        self.authority = CommandAuthority(self._feedback_sub.topic_name)
        self._publish_status()

    def deactivate_node(self) -> None:
        self._publish_status()
        self.active = False  # the final diagnostics say so
        self._publish_diagnostics()

    def on_fault(self, cause: str) -> None:
        """FAULT and its cause on ``controller/status`` before the error transition."""
        self.s.fault(cause)
        self._publish_status()

    # --- inputs ---------------------------------------------------------------------------------------
    def _on_speed(self, m: VehicleSpeed) -> None:
        self._send(self.s.on_speed(int(m.step), float(m.speed_m_s)))

    def _on_feedback(self, m: DriveFeedback) -> None:
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        present = self._speed_sub.get_publisher_count() > 0
        speed, torque = m.motor_speed_rad_s, m.electromagnetic_torque_nm
        self._send(self.s.on_feedback(int(m.step), t, speed, torque, present, tag=m.header))

    def _send(self, answers: list[Answer]) -> None:
        for a in answers:  # each answer carries the header of the feedback it answers
            self._last_stamp = a.tag.stamp
            self.pub_cmd.publish(
                TorqueCommand(header=a.tag, step=a.step, torque_reference_nm=a.torque_nm, saturated=a.saturated)
            )
            if a.state_changed:
                core = self.s.core
                (self.get_logger().error if core.state is State.FAULT else self.get_logger().warning)(
                    f"{core.state.name}: {core.cause}"
                )
                self._publish_status()

    def _on_info(self, m: DriveTrainInfo) -> None:
        self.s.on_info(float(m.gear_ratio), float(m.wheel_radius_m))

    def _on_model(self, m: ReducedModel) -> None:
        rw, cr = float(m.wheel_radius_ratio), float(m.rubber_stiffness_ratio)
        try:
            note = self.s.on_wear(int(m.revision), rw, cr)
        except ParameterError as exc:
            self.get_logger().error(f"estimator/reduced_model revision {m.revision} refused: {exc}")
            return
        self.get_logger().info(f"estimator/reduced_model revision {m.revision} (r_w' {rw:.4f}, c_r' {cr:.3f}): {note}")

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Scheme and gains at run time, bumpless (:meth:`ControllerSession.reconfigure`); refused with the reason."""
        if self.session is None or not self.configured:
            return SetParametersResult(successful=True)  # read and validated by the configure transition
        last = self.s.core._last
        try:
            text = self.s.reconfigure({p.name: p.value for p in params})
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.get_logger().info(f"reconfigured at step {self.s.step}: {text} (continuing from {last:.0f} N*m)")
        return SetParametersResult(successful=True)

    # --- outputs --------------------------------------------------------------------------------------
    def _on_status_timer(self) -> None:
        """Periodic status; a second drive on ``drive/feedback`` latches FAULT first, named once discovered."""
        endpoints = endpoints_of(self, self._feedback_sub.topic_name)
        problem = self.authority.check(endpoints)
        if problem is not None and not self._named:
            core = self.s.core
            if core.state is not State.FAULT:
                self.s.fault(f"feedback authority: {problem}")
            elif core.cause.startswith("feedback authority"):
                core.cause = f"feedback authority: {problem}"
            self._named = names_known(endpoints)
            if self._named:
                self.get_logger().error(f"FAULT: {core.cause}")
        self._publish_status()

    def _publish_status(self) -> None:
        s, core = self.s, self.s.core
        st = ControllerStatus(state=int(core.state), scheme=STATUS_SCHEME[s.scheme], step=s.step)
        if self._last_stamp is not None:
            st.header.stamp = self._last_stamp
        st.transition_cause, st.sliding_factor, st.passive_torque_reduction_nm = (
            core.cause,
            core.kappa,
            core.reduction_nm,
        )
        st.adhesion_gradient_estimate_s_m = core.front.gradient_s_m
        st.closed_loop_damping_1_s = core.front.sigma_cl_1_s
        st.recommendation = int(core.front.recommendation)
        self.pub_status.publish(st)

    def _publish_diagnostics(self) -> None:
        """Health: state and cause, commands published (what a supervisor drains the recorder against)."""
        s, core = self.s, self.s.core
        level = DiagnosticStatus.ERROR if core.state is State.FAULT else DiagnosticStatus.OK
        values = {
            "state": core.state.name,
            "published": s.answered,
            "lifecycle": "active" if self.active else "inactive",
        }
        values["saturated_steps"] = s.saturated_steps
        st = convert.diagnostic_status(f"{self.get_fully_qualified_name()}: controller", level, core.cause, values)
        st.hardware_id = s.scheme.value
        self.pub_diag.publish(convert.diagnostic_array([st], self._last_stamp or DiagnosticArray().header.stamp))

    def summary(self) -> dict[str, Any]:
        """Steps answered, saturation and state transitions (printed at exit)."""
        if self.session is None:
            return {"steps": 0, "state": "UNCONFIGURED", "transitions": [], "error": self.last_error}
        return {**self.s.summary(), "error": self.last_error}


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m traction_controller.node``."""
    return spin_managed(ControllerNode, "controller", args, lambda node: node.summary())


if __name__ == "__main__":
    sys.exit(main())
