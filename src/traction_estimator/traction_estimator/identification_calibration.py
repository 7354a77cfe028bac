"""The natural identification's own bias, calibrated at the design stage and removed (Sec. 4.5).

The identification record is taken under the identification run's own loop (Fig. 4.17: the PI speed
controller with ``K_p`` lowered, the contact on the falling branch), and the frequencies it reads are the
closed loop's, not the drive-train's: the seed takes them "to a sufficient extent" (Sec. 4.5), but the
parameter estimation (Eq. 4.48-4.56) wants the drive-train's own ``omega2``, ``omega3``, and ``c_r'`` moves
``omega2`` only as about ``c_r'^0.22``, so a bias of 0.5 % in ``omega2`` is 2-3 % in ``c_r'``.

The bias is a property of the drive series and of the identification run, like the mode-shape signature
of the design stage: it is measured once, on the series' model, by simulating that run at several wear
states and identifying each (``python tools/identification_study.py --calibrate``), and stored with the run
it holds for (``data/identification/<drive>.yaml``). In operation :meth:`IdentificationCalibration.correct`
divides the identified frequencies by ``1 + bias``, the bias interpolated (linearly in ``c_r'``, held at
the ends) at the wear state estimated from them, iterated to a fixed point (the bias varies slowly with the
state: three passes come within 1e-7 of it, five within 1e-10).

Why the bias is simulated and not computed from a linear model (``tools/identification_study.py``'s last
lines, K_p 250): the linear closed loop's pole nearest ``omega2`` lies +0.8 % above it, where the runs'
fitted peak lies -0.36 to +0.24 %; the expected Welch spectrum of the linear closed loop driven by the
contact's fluctuation (a Lyapunov autocovariance through the same resonance fit) still misses the runs by
0.2-0.5 %: under slip-stick the wheelset mode runs in a limit cycle that no linearisation at one gradient
holds (estimator README).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from traction_contract.errors import ParameterError
from traction_estimator.estimation import DesignStage
from traction_plant.params_io import dataclass_from_mapping, read_named_yaml
from traction_runtime.validation import require_fields_positive, require_int_in

CALIBRATION_DIR = Path(__file__).parent / "data" / "identification"
SCHEMA_VERSION = 1


@dataclass(frozen=True)
class IdentificationRun:
    """How the identification records are taken: the run a calibration holds for.

    Parameters
    ----------
    kp_nms_per_rad, tn_s
        The speed PI of the identification run (``K_p`` lowered, Sec. 4.5), N*m*s/rad and s.
    slip_m_s
        The slip held, m/s.
    adhesion_condition
        The contact's curve (seed Fig. 3.2): ``"I"``, ``"II"`` or ``"III"``.
    fluctuation_std, fluctuation_time_constant_s
        The contact's fluctuation (relative std, time constant s) that excites the 1st mode.
    record_s
        One record (one vibration event), s.
    records
        Records of separate events whose spectra one identification averages.
    """

    kp_nms_per_rad: float
    tn_s: float
    slip_m_s: float
    adhesion_condition: str
    fluctuation_std: float
    fluctuation_time_constant_s: float
    record_s: float
    records: int

    def __post_init__(self) -> None:
        require_fields_positive(
            self, "kp_nms_per_rad", "tn_s", "slip_m_s", "fluctuation_std", "fluctuation_time_constant_s", "record_s"
        )
        if self.adhesion_condition not in ("I", "II", "III"):
            raise ParameterError(
                f"IdentificationRun.adhesion_condition must be one of I, II, III, got {self.adhesion_condition!r}"
            )
        require_int_in("IdentificationRun.records", self.records, 1, 64)


@dataclass(frozen=True)
class CalibrationPoint:
    """The identification's mean relative error at one wear state (identified / drive-train's - 1)."""

    wheel_radius_ratio: float
    rubber_stiffness_ratio: float
    omega2_bias: float
    omega3_bias: float
    #: identifications averaged into the bias, and the standard error of the omega2 bias
    identifications: int
    omega2_bias_standard_error: float

    def __post_init__(self) -> None:
        require_fields_positive(self, "wheel_radius_ratio", "rubber_stiffness_ratio")
        for name in ("omega2_bias", "omega3_bias", "omega2_bias_standard_error"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and abs(value) < 0.1):
                raise ParameterError(f"CalibrationPoint.{name} must be finite and within +-0.1, got {value!r}")
        require_int_in("CalibrationPoint.identifications", self.identifications, 1, 100_000)


@dataclass(frozen=True)
class IdentificationCalibration:
    """The identification bias of one drive series under one identification run (module docstring)."""

    name: str
    run: IdentificationRun
    points: tuple[CalibrationPoint, ...]
    _cr: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.points) < 2:
            raise ParameterError(f"IdentificationCalibration {self.name!r}: needs >= 2 points, got {len(self.points)}")
        cr = np.array([p.rubber_stiffness_ratio for p in self.points])
        if np.any(np.diff(cr) <= 0):
            raise ParameterError(
                f"IdentificationCalibration {self.name!r}: the points' rubber_stiffness_ratio must increase, "
                f"got {cr.tolist()}"
            )
        object.__setattr__(self, "_cr", cr)

    def bias(self, cr_ratio: float) -> tuple[float, float]:
        """``(omega2, omega3)`` relative bias at ``c_r'`` (linear between the points, held at the ends)."""
        b2 = float(np.interp(cr_ratio, self._cr, [p.omega2_bias for p in self.points]))
        b3 = float(np.interp(cr_ratio, self._cr, [p.omega3_bias for p in self.points]))
        return b2, b3

    def require_stage(self, stage: DesignStage) -> None:
        """Refuse a design stage of another drive series than the one this calibration was made for."""
        if stage.name != self.name:
            raise ParameterError(
                f"identification calibration {self.name!r} does not hold for the design stage {stage.name!r}"
            )

    def correct(
        self, omega2_rad_s: float, omega3_rad_s: float, stage: DesignStage, iterations: int = 3
    ) -> tuple[float, float]:
        """The drive-train's frequencies behind identified ones: ``omega / (1 + bias(c_r'))``, with ``c_r'``
        estimated from the corrected frequencies (fixed point, ``iterations`` passes)."""
        self.require_stage(stage)
        w2, w3 = omega2_rad_s, omega3_rad_s
        for _ in range(iterations):
            b2, b3 = self.bias(stage.estimate(w2, w3).cr_ratio)
            w2, w3 = omega2_rad_s / (1.0 + b2), omega3_rad_s / (1.0 + b3)
        return w2, w3

    def as_mapping(self) -> dict[str, Any]:
        """YAML-ready, the inverse of :meth:`from_mapping`."""
        return {
            "schema_version": SCHEMA_VERSION,
            "name": self.name,
            "run": {f.name: getattr(self.run, f.name) for f in fields(IdentificationRun)},
            "points": [{f.name: getattr(p, f.name) for f in fields(CalibrationPoint)} for p in self.points],
        }

    @classmethod
    def from_mapping(cls, data: Any, where: str) -> IdentificationCalibration:
        """Validate a mapping (from YAML); every error names ``where`` and the field."""
        if not isinstance(data, dict):
            kind = type(data).__name__
            raise ParameterError(f"{where}: an identification calibration must be a mapping, got {kind}")
        if data.get("schema_version") != SCHEMA_VERSION:
            raise ParameterError(
                f"{where}: schema_version must be {SCHEMA_VERSION}, got {data.get('schema_version')!r}"
            )
        unknown = set(data) - {"schema_version", "name", "run", "points"}
        if unknown:
            raise ParameterError(f"{where}: unknown field(s) {', '.join(sorted(unknown))}")
        run = dataclass_from_mapping(IdentificationRun, data.get("run"), f"{where}: run")
        raw_points = data.get("points")
        if not isinstance(raw_points, list):
            raise ParameterError(f"{where}: points must be a list, got {type(raw_points).__name__}")
        points = tuple(
            dataclass_from_mapping(CalibrationPoint, p, f"{where}: points[{i}]") for i, p in enumerate(raw_points)
        )
        name = data.get("name")
        if not isinstance(name, str) or not name:
            raise ParameterError(f"{where}: name must be a non-empty string, got {name!r}")
        try:
            return cls(name, run, points)
        except ParameterError as exc:
            raise ParameterError(f"{where}: {exc}") from exc


def load_identification_calibration(name_or_path: str | Path) -> IdentificationCalibration:
    """Calibration by drive-train name (``data/identification/<name>.yaml``) or from a YAML path."""
    path, data = read_named_yaml(name_or_path, CALIBRATION_DIR, "identification calibration")
    return IdentificationCalibration.from_mapping(data, str(path))
