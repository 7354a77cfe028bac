"""Reduced three-inertia model of a drive-train (seed Ch. 4, Eq. 4.1-4.35, 5.1-5.5).

The model is the motor-wheelset chain of Fig. 4.3(c): inertia 1 (motor side,
everything up to the rubber joints), stiffness ``c1`` (the hollow-shaft path),
inertia 2 (direct-driven wheel), stiffness ``c2`` (wheelset shaft), inertia 3
(indirect-driven wheel). As in Fig. 4.3(a) every quantity is **referred to the
wheelset** through the gear ratio ``u`` (``omega_motor = u omega_wheel`` in
rigid motion): a motor-side inertia ``J`` counts as ``u^2 J``, the motor
torque as ``u T_e`` and the motor speed as ``omega_r / u``. The wheel speeds
and the shaft torques ``T12 = T45`` and ``T23 = T67`` are then directly the
drive-train's own values (Eq. 5.38 de-scaling only touches the motor).

Mode-shape conventions (Eq. 4.17, 4.41-4.42): mode 1 is the rigid mode
``[1, 1, 1]``; mode 2 is scaled to ``phi23 = 1``; mode 3 to ``phi32 = -1``.

Derivations that replace garbled extracted formulas
---------------------------------------------------
*Frequency-response model (Eq. 4.9-4.15).* From Eq. 4.23 the motor-speed
transfer function is ``(s^4 + B s^2 + P) / (J1 s (s^4 + a2 s^2 + a0))`` with
``B = c1/J2 + c2/J2 + c2/J3``, ``P = c1 c2 / (J2 J3)``, ``a2 = c1/J1 + B``,
``a0 = P J_t / J1``. Matching with Eq. 4.1-4.8 (``b4 = 1/J1``,
``b2 = B/J1``, ``b0 = P/J1``) gives ``J1 = 1/b4``, ``c1 = J1 (a2 - B)``; with
``R = J_t - J1 = J2 + J3`` the first equation becomes ``c1/J2 + P R/c1 = B``,
so ``J2 = c1^2 / (B c1 - P R)``, ``J3 = R - J2`` and ``c2 = P J2 J3 / c1``.

*Modal algorithm (Eq. 4.30-4.35).* Rows 1 and 3 of ``(C - omega^2 J) phi = 0``
for mode 3 give ``c1/J1`` (Eq. 4.30) and ``c2/J3`` (Eq. 4.31); row 2 written
for modes 2 and 3 is linear in ``(c1/J2, c2/J2)``:
``(c1/J2)(phi_x2 - phi_x1) + (c2/J2)(phi_x2 - phi_x3) = omega_x^2 phi_x2``;
its 2x2 solution is Eq. 4.32-4.33 (denominator ``xi`` of Eq. 4.34). The
ratios fix the model up to one scale, which ``J_t = J1 + J2 + J3``
(Eq. 4.35) sets. Rows 1 and 3 for mode 2 hold because the shapes satisfy the
realisation conditions Eq. 4.21-4.22, so ``(omega_x, phi_x)`` are exact
eigenpairs of the result (tested against ``scipy.linalg.eig``).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import NDArray

from traction_contract.errors import IdentificationError, ModelError, ParameterError
from traction_plant.drivetrain import DriveTrain
from traction_runtime.validation import require_positive

FloatArray = NDArray[np.float64]


class ReductionMethod(enum.IntEnum):
    """How a reduced model was obtained; values equal ``ReducedModel.METHOD_*``."""

    FREQUENCY_RESPONSE = 0
    MODAL_APPROXIMATION = 1
    PARAMETER_ESTIMATION = 2
    NATURAL_IDENTIFICATION = 3


class SpeedSensor(enum.Enum):
    """Speed-sensor location of Sec. 4.3.5 (output of the transfer function)."""

    MOTOR = "motor"  # omega_r, Eq. 4.23
    DIRECT_WHEEL = "direct_wheel"  # omega_d, Eq. 4.38
    INDIRECT_WHEEL = "indirect_wheel"  # omega_i, Eq. 4.40


@dataclass(frozen=True)
class ThreeInertiaModel:
    """Undamped three-inertia chain referred to the wheelset (Fig. 4.3c, Eq. 4.18-4.20).

    Parameters
    ----------
    j1_kgm2, j2_kgm2, j3_kgm2
        Motor-side, direct-driven-wheel and indirect-driven-wheel inertias, kg*m^2.
    c1_nm_per_rad, c2_nm_per_rad
        Stiffness 1-2 (hollow-shaft path) and 2-3 (wheelset shaft), N*m/rad.
    gear_ratio
        ``u = omega_motor / omega_wheel`` (1 for a model already at motor speed).
    method
        How the parameters were obtained.
    """

    j1_kgm2: float
    c1_nm_per_rad: float
    j2_kgm2: float
    c2_nm_per_rad: float
    j3_kgm2: float
    gear_ratio: float = 1.0
    method: ReductionMethod = ReductionMethod.MODAL_APPROXIMATION

    def __post_init__(self) -> None:
        for name in ("j1_kgm2", "c1_nm_per_rad", "j2_kgm2", "c2_nm_per_rad", "j3_kgm2", "gear_ratio"):
            object.__setattr__(self, name, require_positive(f"ThreeInertiaModel.{name}", getattr(self, name)))
        if not isinstance(self.method, ReductionMethod):
            raise ParameterError(f"ThreeInertiaModel.method must be a ReductionMethod, got {self.method!r}")

    # --- matrices ---------------------------------------------------------------------
    @property
    def inertias_kgm2(self) -> FloatArray:
        """``[J1, J2, J3]``."""
        return np.array([self.j1_kgm2, self.j2_kgm2, self.j3_kgm2])

    @property
    def total_inertia_kgm2(self) -> float:
        """``J_t = J1 + J2 + J3`` (Eq. 4.35)."""
        return self.j1_kgm2 + self.j2_kgm2 + self.j3_kgm2

    def inertia_matrix(self) -> FloatArray:
        """``J`` of Eq. 4.19."""
        return np.diag(self.inertias_kgm2)

    def stiffness_matrix(self) -> FloatArray:
        """``C`` of Eq. 4.20."""
        c1, c2 = self.c1_nm_per_rad, self.c2_nm_per_rad
        return np.array([[c1, -c1, 0.0], [-c1, c1 + c2, -c2], [0.0, -c2, c2]])

    def natural_frequencies_rad_s(self) -> tuple[float, float]:
        """``(omega2, omega3)`` from Eq. 4.18 (scipy.linalg.eigh)."""
        lam = scipy.linalg.eigh(self.stiffness_matrix(), self.inertia_matrix(), eigvals_only=True)
        lam = np.sort(np.clip(lam, 0.0, None))
        return float(np.sqrt(lam[1])), float(np.sqrt(lam[2]))

    def mode_shapes(self) -> FloatArray:
        """Columns ``[phi1, phi2, phi3]`` (Eq. 4.17) with ``phi23 = 1`` and ``phi32 = -1``."""
        lam, vec = scipy.linalg.eigh(self.stiffness_matrix(), self.inertia_matrix())
        order = np.argsort(lam)
        vec = vec[:, order]
        out = np.empty((3, 3))
        out[:, 0] = vec[:, 0] / vec[0, 0]
        out[:, 1] = vec[:, 1] / vec[2, 1]
        out[:, 2] = -vec[:, 2] / vec[1, 2]
        return out

    def zeros_rad_s(self, sensor: SpeedSensor = SpeedSensor.MOTOR) -> tuple[float, ...]:
        """Anti-resonances of the speed transfer function (Eq. 4.23, 4.38-4.40)."""
        _j1, j2, j3 = self.inertias_kgm2
        c1, c2 = self.c1_nm_per_rad, self.c2_nm_per_rad
        if sensor is SpeedSensor.MOTOR:
            b = c1 / j2 + c2 / j2 + c2 / j3
            p = c1 * c2 / (j2 * j3)
            disc = math.sqrt(max(b * b - 4.0 * p, 0.0))
            return (math.sqrt(0.5 * (b - disc)), math.sqrt(0.5 * (b + disc)))
        if sensor is SpeedSensor.DIRECT_WHEEL:
            return (math.sqrt(c2 / j3),)  # Eq. 4.39
        return ()

    def transfer_function(self, sensor: SpeedSensor = SpeedSensor.MOTOR) -> tuple[FloatArray, FloatArray]:
        """Numerator and denominator (descending powers of s) of ``omega(s) / T(s)``.

        ``T`` is the motor torque referred to the wheelset. Motor: Eq. 4.23;
        direct-driven wheel: Eq. 4.38; indirect-driven wheel: Eq. 4.40.
        """
        j1, j2, j3 = self.inertias_kgm2
        c1, c2 = self.c1_nm_per_rad, self.c2_nm_per_rad
        mu = c1 * (1.0 / j1 + 1.0 / j2)
        ups = c2 * (1.0 / j2 + 1.0 / j3)  # Eq. 4.24
        jt = self.total_inertia_kgm2
        den = j1 * np.array([1.0, 0.0, mu + ups, 0.0, c1 * c2 * jt / (j1 * j2 * j3), 0.0])
        if sensor is SpeedSensor.MOTOR:
            num = np.array([1.0, 0.0, c1 / j2 + ups, 0.0, c1 * c2 / (j2 * j3)])
        elif sensor is SpeedSensor.DIRECT_WHEEL:
            num = np.array([c1 / j2, 0.0, c1 * c2 / (j2 * j3)])
        else:
            num = np.array([c1 * c2 / (j2 * j3)])
        return num, den

    def wheelset_torque_per_motor_angle(self) -> float:
        """``T23 / phi1`` in mode 3: ``c2 (phi32 - phi33) / phi31`` (scale-free, N*m/rad).

        How much wheelset-shaft torque a unit motor oscillation means in the
        wheelset-torsion mode; the virtual ``T67`` sensor stands or falls with it.
        """
        sh = self.mode_shapes()
        return float(self.c2_nm_per_rad * (sh[1, 2] - sh[2, 2]) / sh[0, 2])

    def scaled(self, factor: float) -> ThreeInertiaModel:
        """All inertias and stiffnesses times ``factor`` (same frequencies and mode shapes)."""
        f = require_positive("factor", factor)
        return ThreeInertiaModel(
            self.j1_kgm2 * f,
            self.c1_nm_per_rad * f,
            self.j2_kgm2 * f,
            self.c2_nm_per_rad * f,
            self.j3_kgm2 * f,
            self.gear_ratio,
            self.method,
        )

    def state_space(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(A, b, c)`` of Eq. 5.1-5.5, state ``[omega1, T12, omega2, T23, omega3]``.

        Input: motor torque referred to the wheelset; output: ``omega1``.
        """
        j1, j2, j3 = self.inertias_kgm2
        c1, c2 = self.c1_nm_per_rad, self.c2_nm_per_rad
        a = np.array(
            [
                [0.0, -1.0 / j1, 0.0, 0.0, 0.0],
                [c1, 0.0, -c1, 0.0, 0.0],
                [0.0, 1.0 / j2, 0.0, -1.0 / j2, 0.0],
                [0.0, 0.0, c2, 0.0, -c2],
                [0.0, 0.0, 0.0, 1.0 / j3, 0.0],
            ]
        )
        b = np.array([1.0 / j1, 0.0, 0.0, 0.0, 0.0])
        c = np.array([1.0, 0.0, 0.0, 0.0, 0.0])
        return a, b, c


# --- reference data from a full model --------------------------------------------------------
@dataclass(frozen=True)
class FullModelReference:
    """What the reduction needs from a full drive-train model (Eq. 4.1, 4.16).

    All values referred to the wheelset. ``mode_shapes`` has the reference
    vectors ``phi2r`` and ``phi3r`` of Eq. 4.16 as columns, entries for the
    motor, the direct-driven and the indirect-driven wheel, scaled like
    :meth:`ThreeInertiaModel.mode_shapes`.
    """

    omega2_rad_s: float
    omega3_rad_s: float
    zero2_rad_s: float  # omega2 - delta2 (anti-resonance below omega2)
    zero3_rad_s: float  # omega3 - delta3
    total_inertia_kgm2: float
    mode_shapes: FloatArray
    gear_ratio: float
    wheelset_torque_per_motor_angle: float  # T67 / phi1 (referred) in the wheelset-torsion mode, N*m/rad

    @property
    def delta2_rad_s(self) -> float:
        """Pole-zero distance ``delta2`` (Fig. 4.2)."""
        return self.omega2_rad_s - self.zero2_rad_s

    @property
    def delta3_rad_s(self) -> float:
        """Pole-zero distance ``delta3`` (Fig. 4.2)."""
        return self.omega3_rad_s - self.zero3_rad_s


def full_model_reference(drivetrain: DriveTrain) -> FullModelReference:
    """Frequencies, motor-speed zeros, ``J_t`` and reference mode shapes (Eq. 4.16).

    Zeros: the anti-resonances of ``omega_r / T_e`` are the eigenfrequencies of
    the drive-train with the motor held (driving-point mobility), from
    ``scipy.linalg.eigh`` of the stiffness and inertia matrices without the
    motor row and column.
    """
    p = drivetrain.params
    rigid = drivetrain.rigid_mode  # speed of each inertia per unit motor speed
    u = drivetrain.gear_ratio()
    modal = drivetrain.modal_analysis()
    w = 2.0 * np.pi * modal.frequencies_hz
    keep = [i for i in range(drivetrain.n) if i != p.motor - 1]
    k = drivetrain.stiffness_matrix[np.ix_(keep, keep)]
    m = np.diag(drivetrain.j_kgm2[keep])
    z = np.sqrt(np.clip(scipy.linalg.eigh(k, m, eigvals_only=True), 0.0, None))
    z = np.sort(z)
    idx = [p.motor - 1, p.direct_wheel - 1, p.indirect_wheel - 1]
    # referred to the wheelset: angle / (rigid-mode ratio to the indirect wheel)
    scale = rigid[p.indirect_wheel - 1] / rigid[idx]
    shapes = modal.mode_shapes[idx][:, 1:3] * scale[:, None]
    shapes = np.column_stack([shapes[:, 0] / shapes[2, 0], -shapes[:, 1] / shapes[1, 1]])
    # an inertia J_i turning rel_i times as fast as the wheelset counts J_i rel_i^2 at the wheelset
    jt = float(np.sum(drivetrain.j_kgm2 * (rigid / rigid[p.indirect_wheel - 1]) ** 2))
    v3 = modal.mode_shapes[:, 2]
    k67 = p.shaft_index(p.wheelset_shaft)
    t67 = drivetrain.c[k67] * float(drivetrain.G[:, k67] @ v3)
    phi1 = v3[p.motor - 1] * rigid[p.indirect_wheel - 1] / rigid[p.motor - 1]
    return FullModelReference(float(w[1]), float(w[2]), float(z[0]), float(z[1]), jt, shapes, u, t67 / phi1)


# --- MAC ----------------------------------------------------------------------------------------
def modal_assurance_criterion(reference: FloatArray, other: FloatArray) -> FloatArray:
    """``MAC(i, j) = (phi_ir^T phi_j)^2 / ((phi_ir^T phi_ir)(phi_j^T phi_j))`` (Eq. 4.27).

    Parameters
    ----------
    reference, other
        Mode shapes as columns, same number of rows.
    """
    r = np.asarray(reference, dtype=float)
    o = np.asarray(other, dtype=float)
    if r.shape[0] != o.shape[0]:
        raise ParameterError(f"MAC needs equally long mode shapes, got {r.shape[0]} and {o.shape[0]} entries")
    num = (r.T @ o) ** 2
    den = np.outer(np.sum(r * r, axis=0), np.sum(o * o, axis=0))
    return np.asarray(num / den)


# --- frequency-response-based model (Eq. 4.1-4.15) ------------------------------------------------
def frequency_response_model(
    omega2_rad_s: float, omega3_rad_s: float, zero2_rad_s: float, zero3_rad_s: float, total_inertia_kgm2: float
) -> ThreeInertiaModel:
    """The frequency-response-based three-inertia model (Eq. 4.1-4.15): the model whose ``omega_r / T_e``
    has the given poles and zeros and the given total inertia (the derivation of Eq. 4.9-4.15 is in the
    module docstring).

    Parameters
    ----------
    omega2_rad_s, omega3_rad_s
        The two natural frequencies (the poles), rad/s.
    zero2_rad_s, zero3_rad_s
        The two anti-resonances (the zeros), rad/s.
    total_inertia_kgm2
        ``J_t``, the total inertia referred to the wheelset, kg·m².

    Returns
    -------
    ThreeInertiaModel
        ``J1 c1 J2 c2 J3``.

    Raises
    ------
    ModelError
        Poles and zeros that do not interlace (``zero2 < omega2 < zero3 < omega3``), or no physical (real,
        positive) solution.
    """
    w2, w3 = require_positive("omega2_rad_s", omega2_rad_s), require_positive("omega3_rad_s", omega3_rad_s)
    z2, z3 = require_positive("zero2_rad_s", zero2_rad_s), require_positive("zero3_rad_s", zero3_rad_s)
    jt = require_positive("total_inertia_kgm2", total_inertia_kgm2)
    if not z2 < w2 < z3 < w3:
        raise ModelError(f"poles and zeros must interlace: zero2 {z2} < omega2 {w2} < zero3 {z3} < omega3 {w3}")
    a0, a2 = w2**2 * w3**2, w2**2 + w3**2  # Eq. 4.3-4.4
    b0 = a0 / jt  # Eq. 4.6
    b4 = b0 / (z2**2 * z3**2)  # Eq. 4.8
    b2 = b4 * (z2**2 + z3**2)  # Eq. 4.7
    j1 = 1.0 / b4  # Eq. 4.9
    bb, pp = b2 * j1, b0 * j1
    c1 = j1 * (a2 - bb)  # Eq. 4.12
    r = jt - j1
    j2 = c1**2 / (bb * c1 - pp * r)  # Eq. 4.13
    j3 = r - j2  # Eq. 4.14
    c2 = pp * j2 * j3 / c1  # Eq. 4.15
    try:
        return ThreeInertiaModel(j1, c1, j2, c2, j3, method=ReductionMethod.FREQUENCY_RESPONSE)
    except ParameterError as exc:
        raise ModelError(f"frequency-response fit has no physical solution: {exc}") from exc


# --- modal approximation (Eq. 4.21-4.35) ------------------------------------------------------------
def modal_algorithm(
    omega2_rad_s: float,
    omega3_rad_s: float,
    mode_shapes: FloatArray,
    total_inertia_kgm2: float | None = None,
    j1_kgm2: float | None = None,
    method: ReductionMethod = ReductionMethod.MODAL_APPROXIMATION,
) -> ThreeInertiaModel:
    """Five parameters from ``omega2``, ``omega3``, the shapes and one scale (Eq. 4.30-4.35).

    Parameters
    ----------
    mode_shapes
        ``[phi2, phi3]`` as columns (3 x 2), realisable (Eq. 4.21-4.22).
    total_inertia_kgm2
        ``J_t`` fixes the scale (Eq. 4.35) ...
    j1_kgm2
        ... or ``J1 = J_s`` does (Eq. 4.48, parameter estimation).
    """
    w2, w3 = require_positive("omega2_rad_s", omega2_rad_s), require_positive("omega3_rad_s", omega3_rad_s)
    phi = np.asarray(mode_shapes, dtype=float)
    if phi.shape != (3, 2) or not np.all(np.isfinite(phi)):
        raise ParameterError(f"mode_shapes must be a finite 3x2 array, got shape {phi.shape}")
    (p21, p31), (p22, p32), (p23, p33) = phi
    c1_j1 = w3**2 * p31 / (p31 - p32)  # Eq. 4.30
    c2_j3 = w3**2 * p33 / (p33 - p32)  # Eq. 4.31
    xi = (p22 - p23) * (p31 - p32) - (p21 - p22) * (p32 - p33)  # Eq. 4.34
    if abs(xi) < 1e-12:
        raise ModelError("mode shapes are degenerate (xi = 0 in Eq. 4.34)")
    # Eq. 4.32-4.33 as the 2x2 solve of row 2 for modes 2 and 3
    lhs = np.array([[p22 - p21, p22 - p23], [p32 - p31, p32 - p33]])
    c1_j2, c2_j2 = np.linalg.solve(lhs, np.array([w2**2 * p22, w3**2 * p32]))
    # relative parameters with J1 = 1
    c1 = c1_j1
    j2 = c1 / c1_j2
    c2 = c2_j2 * j2
    j3 = c2 / c2_j3
    if min(j2, c2, j3, c1) <= 0 or not np.all(np.isfinite([j2, c2, j3])):
        raise ModelError(f"mode shapes give a non-physical model (J2 {j2:.4g}, c2 {c2:.4g}, J3 {j3:.4g} per unit J1)")
    if (total_inertia_kgm2 is None) == (j1_kgm2 is None):
        raise ParameterError("give exactly one of total_inertia_kgm2 (Eq. 4.35) and j1_kgm2 (Eq. 4.48)")
    if total_inertia_kgm2 is not None:
        scale = require_positive("total_inertia_kgm2", total_inertia_kgm2) / (1.0 + j2 + j3)
    else:
        scale = require_positive("j1_kgm2", float(j1_kgm2))  # type: ignore[arg-type]
    return ThreeInertiaModel(scale, c1 * scale, j2 * scale, c2 * scale, j3 * scale, method=method)


def realisable_shapes(omega2_rad_s: float, omega3_rad_s: float, phi31: float, phi33: float) -> FloatArray:
    """Complete ``[phi2, phi3]`` from ``phi31`` and ``phi33`` by Eq. 4.21-4.22.

    With ``phi23 = 1`` and ``phi32 = -1`` (Eq. 4.42), Eq. 4.22 gives ``phi22``
    (Eq. 4.46) and Eq. 4.21 gives ``phi21``.
    """
    r = (omega2_rad_s / omega3_rad_s) ** 2
    p22 = 1.0 - r * (1.0 + 1.0 / phi33)  # Eq. 4.22 / 4.46
    # Eq. 4.21: r = phi31 (phi21 - phi22) / (phi21 (phi31 + 1))  ->  phi21 (phi31 - r (phi31 + 1)) = phi31 phi22
    den = phi31 - r * (phi31 + 1.0)
    if abs(den) < 1e-12:
        raise ModelError(f"phi31 = {phi31} makes Eq. 4.21 singular")
    p21 = phi31 * p22 / den
    return np.array([[p21, phi31], [p22, -1.0], [1.0, phi33]])


@dataclass(frozen=True)
class ModalApproximation:
    """Result of the modal approximation (Sec. 4.3): model, shapes and quality."""

    model: ThreeInertiaModel
    mode_shapes: FloatArray
    phi33: float
    mac: FloatArray
    delta3_ratio: float  # delta3a / delta3 (Fig. 4.7)


def _approximation_for_phi33(ref: FullModelReference, phi33: float) -> ModalApproximation:
    """Approximated shapes for one trade-off value: Eq. 4.21, 4.22, 4.25 and 4.26."""
    w2, w3 = ref.omega2_rad_s, ref.omega3_rad_s
    target = ref.zero2_rad_s

    def model_for(phi31: float) -> ThreeInertiaModel:
        return modal_algorithm(w2, w3, realisable_shapes(w2, w3, phi31, phi33), ref.total_inertia_kgm2)

    def residual(phi31: float) -> float:
        try:
            return model_for(phi31).zeros_rad_s()[0] - target  # Eq. 4.25
        except (ModelError, ParameterError):
            return float("nan")

    grid = np.geomspace(1e-3, 1e3, 400)
    vals = np.array([residual(g) for g in grid])
    ok = np.isfinite(vals)
    brackets = [i for i in range(grid.size - 1) if ok[i] and ok[i + 1] and vals[i] * vals[i + 1] < 0]
    if not brackets:
        raise IdentificationError(f"phi33 = {phi33}: no phi31 matches the zero omega2 - delta2 = {target:.3f} rad/s")
    # the root closest to the reference shape
    best: ModalApproximation | None = None
    for i in brackets:
        phi31 = scipy.optimize.brentq(residual, grid[i], grid[i + 1], xtol=1e-14, rtol=1e-13)
        model = model_for(phi31)
        shapes = realisable_shapes(w2, w3, phi31, phi33)
        mac = modal_assurance_criterion(ref.mode_shapes, shapes)
        d3 = (w3 - model.zeros_rad_s()[1]) / ref.delta3_rad_s
        cand = ModalApproximation(dataclasses.replace(model, gear_ratio=ref.gear_ratio), shapes, phi33, mac, d3)
        if best is None or np.trace(cand.mac) > np.trace(best.mac):
            best = cand
    assert best is not None
    return best


def modal_approximation(
    ref: FullModelReference, phi33: float | None = None, min_mac_diagonal: float = 0.995
) -> ModalApproximation:
    """Modal-approximation model (Sec. 4.3.1-4.3.3).

    Parameters
    ----------
    ref
        Data of the full model (:func:`full_model_reference`).
    phi33
        The trade-off parameter of Eq. 4.26. ``None`` chooses it: among the
        values whose MAC diagonal stays >= ``min_mac_diagonal``, the one with
        the largest pole-zero distance ``delta3a`` (closest to the frequency
        response, Fig. 4.6-4.7). Scanned from the reference value ``phi37*``
        downwards.
    """
    if phi33 is not None:
        return _approximation_for_phi33(ref, float(phi33))
    start = float(ref.mode_shapes[2, 1])
    if not np.isfinite(start) or start <= 0:
        raise IdentificationError(f"reference phi37* = {start} is not a positive mode-shape value")
    best: ModalApproximation | None = None
    for p33 in np.linspace(start, 0.3 * start, 141):
        try:
            cand = _approximation_for_phi33(ref, float(p33))
        except IdentificationError:
            continue
        if np.min(np.diag(cand.mac)) < min_mac_diagonal:
            continue
        if best is None or cand.delta3_ratio > best.delta3_ratio:
            best = cand
    if best is None:
        raise IdentificationError(f"no trade-off phi33 keeps the MAC diagonal >= {min_mac_diagonal}")
    return best


def frequency_response_reduction(ref: FullModelReference) -> tuple[ThreeInertiaModel, FloatArray]:
    """Frequency-response model of ``ref`` and its MAC against the reference (Eq. 4.28)."""
    model = frequency_response_model(
        ref.omega2_rad_s, ref.omega3_rad_s, ref.zero2_rad_s, ref.zero3_rad_s, ref.total_inertia_kgm2
    )
    model = dataclasses.replace(model, gear_ratio=ref.gear_ratio)
    return model, modal_assurance_criterion(ref.mode_shapes, model.mode_shapes()[:, 1:])
