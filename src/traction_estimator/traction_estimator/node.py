"""Estimator node: virtual sensors, reduced model and natural identification on the topic contract.

Subscribes ``drive/feedback``; publishes ``estimator/virtual_sensors`` for
every accepted or rejected sample (the status field says which),
``estimator/reduced_model`` (latched) at start-up from the design stage and
after every successful identification, and ``/diagnostics``.

Natural identification (Sec. 4.5, Fig. 4.16) runs on request through the
``estimator/identify`` service (``std_srvs/srv/Trigger``) and, if
``identification.interval_s`` > 0, automatically at that interval while the
virtual ``T67`` vibrates more than ``identification.vibration_threshold_nm``.
A failed identification keeps the old model and answers why.

Run: ``python -m traction_estimator.node --ros-args --params-file estimator.yaml``.
"""

from __future__ import annotations

import math
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from std_srvs.srv import Trigger
from traction_msgs.msg import DriveFeedback, ReducedModel, VirtualSensors

from traction_contract import (
    CONTROL_QOS,
    DIAGNOSTICS,
    DRIVE_FEEDBACK,
    INPUT_QOS,
    LATCHED_QOS,
    REDUCED_MODEL,
    VIRTUAL_SENSORS,
)
from traction_estimator.core import EstimateStatus, VirtualSensorCore
from traction_estimator.estimation import load_design_stage
from traction_estimator.identification import IdentificationSettings
from traction_estimator.observers import ObserverPoles
from traction_plant.errors import IdentificationError, ParameterError
from traction_plant.managed import ManagedNode, spin_managed

PARAMETERS: dict[str, tuple[Any, str]] = {
    "drivetrain": ("branched", "drive-train series whose design stage is used (data/design/<name>.yaml)"),
    "design_stage_file": ("", "design-stage YAML overriding the built-in one ('' = built-in)"),
    "dt_s": (1e-3, "control period, s"),
    "initial_omega2_rad_s": (0.0, "omega2 of the start-up model (0 = design stage, new condition)"),
    "initial_omega3_rad_s": (0.0, "omega3 of the start-up model (0 = design stage, new condition)"),
    "observer.zeta": (0.2, "damping ratio of the oscillatory observer poles"),
    "observer.frequency_scale": (1.0, "observer pole frequency / model frequency"),
    "observer.rigid_pole_rad_s": (60.0, "real observer pole of the rigid-body speed, rad/s"),
    "observer.disturbance_pole_rad_s": (40.0, "real observer pole of the disturbance integrator, rad/s"),
    "identification.window_s": (16.0, "motor-speed history used by natural identification, s"),
    "identification.interval_s": (0.0, "automatic identification interval while vibrating, s (0 = on request only)"),
    "identification.vibration_threshold_nm": (20_000.0, "std of T~67 that counts as vibrating, N*m"),
    "identification.band_hz": ([8.0, 150.0], "search band of the maxima search, Hz"),
    "identification.min_snr": (3.0, "peak / median spectrum a mode must exceed"),
    "identification.smoothing_hz": (2.0, "Savitzky-Golay width on the spectrum, Hz"),
    "diagnostics_period_s": (1.0, "period of /diagnostics, s"),
}


def _float(name: str, value: Any, lo: float, hi: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"parameter {name} must be a number, got {value!r}") from None
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ParameterError(f"parameter {name} must be in [{lo}, {hi}], got {value!r}")
    return v


class EstimatorNode(ManagedNode):
    """Thin ROS adapter around :class:`VirtualSensorCore` (a managed node: *configure* builds the core
    from the design stage, *activate* publishes the start-up model and starts estimating)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("estimator", **kwargs)
        for name, (default, desc) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=desc, dynamic_typing=True))
        self.samples_published = 0

    def configure_node(self) -> None:
        val = {name: self.get_parameter(name).value for name in PARAMETERS}
        stage = load_design_stage(str(val["design_stage_file"]) or str(val["drivetrain"]))
        w2 = _float("initial_omega2_rad_s", val["initial_omega2_rad_s"], 0.0, 1e4)
        w3 = _float("initial_omega3_rad_s", val["initial_omega3_rad_s"], 0.0, 1e4)
        if (w2 > 0) != (w3 > 0):
            raise ParameterError("give both initial_omega2_rad_s and initial_omega3_rad_s, or neither")
        poles = ObserverPoles(
            zeta=_float("observer.zeta", val["observer.zeta"], 1e-3, 0.999),
            frequency_scale=_float("observer.frequency_scale", val["observer.frequency_scale"], 0.1, 10.0),
            rigid_pole_rad_s=_float("observer.rigid_pole_rad_s", val["observer.rigid_pole_rad_s"], 0.1, 1e4),
            disturbance_pole_rad_s=_float(
                "observer.disturbance_pole_rad_s", val["observer.disturbance_pole_rad_s"], 0.1, 1e4
            ),
        )
        band = val["identification.band_hz"]
        if not (isinstance(band, (list, tuple)) and len(band) == 2):
            raise ParameterError(f"parameter identification.band_hz must be [f_min, f_max], got {band!r}")
        self.id_settings = IdentificationSettings(
            band_hz=(float(band[0]), float(band[1])),
            min_snr=_float("identification.min_snr", val["identification.min_snr"], 1.0, 1e3),
            smoothing_hz=_float("identification.smoothing_hz", val["identification.smoothing_hz"], 0.01, 50.0),
        )
        self.core = VirtualSensorCore(
            stage,
            dt_s=_float("dt_s", val["dt_s"], 1e-5, 0.01),
            poles=poles,
            window_s=_float("identification.window_s", val["identification.window_s"], 0.1, 120.0),
            initial_frequencies_rad_s=(w2, w3) if w2 > 0 else None,
        )
        self.interval_s = _float("identification.interval_s", val["identification.interval_s"], 0.0, 1e5)
        self.vib_threshold = _float(
            "identification.vibration_threshold_nm", val["identification.vibration_threshold_nm"], 0.0, 1e7
        )
        self.samples_published = 0
        self._last_auto_step = 0
        self.pub_vs = self.create_lifecycle_publisher(VirtualSensors, VIRTUAL_SENSORS.name, CONTROL_QOS)
        self.pub_model = self.create_lifecycle_publisher(ReducedModel, REDUCED_MODEL.name, LATCHED_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS.name, CONTROL_QOS)
        self.subscription(DriveFeedback, DRIVE_FEEDBACK.name, self._on_feedback, INPUT_QOS)
        self.create_service(Trigger, "estimator/identify", self._on_identify)
        period_s = _float("diagnostics_period_s", val["diagnostics_period_s"], 0.01, 3600.0)
        self.timer(period_s, self._diagnose, active_only=False)
        self._msg = VirtualSensors()

    def activate_node(self) -> None:
        self._publish_model()

    def deactivate_node(self) -> None:
        self.active = False  # the final diagnostics say so
        self._diagnose()

    # --- real time ----------------------------------------------------------------------------
    def _on_feedback(self, m: DriveFeedback) -> None:
        core = self.core
        status = core.step(int(m.step), float(m.motor_speed_rad_s), float(m.electromagnetic_torque_nm))
        r = core.reading
        out = self._msg
        out.header = m.header
        out.step = m.step
        out.status = int(status)
        out.model_revision = core.record.revision
        out.motor_speed_rad_s = r.motor_speed_rad_s
        out.direct_wheel_speed_rad_s = r.direct_wheel_speed_rad_s
        out.indirect_wheel_speed_rad_s = r.indirect_wheel_speed_rad_s
        out.hollow_shaft_torque_nm = r.hollow_shaft_torque_nm
        out.wheelset_shaft_torque_nm = r.wheelset_shaft_torque_nm
        out.adhesion_torque_nm = r.adhesion_torque_nm
        self.pub_vs.publish(out)
        self.samples_published += 1
        if status is EstimateStatus.INPUT_REJECTED:
            self.get_logger().warning(
                f"feedback step {m.step} rejected (speed {m.motor_speed_rad_s!r}, torque "
                f"{m.electromagnetic_torque_nm!r}); {core.counters.as_dict()}",
                throttle_duration_sec=1.0,
            )
        if self.interval_s > 0 and status is EstimateStatus.OK:
            due = (m.step - self._last_auto_step) * core.dt_s >= self.interval_s
            if due and core.vibration_level_nm() >= self.vib_threshold:
                self._last_auto_step = int(m.step)
                self._identify("automatic")

    # --- intervals ----------------------------------------------------------------------------
    def _identify(self, cause: str) -> tuple[bool, str]:
        try:
            rec = self.core.identify(self.id_settings)
        except IdentificationError as exc:
            msg = f"{cause} identification failed, model revision {self.core.record.revision} kept: {exc}"
            self.get_logger().warning(msg)
            return False, msg
        self._publish_model()
        e = rec.estimate
        msg = (
            f"{cause} identification: omega2 {rec.omega2_rad_s:.2f} rad/s, omega3 {rec.omega3_rad_s:.2f} rad/s -> "
            f"J_t' {e.jt_ratio:.4f}, c_r' {e.cr_ratio:.3f}, r_w' {e.rw_ratio:.4f} (revision {rec.revision})"
        )
        self.get_logger().info(msg)
        return True, msg

    def _on_identify(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if not self.active:
            response.success, response.message = False, f"estimator is {self.lifecycle_label}, not active"
            return response
        response.success, response.message = self._identify("requested")
        return response

    def _publish_model(self) -> None:
        rec = self.core.record
        m, e = rec.model, rec.estimate
        msg = ReducedModel()
        # stamped like its input (the last feedback: simulation time in lockstep runs), as the controller and
        # monitor stamp theirs; zero for the start-up model, before any feedback
        msg.header.stamp = self._msg.header.stamp
        msg.revision = rec.revision
        msg.method = int(m.method)
        msg.j1_kgm2, msg.c1_nm_per_rad, msg.j2_kgm2 = m.j1_kgm2, m.c1_nm_per_rad, m.j2_kgm2
        msg.c2_nm_per_rad, msg.j3_kgm2 = m.c2_nm_per_rad, m.j3_kgm2
        msg.gear_ratio = m.gear_ratio
        msg.omega2_rad_s, msg.omega3_rad_s = rec.omega2_rad_s, rec.omega3_rad_s
        msg.total_inertia_kgm2 = e.total_inertia_kgm2
        msg.rubber_stiffness_ratio, msg.wheel_radius_ratio = e.cr_ratio, e.rw_ratio
        msg.phi33 = self.core.stage.phi33
        self.pub_model.publish(msg)

    def _diagnose(self) -> None:
        core = self.core
        c = core.counters
        bad = c.non_finite + c.out_of_order + c.step_gaps
        level = DiagnosticStatus.OK
        text = "estimating"
        if bad:
            level, text = DiagnosticStatus.WARN, f"{bad} bad feedback samples"
        if core.log.last_error:
            level, text = DiagnosticStatus.WARN, f"last identification failed: {core.log.last_error}"
        name = f"{self.get_fully_qualified_name()}: estimator"
        st = DiagnosticStatus(level=level, name=name, message=text, hardware_id=core.stage.name)
        values = {
            # what a supervisor drains the recorder against once the node is no longer active
            "published": str(self.samples_published),
            "lifecycle": "active" if self.active else "inactive",
            **{k: str(v) for k, v in c.as_dict().items()},
            "model_revision": str(core.record.revision),
            "omega2_rad_s": f"{core.record.omega2_rad_s:.3f}",
            "omega3_rad_s": f"{core.record.omega3_rad_s:.3f}",
            "identifications": f"{core.log.successes}/{core.log.attempts}",
            "t67_std_nm": f"{core.vibration_level_nm():.1f}",
        }
        st.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        arr = DiagnosticArray()
        arr.header.stamp = self._msg.header.stamp  # the last feedback's, like the reduced model
        arr.status = [st]
        self.pub_diag.publish(arr)

    def summary(self) -> dict[str, Any]:
        """Counters, model and identification outcomes (printed at exit)."""
        if not hasattr(self, "core"):
            return {"samples_published": self.samples_published, "error": self.last_error}
        rec = self.core.record
        return {
            "samples_published": self.samples_published,
            **self.core.counters.as_dict(),
            "model_revision": rec.revision,
            "omega2_rad_s": rec.omega2_rad_s,
            "omega3_rad_s": rec.omega3_rad_s,
            **{f"estimate_{k}": v for k, v in rec.estimate.as_dict().items()},
            "identification_attempts": self.core.log.attempts,
            "identification_successes": self.core.log.successes,
            "identification_last_error": self.core.log.last_error,
        }


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m traction_estimator.node`` / ``estimator_node``."""
    return spin_managed(EstimatorNode, "estimator", args, lambda node: node.summary())


if __name__ == "__main__":
    sys.exit(main())
