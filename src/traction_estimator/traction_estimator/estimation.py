"""Parameter estimation of wear and ageing (seed Sec. 4.4, Eq. 4.41-4.56, Fig. 4.16).

Split as Fig. 4.16 does:

* **design stage** (:func:`~traction_estimator.estimation_fit.compute_design_stage`, once per drive-train series, from
  the full model; stored in ``data/design/<name>.yaml`` by
  ``tools/design_stage.py``): the decoupling-plane inertia ``J_s``, the
  standstill frequency ``omega_s`` (constant, or a surface over ``omega2``,
  ``omega3`` for drives with rubber joints, Fig. 4.12), the fine-tuning value
  ``phi33`` and the calibration of ``c_r'`` and ``r_w'``;
* **real time** (:meth:`DesignStage.estimate`): from the identified
  ``omega2`` and ``omega3`` alone, ``omega_s`` -> mode shapes (Eq. 4.44-4.47)
  -> ``J1 = J_s``, ``c1``, ``J2``, ``c2``, ``J3`` (Eq. 4.48-4.53) -> ``J_t``,
  ``c_r'`` and ``r_w'`` (Eq. 4.54-4.56).

How the design stage makes the seed's open relations concrete
-------------------------------------------------------------
* ``J_s`` and ``omega_s`` belong to the *reduced* model: its motor-side inertia
  and its held-wheelset frequency ``sqrt(c1/J1)`` (Eq. 4.43, 4.48-4.49). Taken
  literally from the full model (sum of the non-wheel inertias, eigenfrequency
  with the wheelset held, :func:`held_wheelset_frequency_rad_s`) they work,
  but with the best ``phi33`` they leave 0.12 % (curved-tooth) and 0.5 %
  (branched) error on ``J_t`` over the wear range, and 1.0-1.1 % with the
  +-0.5 % identification band, twice what fitted values leave
  (``tests/estimator/test_estimation.py``). So the design stage fits them:
  for every ``phi33`` on a grid, ``J_s`` and the ``omega_s`` coefficients
  are chosen by least squares so that ``J_t`` of the estimate equals the
  full model's ``J_t`` over the wear (and ageing) sweep - either at the
  exact frequencies ("exact" calibration) or at the corners of the
  identification error band as well ("band" calibration). The
  ``phi33`` and calibration with the smallest worst-case error including the
  band is kept (Sec. 4.4.4: "selected ... in such a way that the estimation
  deviations including the identification errorband are minimized").
* ``c_r ~ c1`` (Eq. 4.55): ``c1 = J_s omega_s^2`` and ``omega_s`` is a surface
  over ``(omega2, omega3)``, so ``c_r'`` is in the end a surface over the two
  frequencies; the design stage fits it directly as a cubic surface in
  ``x = omega2/omega2,new - 1``, ``y = omega3/omega3,new - 1`` (a quadratic in
  ``c1/c1,new`` alone leaves 1.6 % error on the branched drive, the cubic
  surface 0.4 %). Drives without rubber joints give ``c_r' = 1``.
* ``r_w ~ ((J2 + J3)/2)^(1/4)`` (Eq. 4.56): ``J1 = J_s`` is constant, so a
  change of ``J2 + J3`` is the change of the wheelset's inertia. With the
  plant's wheel law ``J_w = J_w,new ((1 - f) + f r_w'^4)`` and the full
  model's wheelset inertia ``J_w,new``:
  ``q = 1 + ((J2 + J3) - (J2 + J3)_new) / J_w,new``,
  ``r_w' = ((q - (1 - f)) / f)^(1/4)``.
* Eq. 4.50-4.53 are garbled in the extraction. :func:`estimate_arrays` solves
  row 2 of the eigenvector problem for modes 2 and 3 (the 2x2 system of
  Eq. 4.32-4.34) by Cramer's rule, which is what Eq. 4.50-4.52 write out; it
  is tested equal to :func:`traction_estimator.reduced_model.modal_algorithm`
  and to the eigenvalues of the resulting model.

Virtual-sensor scale
--------------------
A three-inertia model with the full model's ``J_t``, ``omega2`` and ``omega3``
does not reproduce how much wheelset-shaft torque a motor oscillation means in
the wheelset-torsion mode (``T23 / phi1``, mode 3): on the branched drive the
estimation model overstates it 1.9 to 2.4 times, the modal approximation 1.4
to 1.8 times, so an observer on either reads the 2nd-mode ``T67`` amplitude
that much too high. The design stage therefore also fits a quadratic surface
``s(omega2, omega3)`` = full model's ``T67/phi1`` over the estimation model's,
and :meth:`DesignStage.observer_model` runs the observer on the estimation
model scaled by ``s`` (all ``J`` and ``c`` times ``s``: same frequencies and
mode shapes, so the modal torque matches; the rigid-body inertia is then off,
which only delays the disturbance estimate). The published reduced model
keeps the physical ``J_t``.

Information bound
-----------------
The wheelset inertia moves ``omega3`` by ``d ln omega3 / d ln J_w = -0.49``
and ``omega2`` by ``-0.29 ... -0.33`` (full models). With independent errors
of +-0.5 % on both frequencies no estimator can know ``ln J_w`` better than
``0.005 / 0.49 = 1.0 %``, i.e. ``J_t`` (``J_w / J_t = 0.39 ... 0.45``) better
than 0.40 % (curved-tooth) to 0.54 % (branched) in the worst case, and with
rubber ageing unknown too, ``c_r'`` not better than about 3 % at new condition and 5.2 % worn and aged
(the aged joint moves the frequencies less).
:func:`~traction_estimator.estimation_fit.information_bound` computes this from the full model at one wear
state, :func:`~traction_estimator.estimation_fit.worst_information_bound` the largest over a range; the tests
hold the estimator's worst case within 1.2 times the latter (measured 1.00-1.07). With one unknown (no rubber
joints) the best estimator puts all its weight on the more sensitive frequency, ``omega3``: the design stage
of such a drive carries the full model's wear curve ``omega2(omega3)`` (``wear_curve_coefficients``) and the
estimate reads ``omega2`` off it; with both frequencies the curved-tooth drive was 1.24 (``J_t``) and 1.40
(``r_w'``) times the bound.
"""

from __future__ import annotations

import enum
import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg
import scipy.optimize
import yaml
from numpy.typing import NDArray

from traction_contract.errors import IdentificationError, ParameterError
from traction_estimator.reduced_model import (
    ReductionMethod,
    ThreeInertiaModel,
    full_model_reference,
)
from traction_plant.drivetrain import DriveTrain
from traction_plant.params_io import dataclass_from_mapping, read_named_yaml
from traction_runtime.validation import require_positive

FloatArray = NDArray[np.float64]

#: The wear / ageing range the design stage is *fitted* over: wheel wear 0-100 % (Eq. 4.37: the wheel disc
#: worn to its limit, r_w' 0.898) and rubber ageing (Eq. 4.36: c_r' up to 2.25). Narrower than the range a
#: drive-train model accepts (``traction_plant.drivetrain.WHEEL_RADIUS_RATIO_RANGE`` (0.8, 1.0) and
#: ``RUBBER_STIFFNESS_RATIO_RANGE`` (1.0, 4.0)); an estimate outside it is an extrapolation
#: (:meth:`DesignStage.extrapolation`).
FITTED_WHEEL_RADIUS_RATIO_RANGE = (0.898, 1.0)
FITTED_RUBBER_STIFFNESS_RATIO_RANGE = (1.0, 2.25)
DESIGN_DIR = Path(__file__).resolve().parent / "data" / "design"
SCHEMA_VERSION = 1


def estimation_shapes(omega2_rad_s: float, omega3_rad_s: float, omega_s_rad_s: float, phi33: float) -> FloatArray:
    """Approximated mode shapes for parameter estimation (Eq. 4.41-4.47), columns ``[phi2, phi3]``."""
    w2s, w3s, wss = omega2_rad_s**2, omega3_rad_s**2, omega_s_rad_s**2
    if not (0.0 < wss < w3s and abs(wss - w2s) > 1e-9 * w3s):
        raise IdentificationError(
            f"omega_s = {omega_s_rad_s:.2f} rad/s must lie below omega3 = {omega3_rad_s:.2f} rad/s "
            f"and differ from omega2 = {omega2_rad_s:.2f} rad/s"
        )
    p31 = -wss / (wss - w3s)  # Eq. 4.44
    p22 = 1.0 - w2s / w3s * (1.0 + 1.0 / phi33)  # Eq. 4.46
    p21 = wss / (wss - w2s) * p22  # Eq. 4.45
    return np.array([[p21, p31], [p22, -1.0], [1.0, phi33]])


def estimate_arrays(
    omega2_rad_s: FloatArray, omega3_rad_s: FloatArray, omega_s_rad_s: FloatArray, phi33: float, js_kgm2: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Vectorised Eq. 4.44-4.53: ``(J1, c1, J2, c2, J3)`` for arrays of frequencies.

    Non-physical results (a non-positive parameter) come out as NaN.
    """
    w2s, w3s, wss = np.square(omega2_rad_s), np.square(omega3_rad_s), np.square(omega_s_rad_s)
    with np.errstate(divide="ignore", invalid="ignore"):
        p31 = -wss / (wss - w3s)  # Eq. 4.44
        p22 = 1.0 - w2s / w3s * (1.0 + 1.0 / phi33)  # Eq. 4.46
        p21 = wss / (wss - w2s) * p22  # Eq. 4.45
        c1 = js_kgm2 * wss  # Eq. 4.48-4.49
        # row 2 of (C - w^2 J) phi = 0 for modes 2 and 3 (Eq. 4.32-4.34), Cramer's rule
        a11, a12, a21, a22 = p22 - p21, p22 - 1.0, -1.0 - p31, -1.0 - phi33
        r1, r2 = w2s * p22, -w3s
        det = a11 * a22 - a12 * a21  # = -xi of Eq. 4.53
        c1_j2 = (r1 * a22 - a12 * r2) / det
        c2_j2 = (a11 * r2 - r1 * a21) / det
        j2 = c1 / c1_j2  # Eq. 4.50
        c2 = c2_j2 * j2  # Eq. 4.51
        j3 = c2 * (phi33 + 1.0) / (w3s * phi33)  # Eq. 4.52 (row 3 of mode 3, Eq. 4.31)
    j1 = np.full_like(j2, js_kgm2)
    bad = ~((j2 > 0) & (c2 > 0) & (j3 > 0) & (c1 > 0) & np.isfinite(j2 + c2 + j3) & (wss < w3s))
    for arr in (c1, j2, c2, j3):
        arr[bad] = np.nan
    return j1, c1, j2, c2, j3


def held_wheelset_frequency_rad_s(drivetrain: DriveTrain) -> float:
    """Full model's lowest eigenfrequency with both wheels held (the physical idea of Sec. 4.4.1)."""
    p = drivetrain.params
    keep = [i for i in range(drivetrain.n) if i not in (p.direct_wheel - 1, p.indirect_wheel - 1)]
    k = drivetrain.stiffness_matrix[np.ix_(keep, keep)]
    m = np.diag(drivetrain.j_kgm2[keep])
    lam = scipy.linalg.eigh(k, m, eigvals_only=True)
    return float(math.sqrt(max(float(np.min(lam)), 0.0)))


def wheelset_inertia_kgm2(drivetrain: DriveTrain) -> float:
    """``J6 + J7`` of the full model (both wheels), referred to the wheelset."""
    p = drivetrain.params
    rel = drivetrain.rigid_mode / drivetrain.rigid_mode[p.indirect_wheel - 1]
    return float(sum(drivetrain.j_kgm2[w - 1] * rel[w - 1] ** 2 for w in (p.direct_wheel, p.indirect_wheel)))


class EstimationLaw(enum.Enum):
    """How :meth:`DesignStage.estimate` turns the reduced model into ``c_r'`` and ``r_w'`` (Eq. 4.55-4.56).

    ``CALIBRATED`` (the default, what the nodes use): ``c_r'`` a cubic surface over the two frequencies fitted
    to the full model, ``r_w'`` from the change of ``J2 + J3`` read as a change of the physical wheelset's
    inertia (module docstring). ``LITERAL``: the seed's proportionalities as written, ``c_r' = c1 / c1,new``
    and ``r_w' = ((J2 + J3) / (J2 + J3)_new)^(1/4)``. The literal law fails because the reduced model is not
    the physical drive: its ``J2 + J3`` (262 kg*m^2 on the branched drive) is not the wheelset's inertia
    (370), so a wheel-wear change of the wheelset's inertia is a larger relative change of ``J2 + J3``, and
    its ``c1`` lumps the rubber joint with the stiff shafts in series, so ``c1`` moves far less than ``c_r``
    (the estimator README's table).
    """

    CALIBRATED = "calibrated"
    LITERAL = "literal"


@dataclass(frozen=True)
class ParameterEstimate:
    """Output of the real-time estimation (Fig. 4.16)."""

    model: ThreeInertiaModel
    omega_s_rad_s: float
    total_inertia_kgm2: float
    jt_ratio: float  # J_t / J_t,new of the design stage
    cr_ratio: float  # c_r'
    rw_ratio: float  # r_w'

    def as_dict(self) -> dict[str, float]:
        """JSON-ready figures (``traction estimate --json``)."""
        m = self.model
        return {
            "jt_ratio": self.jt_ratio,
            "cr_ratio": self.cr_ratio,
            "rw_ratio": self.rw_ratio,
            "total_inertia_kgm2": self.total_inertia_kgm2,
            "omega_s_rad_s": self.omega_s_rad_s,
            "j1_kgm2": m.j1_kgm2,
            "c1_nm_per_rad": m.c1_nm_per_rad,
            "j2_kgm2": m.j2_kgm2,
            "c2_nm_per_rad": m.c2_nm_per_rad,
            "j3_kgm2": m.j3_kgm2,
        }


@dataclass(frozen=True)
class DesignStage:
    """Design-stage data of one drive-train series (Fig. 4.16, upper half).

    Attributes
    ----------
    name
        Drive-train name.
    js_kgm2
        ``J_s = J1`` of the estimation model (Eq. 4.48).
    phi33
        Fine-tuning value (Eq. 4.47).
    omega_s_coefficients
        ``omega_s = k . [1, x, y, x^2, xy, y^2]`` with ``x = omega2/omega2_new - 1``,
        ``y = omega3/omega3_new - 1`` (Fig. 4.12), rad/s.
    omega2_new_rad_s, omega3_new_rad_s
        Frequencies of the full model at new condition.
    cr_coefficients
        ``c_r' = a . [1, x, y, x^2, xy, y^2, x^3, x^2 y, x y^2, y^3]`` (Eq. 4.55).
    c1_new_nm_per_rad
        ``c1`` of the estimate at new condition.
    wheels_new_kgm2
        ``J2 + J3`` of the estimate at new condition.
    wheelset_inertia_new_kgm2
        ``J6 + J7`` of the full model at new condition.
    total_inertia_new_kgm2
        ``J_t`` of the full model at new condition.
    wheel_disc_inertia_fraction
        ``f`` of the wheel wear law.
    gear_ratio
        ``u`` of the drive-train.
    calibration
        ``"exact"`` or ``"band"`` (module docstring).
    virtual_sensor_coefficients
        Quadratic surface ``s(x, y)`` of the virtual-sensor scale (module docstring).
    wear_curve_coefficients
        Drives without rubber joints (one unknown, the wheel wear): the cubic ``x = a . [1, y, y^2, y^3]`` on
        which the full model's frequencies lie as the wheels wear. The estimate then reads ``omega3`` alone,
        the more sensitive frequency, and puts ``omega2`` on that curve (module docstring, "Information
        bound"); empty (the default) for drives with rubber joints, which need both frequencies.
    """

    name: str
    js_kgm2: float
    phi33: float
    omega_s_coefficients: tuple[float, ...]
    omega2_new_rad_s: float
    omega3_new_rad_s: float
    cr_coefficients: tuple[float, ...]
    c1_new_nm_per_rad: float
    wheels_new_kgm2: float
    wheelset_inertia_new_kgm2: float
    total_inertia_new_kgm2: float
    wheel_disc_inertia_fraction: float
    gear_ratio: float
    calibration: str = "exact"
    virtual_sensor_coefficients: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    wear_curve_coefficients: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        for key in (
            "js_kgm2",
            "omega2_new_rad_s",
            "omega3_new_rad_s",
            "c1_new_nm_per_rad",
            "wheels_new_kgm2",
            "wheelset_inertia_new_kgm2",
            "total_inertia_new_kgm2",
            "gear_ratio",
        ):
            object.__setattr__(self, key, require_positive(f"DesignStage.{key}", getattr(self, key)))
        if not (math.isfinite(self.phi33) and 0.0 < self.phi33 < 2.0):
            raise ParameterError(f"DesignStage.phi33 must be in (0, 2), got {self.phi33!r}")
        if len(self.omega_s_coefficients) != 6 or not all(math.isfinite(c) for c in self.omega_s_coefficients):
            raise ParameterError(
                f"DesignStage.omega_s_coefficients needs 6 finite values, got {self.omega_s_coefficients!r}"
            )
        if len(self.cr_coefficients) != 10 or not all(math.isfinite(c) for c in self.cr_coefficients):
            raise ParameterError(f"DesignStage.cr_coefficients needs 10 finite values, got {self.cr_coefficients!r}")
        if not 0.0 <= self.wheel_disc_inertia_fraction <= 1.0:
            raise ParameterError(
                f"DesignStage.wheel_disc_inertia_fraction must be in [0, 1], got {self.wheel_disc_inertia_fraction!r}"
            )
        if self.calibration not in ("exact", "band"):
            raise ParameterError(f"DesignStage.calibration must be 'exact' or 'band', got {self.calibration!r}")
        object.__setattr__(self, "omega_s_coefficients", tuple(float(c) for c in self.omega_s_coefficients))
        object.__setattr__(self, "cr_coefficients", tuple(float(c) for c in self.cr_coefficients))
        if len(self.virtual_sensor_coefficients) != 6 or not all(
            math.isfinite(c) for c in self.virtual_sensor_coefficients
        ):
            raise ParameterError(
                "DesignStage.virtual_sensor_coefficients needs 6 finite values, "
                f"got {self.virtual_sensor_coefficients!r}"
            )
        object.__setattr__(
            self, "virtual_sensor_coefficients", tuple(float(c) for c in self.virtual_sensor_coefficients)
        )
        curve = self.wear_curve_coefficients
        if len(curve) not in (0, 4) or not all(math.isfinite(c) for c in curve):
            raise ParameterError(f"DesignStage.wear_curve_coefficients needs 0 or 4 finite values, got {curve!r}")
        object.__setattr__(self, "wear_curve_coefficients", tuple(float(c) for c in curve))

    def on_wear_curve(self, omega2_rad_s: Any, omega3_rad_s: Any) -> Any:
        """The ``omega2`` the estimate uses: the identified one, or (with :attr:`wear_curve_coefficients`) the
        one the wear curve gives for ``omega3``; arrays allowed."""
        if not self.wear_curve_coefficients:
            return omega2_rad_s
        return omega2_on_wear_curve(
            omega3_rad_s, self.omega2_new_rad_s, self.omega3_new_rad_s, self.wear_curve_coefficients
        )

    def omega_s_rad_s(self, omega2_rad_s: Any, omega3_rad_s: Any) -> Any:
        """``omega_s`` adapted against ``omega2`` and ``omega3`` (Fig. 4.12); arrays allowed."""
        x = np.asarray(omega2_rad_s, dtype=float) / self.omega2_new_rad_s - 1.0
        y = np.asarray(omega3_rad_s, dtype=float) / self.omega3_new_rad_s - 1.0
        return _surface(x, y, self.omega_s_coefficients)

    def _check(self, omega2_rad_s: float, omega3_rad_s: float) -> None:
        for label, w in (("omega2_rad_s", omega2_rad_s), ("omega3_rad_s", omega3_rad_s)):
            require_positive(label, w)
        if not omega2_rad_s < omega3_rad_s:
            raise ParameterError(f"omega2 = {omega2_rad_s} rad/s must be below omega3 = {omega3_rad_s} rad/s")

    def model(self, omega2_rad_s: float, omega3_rad_s: float) -> ThreeInertiaModel:
        """Reduced model from ``omega2``, ``omega3`` (Eq. 4.43-4.53)."""
        self._check(omega2_rad_s, omega3_rad_s)
        omega2_rad_s = float(self.on_wear_curve(omega2_rad_s, omega3_rad_s))
        ws = self.omega_s_rad_s(omega2_rad_s, omega3_rad_s)
        j1, c1, j2, c2, j3 = (
            float(a[0])
            for a in estimate_arrays(
                np.array([omega2_rad_s]), np.array([omega3_rad_s]), np.array([ws]), self.phi33, self.js_kgm2
            )
        )
        if not math.isfinite(j2 + c2 + j3):
            raise IdentificationError(
                f"{self.name}: omega2 = {omega2_rad_s:.2f}, omega3 = {omega3_rad_s:.2f} rad/s give no physical "
                f"three-inertia model with J_s = {self.js_kgm2:.1f} kg*m^2, omega_s = {ws:.2f} rad/s, "
                f"phi33 = {self.phi33:.3f}"
            )
        return ThreeInertiaModel(j1, c1, j2, c2, j3, self.gear_ratio, ReductionMethod.PARAMETER_ESTIMATION)

    def virtual_sensor_scale(self, omega2_rad_s: float, omega3_rad_s: float) -> float:
        """``s(omega2, omega3)`` of the virtual-sensor model (module docstring)."""
        omega2_rad_s = float(self.on_wear_curve(omega2_rad_s, omega3_rad_s))
        x, y = omega2_rad_s / self.omega2_new_rad_s - 1.0, omega3_rad_s / self.omega3_new_rad_s - 1.0
        s = float(_surface(x, y, self.virtual_sensor_coefficients))
        if not s > 0:
            raise IdentificationError(f"{self.name}: virtual-sensor scale {s:.3f} at these frequencies is not positive")
        return s

    def observer_model(self, omega2_rad_s: float, omega3_rad_s: float) -> ThreeInertiaModel:
        """The model the virtual sensors run on: the estimation model scaled by ``s``."""
        return self.model(omega2_rad_s, omega3_rad_s).scaled(self.virtual_sensor_scale(omega2_rad_s, omega3_rad_s))

    def estimate(
        self, omega2_rad_s: float, omega3_rad_s: float, law: EstimationLaw = EstimationLaw.CALIBRATED
    ) -> ParameterEstimate:
        """Real-time parameter estimation (Eq. 4.54-4.56), by the calibrated law or the seed's literal one
        (:class:`EstimationLaw`; ``J_t`` and the model are the same either way)."""
        m = self.model(omega2_rad_s, omega3_rad_s)
        omega2_rad_s = float(self.on_wear_curve(omega2_rad_s, omega3_rad_s))
        if law is EstimationLaw.LITERAL:
            cr = m.c1_nm_per_rad / self.c1_new_nm_per_rad  # Eq. 4.55 as written: c_r proportional to c1
            ratio = (m.j2_kgm2 + m.j3_kgm2) / self.wheels_new_kgm2
            if ratio <= 0:
                raise IdentificationError(f"{self.name}: J2 + J3 ratio {ratio:.4f} is not positive")
            rw = ratio**0.25  # Eq. 4.56 as written: r_w proportional to ((J2 + J3) / 2)^(1/4)
        else:
            x, y = omega2_rad_s / self.omega2_new_rad_s - 1.0, omega3_rad_s / self.omega3_new_rad_s - 1.0
            cr = float(_surface(x, y, self.cr_coefficients))  # Eq. 4.55
            q = 1.0 + (m.j2_kgm2 + m.j3_kgm2 - self.wheels_new_kgm2) / self.wheelset_inertia_new_kgm2
            f = self.wheel_disc_inertia_fraction
            base = (q - (1.0 - f)) / f if f > 0 else 1.0
            if base <= 0:
                raise IdentificationError(f"{self.name}: wheelset inertia ratio {q:.4f} is below any wheel radius's")
            rw = base**0.25  # Eq. 4.56
        jt = m.total_inertia_kgm2  # Eq. 4.54
        return ParameterEstimate(
            m, float(self.omega_s_rad_s(omega2_rad_s, omega3_rad_s)), jt, jt / self.total_inertia_new_kgm2, cr, rw
        )

    def fitted_range_rad_s(self) -> tuple[tuple[float, float], tuple[float, float]] | None:
        """The ``(omega2, omega3)`` box this stage was fitted over: the full model's frequencies at the corners
        of the wear grid (``r_w'`` over :data:`FITTED_WHEEL_RADIUS_RATIO_RANGE`, ``c_r'`` over
        :data:`FITTED_RUBBER_STIFFNESS_RATIO_RANGE` when the drive has rubber joints); ``None`` when no shipped
        drive-train carries this stage's name. Computed once per name (four modal analyses)."""
        return _fitted_range_rad_s(self.name)

    def extrapolation(self, omega2_rad_s: float, omega3_rad_s: float, tolerance: float = 0.01) -> str | None:
        """Why an estimate at these frequencies is an extrapolation (outside :meth:`fitted_range_rad_s` by more
        than ``tolerance`` relative), or ``None`` inside it. The surfaces of Eq. 4.55-4.56 are fitted there
        only: outside it they answer, but nothing vouches for the answer."""
        box = self.fitted_range_rad_s()
        if box is None:
            return f"{self.name}: no shipped drive-train of this name, so the fitted frequency range is unknown"
        out = []
        for label, w, (lo, hi) in (("omega2", omega2_rad_s, box[0]), ("omega3", omega3_rad_s, box[1])):
            if not lo * (1 - tolerance) <= w <= hi * (1 + tolerance):
                out.append(f"{label} = {w:.1f} rad/s is outside the fitted {lo:.1f}..{hi:.1f} rad/s")
        if not out:
            return None
        from traction_plant.params_io import load_drivetrain

        rw, cr = FITTED_WHEEL_RADIUS_RATIO_RANGE, FITTED_RUBBER_STIFFNESS_RATIO_RANGE
        rubber = any(sh.rubber for sh in load_drivetrain(self.name).shafts)
        grid = f"r_w' {rw[0]}..{rw[1]}" + (f", c_r' {cr[0]}..{cr[1]}" if rubber else " (no rubber joints)")
        return f"{self.name}: " + "; ".join(out) + f" (the design stage is fitted over {grid}): an extrapolation"

    def estimate_sigma(
        self, omega2_rad_s: float, omega3_rad_s: float, sigma2_rad_s: float, sigma3_rad_s: float
    ) -> dict[str, float]:
        """First-order propagation of independent frequency errors (one standard deviation each) into
        ``jt_ratio``, ``cr_ratio`` and ``rw_ratio``: ``sigma_q^2 = sum_i (dq/domega_i sigma_i)^2``, the
        derivatives by central differences of :meth:`estimate` over ``+-sigma_i`` (keys ``<q>_sigma``)."""
        base = (omega2_rad_s, omega3_rad_s)
        var = {"jt_ratio": 0.0, "cr_ratio": 0.0, "rw_ratio": 0.0}
        for i, sigma in enumerate((sigma2_rad_s, sigma3_rad_s)):
            if not (math.isfinite(sigma) and sigma > 0):
                return {f"{k}_sigma": math.nan for k in var}
            up, down = list(base), list(base)
            up[i] += sigma
            down[i] -= sigma
            hi, lo = self.estimate(up[0], up[1]).as_dict(), self.estimate(down[0], down[1]).as_dict()
            for key in var:
                var[key] += (0.5 * (hi[key] - lo[key])) ** 2
        return {f"{k}_sigma": math.sqrt(v) for k, v in var.items()}

    # --- files ----------------------------------------------------------------------------
    def to_yaml(self) -> str:
        """The design stage as a YAML document."""
        data: dict[str, Any] = {"schema_version": SCHEMA_VERSION}
        for key, val in self.__dict__.items():
            data[key] = list(val) if isinstance(val, tuple) else val
        return yaml.safe_dump(data, sort_keys=False)

    @classmethod
    def from_mapping(cls, data: Any, where: str) -> DesignStage:
        """Validate a mapping (from YAML); every error names ``where`` and the field."""
        if not isinstance(data, dict):
            raise ParameterError(f"{where}: a design stage must be a mapping, got {type(data).__name__}")
        if data.get("schema_version") != SCHEMA_VERSION:
            raise ParameterError(
                f"{where}: schema_version must be {SCHEMA_VERSION}, got {data.get('schema_version')!r}"
            )
        optional = ("calibration", "virtual_sensor_coefficients", "wear_curve_coefficients")
        stage: DesignStage = dataclass_from_mapping(cls, data, where, optional=optional, ignore=("schema_version",))
        return stage


def load_design_stage(name_or_path: str | Path) -> DesignStage:
    """Design stage by drive-train name (``data/design/<name>.yaml``) or from a YAML path."""
    path, data = read_named_yaml(name_or_path, DESIGN_DIR, "design stage")
    return DesignStage.from_mapping(data, str(path))


# --- design stage -------------------------------------------------------------------------------


def omega2_on_wear_curve(omega3_rad_s: Any, omega2_new_rad_s: float, omega3_new_rad_s: float, curve: Any) -> Any:
    """``omega2`` on the wear curve ``x = a . [1, y, y^2, y^3]`` at ``omega3`` (``x``, ``y`` the frequencies
    relative to new, minus 1; :attr:`DesignStage.wear_curve_coefficients`); arrays allowed."""
    y = np.asarray(omega3_rad_s, dtype=float) / omega3_new_rad_s - 1.0
    a0, a1, a2, a3 = curve
    return omega2_new_rad_s * (1.0 + a0 + y * (a1 + y * (a2 + y * a3)))


def _surface_basis(x: Any, y: Any, n: int) -> FloatArray:
    """Monomials ``[1, x, y, x^2, xy, y^2(, x^3, x^2 y, x y^2, y^3)]`` as columns (n = 6 or 10)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    cols = [np.ones_like(x), x, y, x * x, x * y, y * y]
    if n == 10:
        cols += [x**3, x * x * y, x * y * y, y**3]
    return np.stack(np.broadcast_arrays(*cols), axis=-1)


def _surface(x: Any, y: Any, coef: Any) -> Any:
    """Polynomial surface with the coefficients of :func:`_surface_basis`."""
    return _surface_basis(x, y, len(coef)) @ np.asarray(coef, dtype=float)


@functools.lru_cache(maxsize=32)
def _fitted_range_rad_s(name: str) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """:meth:`DesignStage.fitted_range_rad_s` of the stage named ``name`` (the shipped drive-train's files)."""
    from traction_plant.params_io import load_drivetrain

    try:
        params = load_drivetrain(name)
    except (ParameterError, OSError):
        return None
    crs = FITTED_RUBBER_STIFFNESS_RATIO_RANGE if any(sh.rubber for sh in params.shafts) else (1.0,)
    pts = [
        full_model_reference(DriveTrain(params.with_wear(rw, cr)))
        for rw in FITTED_WHEEL_RADIUS_RATIO_RANGE
        for cr in crs
    ]
    w2 = [r.omega2_rad_s for r in pts]
    w3 = [r.omega3_rad_s for r in pts]
    return (min(w2), max(w2)), (min(w3), max(w3))
