"""Controller node: a control scheme, the readhesion front end and the state machine on the topic contract.

Answers every ``drive/feedback`` at once with a ``drive/torque_command`` of the
same step (the plant's lockstep), from the slip reference, the ground speed of
``vehicle/speed`` and the wheel radius and gear ratio of ``drive/info``.
Publishes ``controller/status`` (latched) on every state change and every
``status_period_s``. The scheme (``standard_pi``/``standard``, ``passive``,
``modal_state``) runs in :class:`traction_controller.core.TractionControllerCore`
with the advanced readhesion front end and the looping state machine
(GO / PROCEED WITH CAUTION / STOP / FAULT, Fig. 6.17); every transition is
logged with its cause and published. A non-finite measurement moves it to
FAULT: the torque ramps to zero and the status says why. The design stage
(front-end mapping, modal-state tuning) comes from the ``drivetrain`` series.
``virtual_absorber`` is the standard PI plus the absorber mounted on the
observer's indirect-driven wheel (:mod:`traction_controller.observer_absorber`;
re-tuned on every ``estimator/reduced_model``); ``virtual_filters`` the green /
yellow / red filters switched by the state machine
(:mod:`traction_controller.virtual_filters`). Not a node scheme:
``virtual_absorber_case3`` (the exact Eq. 6.31 split, an analysis in
``traction damping-limit``; refused with a clear error).

Run: ``python -m traction_controller.node --ros-args --params-file controller.yaml``.
"""

from __future__ import annotations

import math
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.parameter import Parameter
from traction_msgs.msg import (
    ControllerStatus,
    DriveFeedback,
    DriveTrainInfo,
    ReducedModel,
    TorqueCommand,
    VehicleSpeed,
)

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
)
from traction_controller.core import Scheme, State, TractionControllerCore, build_core, wear_parameters
from traction_controller.speed import AntiWindup, PIParameters, PISpeedController, SlipReference
from traction_plant.authority import CommandAuthority, Endpoint, names_known
from traction_plant.drivetrain import DriveTrainParameters
from traction_plant.errors import ParameterError
from traction_plant.managed import ManagedNode, spin_managed

PARAMETERS: dict[str, tuple[Any, str]] = {
    "scheme": (
        "standard_pi",
        "control scheme: standard_pi (= standard), passive, modal_state, virtual_absorber, virtual_filters",
    ),
    "drivetrain": ("branched", "drive-train series of the design stage (front-end mapping, modal-state tuning)"),
    "kappa_start_s": (0.0, "modal_state: time the sliding factor kappa leaves 0 (standard controller before), s"),
    "kappa_ramp_s": (0.0, "modal_state: kappa ramp 0 -> 1 (0 = hard switching, Fig. 6.8), s"),
    "passive_coupling": (True, "modal_state, virtual_absorber: passive readhesion beyond the active limit (Fig. 6.9)"),
    "max_amplitude_nm": (30_000.0, "passive readhesion: tolerance band of the T67 envelope (T_p* > 0 above it), N*m"),
    "kp_nms_per_rad": (2000.0, "PI gain K_p (Eq. 2.1)"),
    "tn_s": (0.05, "PI reset time T_N (Eq. 2.1)"),
    "anti_windup": ("modified", "none | classic | modified (Fig. 6.6)"),
    "delta1_1_s": (20.0, "pole of the modified windup prevention"),
    "torque_limit_nm": (10_000.0, "reference-torque limit"),
    "dt_s": (1e-3, "control period"),
    "slip_reference.times_s": ([0.0, 0.4], "breakpoints of the demanded slip, s"),
    "slip_reference.slips_m_s": ([0.0, 0.75], "demanded slip at the breakpoints, m/s"),
    "gear_ratio": (4.0, "motor/wheel speed ratio until drive/info arrives"),
    "wheel_radius_m": (0.575, "wheel radius until drive/info arrives"),
    "status_period_s": (0.1, "period of controller/status"),
}


SCHEMES = {
    "standard_pi": Scheme.STANDARD,
    "standard": Scheme.STANDARD,
    "passive": Scheme.PASSIVE,
    "modal_state": Scheme.MODAL_STATE,
    "virtual_absorber": Scheme.VIRTUAL_ABSORBER,
    "virtual_filters": Scheme.VIRTUAL_FILTERS,
}
NOT_YET = ("virtual_absorber_case3",)
STATUS_SCHEME = {
    Scheme.STANDARD: ControllerStatus.SCHEME_STANDARD_PI,
    Scheme.PASSIVE: ControllerStatus.SCHEME_STANDARD_PI,
    Scheme.MODAL_STATE: ControllerStatus.SCHEME_MODAL_STATE,
    Scheme.VIRTUAL_ABSORBER: ControllerStatus.SCHEME_VIRTUAL_ABSORBER,
    Scheme.VIRTUAL_FILTERS: ControllerStatus.SCHEME_VIRTUAL_FILTERS,
}


#: parameters the running node accepts through ``set_parameters`` (the others need a restart)
RUNTIME_PARAMETERS = {
    "scheme",
    "kp_nms_per_rad",
    "tn_s",
    "anti_windup",
    "delta1_1_s",
    "kappa_start_s",
    "kappa_ramp_s",
    "passive_coupling",
    "max_amplitude_nm",
    "slip_reference.times_s",
    "slip_reference.slips_m_s",
}


def _configure(val: dict[str, Any]) -> tuple[PISpeedController, SlipReference, Scheme, TractionControllerCore]:
    """PI, slip reference, scheme and core from parameter values; ParameterError names the bad one."""
    scheme_name = str(val["scheme"])
    if scheme_name in NOT_YET:
        raise ParameterError(
            f"parameter scheme = {scheme_name!r} is not implemented yet; available: {', '.join(SCHEMES)}"
        )
    if scheme_name not in SCHEMES:
        raise ParameterError(f"parameter scheme = {scheme_name!r} is unknown; choose one of {', '.join(SCHEMES)}")
    try:
        aw = AntiWindup(str(val["anti_windup"]))
    except ValueError:
        raise ParameterError(
            f"parameter anti_windup must be none, classic or modified, got {val['anti_windup']!r}"
        ) from None
    try:
        pi = PISpeedController(
            PIParameters(
                kp_nms_per_rad=float(val["kp_nms_per_rad"]),
                tn_s=float(val["tn_s"]),
                torque_limit_nm=float(val["torque_limit_nm"]),
                anti_windup=aw,
                delta1_1_s=float(val["delta1_1_s"]),
                dt_s=float(val["dt_s"]),
            )
        )
        slip_ref = SlipReference(
            tuple(float(x) for x in val["slip_reference.times_s"]),
            tuple(float(x) for x in val["slip_reference.slips_m_s"]),
        )
        extra = {
            "kappa_start_s": float(val["kappa_start_s"]),
            "kappa_ramp_s": float(val["kappa_ramp_s"]),
            "passive_coupling": bool(val["passive_coupling"]),
            "max_amplitude_nm": float(val["max_amplitude_nm"]),
        }
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"controller parameters: {exc}") from None
    scheme = SCHEMES[scheme_name]
    return pi, slip_ref, scheme, build_core(scheme, pi.params, str(val["drivetrain"]), **extra)


class ControllerNode(ManagedNode):
    """Traction controller of one axle (a managed node).

    *configure* builds the scheme's core from the parameters (a bad one fails the
    transition, naming it); *activate* answers ``drive/feedback``; *deactivate*
    stops commanding. Only one drive may publish ``drive/feedback``: a second one
    latches FAULT (the command ramps to zero, the status names both).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("controller", **kwargs)
        for name, (default, desc) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=desc, dynamic_typing=True))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.steps = 0
        self.saturated_steps = 0
        self.model_revisions: list[int] = []
        self.reconfigurations: list[str] = []

    def configure_node(self) -> None:
        val = {name: self.get_parameter(name).value for name in PARAMETERS}
        self.values = val
        self.pi, self.slip_ref, self.scheme, self.core = _configure(val)
        self.gear_ratio = float(val["gear_ratio"])
        self.wheel_radius_m = float(val["wheel_radius_m"])
        if not (self.gear_ratio > 0 and self.wheel_radius_m > 0):
            raise ParameterError(
                f"gear_ratio and wheel_radius_m must be > 0, got {self.gear_ratio}, {self.wheel_radius_m}"
            )
        self.ground_speed_m_s: float | None = None
        self._state_seen = self.core.state
        self._last_stamp = None
        self.feedback_authority = CommandAuthority("drive/feedback")
        self._feedback_fault_named = False
        self.pub_cmd = self.create_lifecycle_publisher(TorqueCommand, TORQUE_COMMAND.name, CONTROL_QOS)
        self.pub_status = self.create_lifecycle_publisher(ControllerStatus, CONTROLLER_STATUS.name, LATCHED_QOS)
        self._feedback_sub = self.subscription(DriveFeedback, DRIVE_FEEDBACK.name, self._on_feedback, COMMAND_SUB_QOS)
        self._pending: DriveFeedback | None = None
        self._speed_step = -1
        self._speed_sub = self.subscription(VehicleSpeed, VEHICLE_SPEED.name, self._on_speed, COMMAND_SUB_QOS)
        self.subscription(DriveTrainInfo, DRIVE_INFO.name, self._on_info, LATCHED_QOS)
        self.subscription(ReducedModel, REDUCED_MODEL.name, self._on_model, LATCHED_QOS)
        # the series at the last wear estimate (a rebuilt core re-adapts to it)
        self.wear: DriveTrainParameters | None = None
        self.timer(float(val["status_period_s"]), self._on_status_timer)
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS.name, CONTROL_QOS)
        self.timer(1.0, self._publish_diagnostics, active_only=False)

    def activate_node(self) -> None:
        self.feedback_authority = CommandAuthority(self._feedback_sub.topic_name)
        self._publish_status()

    def deactivate_node(self) -> None:
        self._publish_status()
        self.active = False  # the final diagnostics say so
        self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        """Health on ``/diagnostics``: state and cause, commands published (what a supervisor drains against)."""
        core = self.core
        level = DiagnosticStatus.ERROR if core.state is State.FAULT else DiagnosticStatus.OK
        st = DiagnosticStatus(level=level, name=f"{self.get_fully_qualified_name()}: controller", message=core.cause)
        st.hardware_id = self.scheme.value
        values = {
            "state": core.state.name,
            "published": str(self.steps),
            "lifecycle": "active" if self.active else "inactive",
            "saturated_steps": str(self.saturated_steps),
        }
        st.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        arr = DiagnosticArray(status=[st])
        if self._last_stamp is not None:
            arr.header.stamp = self._last_stamp
        self.pub_diag.publish(arr)

    def on_fault(self, cause: str) -> None:
        """FAULT and its cause on ``controller/status`` before the error transition."""
        self.core.fault(getattr(self, "_step", 0), cause)
        self._publish_status()

    def _on_status_timer(self) -> None:
        """Periodic status; a second drive on ``drive/feedback`` latches FAULT first."""
        endpoints = [
            Endpoint(f"{i.node_namespace.rstrip('/')}/{i.node_name}", bytes(i.endpoint_gid).hex())
            for i in self.get_publishers_info_by_topic(self._feedback_sub.topic_name)
        ]
        problem = self.feedback_authority.check(endpoints)
        if problem is not None and not self._feedback_fault_named:
            # FAULT at once; the cause is completed once discovery names every publisher's node
            named = names_known(endpoints)
            if self.core.state is not State.FAULT:
                self.core.fault(getattr(self, "_step", 0), f"feedback authority: {problem}")
            elif named and self.core.cause.startswith("feedback authority"):
                self.core.cause = f"feedback authority: {problem}"
            self._feedback_fault_named = named
            self._state_seen = self.core.state
            if named:
                self.get_logger().error(f"FAULT: {self.core.cause}")
        self._publish_status()

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Scheme and gains at run time: a new core that continues from the last torque (bumpless).

        The new PI's integrator is set so that it outputs the last command at zero
        error, the modal state controller tracks it (joint windup prevention), the
        state machine keeps its state and history. Anything invalid is refused with
        the field and the reason; the running core is untouched then.
        """
        changes = {p.name: p.value for p in params}
        if not self.configured:
            return SetParametersResult(successful=True)  # read and validated by the configure transition
        fixed = sorted(set(changes) - RUNTIME_PARAMETERS)
        if fixed:
            return SetParametersResult(
                successful=False, reason=f"{', '.join(fixed)} cannot change at run time (restart the node)"
            )
        merged = {**self.values, **changes}
        now_s = getattr(self, "_step", 0) * float(merged["dt_s"])
        built = dict(merged)
        if SCHEMES.get(str(merged["scheme"])) in (Scheme.MODAL_STATE, Scheme.VIRTUAL_ABSORBER):
            # started by the sliding factor (Fig. 6.7): the PI drives on for 50 ms while the active
            # controller tracks it (joint windup prevention), then kappa ramps it in
            built["kappa_start_s"] = now_s + 0.05
            built["kappa_ramp_s"] = max(float(merged["kappa_ramp_s"]), 0.2)
        try:
            pi, slip_ref, scheme, core = _configure(built)
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        last = self.core._last
        # a new core starts from the design stage: back to the last wear estimate first, then continue
        adapted = f"; {core.adapt_to_wear(self.wear)}" if self.wear is not None else ""
        core.take_over_from(self.core)
        self.values, self.pi, self.slip_ref, self.scheme, self.core = merged, pi, slip_ref, scheme, core
        text = ", ".join(f"{k} = {v!r}" for k, v in sorted(changes.items())) + adapted
        self.reconfigurations.append(text)
        self.get_logger().info(
            f"reconfigured at step {getattr(self, '_step', 0)}: {text} (continuing from {last:.0f} N*m)"
        )
        return SetParametersResult(successful=True)

    def _on_model(self, m: ReducedModel) -> None:
        """A new wear estimate from the estimator: the core re-adapts (bumplessly) or says why not.

        The controller's model is its own reduction of the drive-train series at the estimated ``r_w'``,
        ``c_r'`` (:func:`traction_controller.core.design_model_at_wear`), not the estimator's five parameters.
        """
        rw, cr = float(m.wheel_radius_ratio), float(m.rubber_stiffness_ratio)
        try:
            wear = wear_parameters(str(self.values["drivetrain"]), rw, cr)
        except ParameterError as exc:
            self.get_logger().error(f"estimator/reduced_model revision {m.revision} refused: {exc}")
            return
        self.wear = wear
        note = self.core.adapt_to_wear(wear)
        self.model_revisions.append(int(m.revision))
        self.get_logger().info(f"estimator/reduced_model revision {m.revision} (r_w' {rw:.4f}, c_r' {cr:.3f}): {note}")

    def _on_info(self, m: DriveTrainInfo) -> None:
        if m.gear_ratio > 0 and m.wheel_radius_m > 0:
            self.gear_ratio, self.wheel_radius_m = float(m.gear_ratio), float(m.wheel_radius_m)

    def _on_speed(self, m: VehicleSpeed) -> None:
        self.ground_speed_m_s = float(m.speed_m_s)
        self._speed_step = m.step
        pending = self._pending
        if pending is not None and pending.step == m.step:
            self._pending = None
            self._answer(pending)

    def _on_feedback(self, m: DriveFeedback) -> None:
        # Lockstep determinism: answer step k with the ground speed of step k. The two
        # topics arrive in either order; a feedback waits (at most until the next one)
        # for its speed sample unless no vehicle/speed publisher exists at all.
        if self._pending is not None:
            self._answer(self._pending)  # its speed never came: use the latest
            self._pending = None
        if self._speed_step == m.step or self._speed_sub.get_publisher_count() == 0:
            self._answer(m)
        else:
            self._pending = m

    def _answer(self, m: DriveFeedback) -> None:
        self._last_stamp = m.header.stamp
        self._step = m.step
        core = self.core
        speed = m.motor_speed_rad_s
        ground = self.ground_speed_m_s
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        if math.isfinite(speed) and (ground is None or math.isfinite(ground)):
            v = ground if ground is not None else speed * self.wheel_radius_m / self.gear_ratio
            ref = self.slip_ref.motor_speed_reference(t, v, self.wheel_radius_m, self.gear_ratio)
        else:
            ref = float("nan")  # the core moves to FAULT and names the value
            if ground is not None and not math.isfinite(ground):
                ref = ground
        torque = core.step(int(m.step), ref, float(speed), float(m.electromagnetic_torque_nm))
        self.saturated_steps += int(core.saturated)
        cmd = TorqueCommand(header=m.header, step=m.step, torque_reference_nm=torque)
        cmd.saturated = bool(core.saturated) and core.state is not State.FAULT
        self.pub_cmd.publish(cmd)
        self.steps += 1
        if core.state is not self._state_seen:
            self._state_seen = core.state
            log = self.get_logger().error if core.state is State.FAULT else self.get_logger().warning
            log(f"{core.state.name}: {core.cause}")
            self._publish_status()

    def _publish_status(self) -> None:
        core = self.core
        st = ControllerStatus(state=int(core.state), scheme=STATUS_SCHEME[self.scheme])
        if self._last_stamp is not None:
            st.header.stamp = self._last_stamp
        st.step = getattr(self, "_step", 0)
        st.transition_cause = core.cause
        st.sliding_factor = core.kappa
        st.passive_torque_reduction_nm = core.reduction_nm
        st.adhesion_gradient_estimate_s_m = core.front.gradient_s_m
        st.closed_loop_damping_1_s = core.front.sigma_cl_1_s
        st.recommendation = int(core.front.recommendation)
        self.pub_status.publish(st)

    def summary(self) -> dict[str, Any]:
        """Steps answered, saturation and state transitions (printed at exit)."""
        if not hasattr(self, "core"):
            return {"steps": self.steps, "state": "UNCONFIGURED", "transitions": [], "error": self.last_error}
        core = self.core
        return {
            "steps": self.steps,
            "scheme": self.scheme.value,
            "saturated_steps": self.saturated_steps,
            "state": core.state.name,
            "transitions": [t.as_dict() for t in core.transitions],
            "passive_torque_reduction_nms": core.torque_lost_nms,
            "reduced_model_revisions": self.model_revisions,
            "reconfigurations": self.reconfigurations,
            "error": self.last_error,
        }


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m traction_controller.node``."""
    return spin_managed(ControllerNode, "controller", args, lambda node: node.summary())


if __name__ == "__main__":
    sys.exit(main())
