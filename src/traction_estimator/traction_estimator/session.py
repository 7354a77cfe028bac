"""The estimator node's run-time session without ROS: parameters, the virtual sensors, identification on cue.

:class:`EstimatorSession` holds what the estimator node decides, deterministic and
testable without DDS:

* :data:`PARAMETERS` and their validation (a bad value raises
  :class:`~traction_contract.errors.ParameterError` naming the parameter and the value);
* one :class:`~traction_estimator.core.VirtualSensorCore` step per feedback sample
  (Sec. 5: virtual sensors for the wheel speeds, shaft torques and adhesion torque);
* natural identification (Sec. 4.5, Fig. 4.16) on request or automatically every
  ``identification.interval_s`` while the virtual ``T67`` vibrates more than
  ``identification.vibration_threshold_nm``; a failed one keeps the old model and says why;
* the estimator's health (:meth:`EstimatorSession.findings`) and summary.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from traction_contract.errors import IdentificationError, ParameterError
from traction_estimator.core import EstimateStatus, ModelRecord, VirtualSensorCore
from traction_estimator.estimation import load_design_stage
from traction_estimator.identification import IdentificationSettings
from traction_estimator.identification_calibration import IdentificationCalibration, load_identification_calibration
from traction_estimator.observers import ObserverPoles
from traction_runtime.findings import Finding, Level
from traction_runtime.validation import require_int_in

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
    "identification.events": (1, "vibration events (windows of successful identifications) one averages, 1-64"),
    "identification.calibration": (
        "",
        "identification-bias calibration removed before the estimate (data/identification/<name>.yaml or a "
        "path; '' = none); it holds for its own identification run (K_p, slip, contact)",
    ),
    "diagnostics_period_s": (1.0, "period of /diagnostics, s"),
}

#: the inclusive range of each numeric parameter
RANGES: dict[str, tuple[float, float]] = {
    "dt_s": (1e-5, 0.01),
    "initial_omega2_rad_s": (0.0, 1e4),
    "initial_omega3_rad_s": (0.0, 1e4),
    "observer.zeta": (1e-3, 0.999),
    "observer.frequency_scale": (0.1, 10.0),
    "observer.rigid_pole_rad_s": (0.1, 1e4),
    "observer.disturbance_pole_rad_s": (0.1, 1e4),
    "identification.window_s": (0.1, 120.0),
    "identification.interval_s": (0.0, 1e5),
    "identification.vibration_threshold_nm": (0.0, 1e7),
    "identification.min_snr": (1.0, 1e3),
    "identification.smoothing_hz": (0.01, 50.0),
    "diagnostics_period_s": (0.01, 3600.0),
}


def number(values: Mapping[str, Any], name: str) -> float:
    """``values[name]`` as a finite float within :data:`RANGES` (the error names the parameter and the value)."""
    value, (lo, hi) = values[name], RANGES[name]
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"parameter {name} must be a number, got {value!r}") from None
    if isinstance(value, bool) or not (math.isfinite(v) and lo <= v <= hi):
        raise ParameterError(f"parameter {name} must be in [{lo:g}, {hi:g}], got {value!r}")
    return v


def _calibration(name: str) -> IdentificationCalibration | None:
    """The ``identification.calibration`` parameter's calibration (``''`` = none); an error names the parameter."""
    if not name:
        return None
    try:
        return load_identification_calibration(name)
    except ParameterError as exc:
        raise ParameterError(f"parameter identification.calibration {name!r}: {exc}") from exc


@dataclass(frozen=True)
class Identified:
    """The outcome of one identification: ``ok``, the log line, the new model (``None`` if it failed)."""

    ok: bool
    message: str
    record: ModelRecord | None


class EstimatorSession:
    """The estimator's state between messages (module docstring).

    Parameters
    ----------
    values
        Parameter values (every key of :data:`PARAMETERS`).
    """

    def __init__(self, values: Mapping[str, Any]) -> None:
        missing = sorted(set(PARAMETERS) - set(values))
        if missing:
            raise ParameterError(f"estimator parameters missing: {', '.join(missing)}")
        stage = load_design_stage(str(values["design_stage_file"]) or str(values["drivetrain"]))
        w2, w3 = number(values, "initial_omega2_rad_s"), number(values, "initial_omega3_rad_s")
        if (w2 > 0) != (w3 > 0):
            raise ParameterError("give both initial_omega2_rad_s and initial_omega3_rad_s, or neither")
        poles = ObserverPoles(
            zeta=number(values, "observer.zeta"),
            frequency_scale=number(values, "observer.frequency_scale"),
            rigid_pole_rad_s=number(values, "observer.rigid_pole_rad_s"),
            disturbance_pole_rad_s=number(values, "observer.disturbance_pole_rad_s"),
        )
        band = values["identification.band_hz"]
        if not (isinstance(band, (list, tuple)) and len(band) == 2):
            raise ParameterError(f"parameter identification.band_hz must be [f_min, f_max], got {band!r}")
        self.id_settings = IdentificationSettings(
            band_hz=(float(band[0]), float(band[1])),
            min_snr=number(values, "identification.min_snr"),
            smoothing_hz=number(values, "identification.smoothing_hz"),
        )
        events = require_int_in("parameter identification.events", values["identification.events"], 1, 64)
        window_s = number(values, "identification.window_s")
        cal_name = values["identification.calibration"]
        if not isinstance(cal_name, str):
            raise ParameterError(f"parameter identification.calibration must be a string, got {cal_name!r}")
        self.core = VirtualSensorCore(
            stage,
            dt_s=number(values, "dt_s"),
            poles=poles,
            window_s=window_s,
            initial_frequencies_rad_s=(w2, w3) if w2 > 0 else None,
            events=events,
            calibration=_calibration(cal_name),
        )
        #: start-up warnings for the node's log (a calibration made for another identification run)
        self.notices: list[str] = []
        cal = self.core.calibration
        if cal is not None and (events != cal.run.records or not math.isclose(window_s, cal.run.record_s)):
            self.notices.append(
                f"identification.calibration {cal_name!r} holds for identifications of {cal.run.records} events "
                f"of {cal.run.record_s:g} s (K_p {cal.run.kp_nms_per_rad:g} N*m*s/rad, slip {cal.run.slip_m_s:g} m/s, "
                f"curve {cal.run.adhesion_condition}); this node averages {events} of {window_s:g} s: its bias "
                "correction is approximate"
            )
        self.interval_s = number(values, "identification.interval_s")
        self.vibration_threshold_nm = number(values, "identification.vibration_threshold_nm")
        self.diagnostics_period_s = number(values, "diagnostics_period_s")
        self.published = 0
        self._last_auto_step = 0

    def on_feedback(self, step: int, motor_speed_rad_s: float, torque_nm: float) -> tuple[EstimateStatus, bool]:
        """One feedback sample through the virtual sensors; returns its status and whether an automatic
        identification is due now (``interval_s`` since the last one, ``T~67`` vibrating)."""
        core = self.core
        status = core.step(int(step), float(motor_speed_rad_s), float(torque_nm))
        self.published += 1
        due = (
            self.interval_s > 0
            and status is EstimateStatus.OK
            and (step - self._last_auto_step) * core.dt_s >= self.interval_s
            and core.vibration_level_nm() >= self.vibration_threshold_nm
        )
        if due:
            self._last_auto_step = int(step)
        return status, due

    def identify(self, cause: str) -> Identified:
        """Natural identification now (``cause``: ``requested`` / ``automatic``, for the message)."""
        core = self.core
        try:
            rec = core.identify(self.id_settings)
        except IdentificationError as exc:
            text = f"{cause} identification failed, model revision {core.record.revision} kept: {exc}"
            return Identified(False, text, None)
        e = rec.estimate
        text = (
            f"{cause} identification: omega2 {rec.omega2_rad_s:.2f} rad/s, omega3 {rec.omega3_rad_s:.2f} rad/s -> "
            f"J_t' {e.jt_ratio:.4f}, c_r' {e.cr_ratio:.3f}, r_w' {e.rw_ratio:.4f} (revision {rec.revision})"
        )
        return Identified(True, text, rec)

    def findings(self) -> list[Finding]:
        """Health: WARN on bad feedback samples or a failed last identification; the counters and model."""
        core, c = self.core, self.core.counters
        bad = c.non_finite + c.out_of_order + c.step_gaps
        level, text = Level.OK, "estimating"
        if bad:
            level, text = Level.WARN, f"{bad} bad feedback samples"
        if core.log.last_error:
            level, text = Level.WARN, f"last identification failed: {core.log.last_error}"
        values = {
            "published": self.published,  # what a supervisor drains the recorder against
            **c.as_dict(),
            "model_revision": core.record.revision,
            "omega2_rad_s": f"{core.record.omega2_rad_s:.3f}",
            "omega3_rad_s": f"{core.record.omega3_rad_s:.3f}",
            "identifications": f"{core.log.successes}/{core.log.attempts}",
            "t67_std_nm": f"{core.vibration_level_nm():.1f}",
        }
        return [Finding("estimator", level, text, values, core.stage.name)]

    def summary(self) -> dict[str, Any]:
        """Counters, model and identification outcomes (printed at exit)."""
        rec, log = self.core.record, self.core.log
        return {
            "samples_published": self.published,
            **self.core.counters.as_dict(),
            "model_revision": rec.revision,
            "omega2_rad_s": rec.omega2_rad_s,
            "omega3_rad_s": rec.omega3_rad_s,
            **{f"estimate_{k}": v for k, v in rec.estimate.as_dict().items()},
            "identification_attempts": log.attempts,
            "identification_successes": log.successes,
            "identification_last_error": log.last_error,
        }
