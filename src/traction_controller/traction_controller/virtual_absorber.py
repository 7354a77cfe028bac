"""Virtual absorber (seed Sec. 6.4, Eq. 6.30-6.49): a mechanical absorber on the indirect-driven wheel, emulated.

The mechanical absorber (Sec. 6.4.1)
------------------------------------
An inertia ``J_a`` tied to the indirect-driven wheel (the last inertia of the
reduced chain) by a spring ``c_a`` and a damper ``d_a``. :func:`tuned_absorber`
tunes it to the wheelset-torsion mode ``omega3`` of the reduced model by Den
Hartog's rule for a mass ratio ``mu = J_a / J3``: ``omega_a = omega3 / (1 +
mu)``, ``zeta_a = sqrt(3 mu / (8 (1 + mu)^3))``, ``c_a = J_a omega_a^2``,
``d_a = 2 zeta_a J_a omega_a``. Re-running it on every new reduced model is the
adaptation to wear and ageing the seed asks for (Sec. 6.4.2, last paragraph).

The design equation (Eq. 6.30-6.31), derived
--------------------------------------------
The controller adds two feedbacks to the torque reference, through the
actuator ``G'_a = 1 / (tau s + 1)`` (PT1, Eq. 6.3):
``T_e = G'_a (T* - F_T T_e - F_Omega omega1)``. With the motor-speed transfer
function of the chain without absorber ``omega1 = G_na T_e`` (Eq. 4.23 for n =
3), ``omega1 / T* = G'_a G_na / (1 + G'_a (F_T + F_Omega G_na))``. Asking it to
equal ``G'_a G_wa``, the chain *with* the absorber (n + 1 inertias), gives

    F_T + F_Omega G_na = (G_na - G_wa) / (G'_a G_wa)                  (6.31)

Case I (``F_T = 0``): ``F_Omega = (G_na - G_wa) / (G'_a G_na G_wa)`` (6.45);
case II (``F_Omega = 0``): ``F_T = (G_na - G_wa) / (G'_a G_wa)`` (6.47). The
signal-flow-graph products of Eq. 6.46 / 6.48 are garbled in the extracted
text; we compute the same transfer functions from driving-point impedances
instead. With ``Z = 1 / G`` (torque per speed at the motor),
``Z = J1 s + H(s)``, where ``H`` is the torque in the first spring of the rest
of the chain when its base (the motor) moves with ``omega1``: a strictly
proper state space (:func:`chain_base_impedance`). Then

    F_Omega = (tau s + 1) (H_wa - H_na)                      (case I)
    F_T     = (tau s + 1) (H_wa - H_na) G_na                 (case II)

``H_wa - H_na`` vanishes at ``s = 0`` like ``J_a s``, which cancels the
integrator of ``G_na``: ``F_T(0) = J_a / J_t``. Both are proper and realised
as state spaces (for ``F_T`` the series connection with the unobservable
``s = 0`` mode projected out, :func:`_remove_unobservable_origin_mode`); the
tests check Eq. 6.31 on a frequency grid.

What the design equation cannot do (found here, proved in the tests)
-------------------------------------------------------------------
Eq. 6.31 fixes only the motor-speed response. ``omega1 / T*`` of the closed
loop has the plant's zeros ``N1`` (the motor-clamped modes, Eq. 4.23's
numerator) in its numerator, and ``G_wa`` does not: every exact solution must
cancel them with controller poles. The closed loop on the design model
therefore has the characteristic polynomial ``(tau s + 1) D_wa(s) N1(s)^2``
(case I): the absorber system's poles, plus the motor-clamped modes twice,
untouched. On the real drive the wheelset-torsion mode lies next to such a
zero (curved-tooth drive: pole 428.6, zero 423.7 rad/s) and the negative
adhesion damping acts on exactly the wheels that move while the motor stands
still: the hidden mode goes unstable as in the standard loop. Measured:
``traction damping-limit --scheme virtual_absorber_eq631`` (README of the package).
The runtime ``virtual_absorber`` scheme therefore mounts the absorber on the
observer's indirect-driven wheel instead (:mod:`traction_controller.observer_absorber`).

Units: the design works on the wheelset-referred reduced model (torques
``u T``, speeds ``omega / u``); :class:`VirtualAbsorberController` takes and
returns motor-side values (``F_Omega / u^2``; ``F_T`` is a torque ratio).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from traction_contract.errors import ParameterError
from traction_controller.linear_analysis import DiscreteController
from traction_controller.speed import PIParameters, PISpeedController
from traction_estimator.reduced_model import ThreeInertiaModel
from traction_runtime.validation import require_fields_positive, require_positive

if TYPE_CHECKING:  # python-control (and the matplotlib it loads) only where a transfer function is built
    import control

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


class AbsorberCase(enum.Enum):
    """Which feedback carries the absorber (Tab. 6.3)."""

    SPEED = "case_i"  # F_T = 0
    TORQUE = "case_ii"  # F_Omega = 0
    NOISE_OPTIMAL = "case_iii"  # the split of Eq. 6.31 with the least sensor-noise torque (Eq. 6.49)


@dataclass(frozen=True)
class ChainModel:
    """An n-inertia chain (motor first), wheelset-referred, with viscous damping per spring.

    ``inertias_kgm2[0]`` is the motor side; spring ``k`` joins inertias ``k`` and ``k + 1``.
    """

    inertias_kgm2: tuple[float, ...]
    stiffnesses_nm_per_rad: tuple[float, ...]
    dampings_nms_per_rad: tuple[float, ...]

    def __post_init__(self) -> None:
        n = len(self.inertias_kgm2)
        if n < 2:
            raise ParameterError(f"ChainModel needs at least 2 inertias, got {n}")
        if len(self.stiffnesses_nm_per_rad) != n - 1 or len(self.dampings_nms_per_rad) != n - 1:
            raise ParameterError(
                f"ChainModel: {n} inertias need {n - 1} stiffnesses and dampings, got "
                f"{len(self.stiffnesses_nm_per_rad)} and {len(self.dampings_nms_per_rad)}"
            )
        for name, vals, allow_zero in (
            ("inertias_kgm2", self.inertias_kgm2, False),
            ("stiffnesses_nm_per_rad", self.stiffnesses_nm_per_rad, False),
            ("dampings_nms_per_rad", self.dampings_nms_per_rad, True),
        ):
            for k, v in enumerate(vals):
                require_positive(f"ChainModel.{name}[{k}]", v, allow_zero=allow_zero)

    @staticmethod
    def from_reduced(model: ThreeInertiaModel, damping_ratio: float = 0.0) -> ChainModel:
        """The reduced three-inertia model with stiffness-proportional damping ``d = 2 zeta c / omega3``."""
        if not (math.isfinite(damping_ratio) and 0 <= damping_ratio < 1):
            raise ParameterError(f"damping_ratio must be in [0, 1), got {damping_ratio!r}")
        _w2, w3 = model.natural_frequencies_rad_s()
        c = (model.c1_nm_per_rad, model.c2_nm_per_rad)
        return ChainModel(
            (model.j1_kgm2, model.j2_kgm2, model.j3_kgm2), c, tuple(2 * damping_ratio * ci / w3 for ci in c)
        )

    @property
    def total_inertia_kgm2(self) -> float:
        """``J_t``."""
        return float(sum(self.inertias_kgm2))

    def with_absorber(self, absorber: MechanicalAbsorber) -> ChainModel:
        """The chain with the absorber tied to its last inertia (``n + 1`` inertias, Fig. 6.11b)."""
        return ChainModel(
            (*self.inertias_kgm2, absorber.inertia_kgm2),
            (*self.stiffnesses_nm_per_rad, absorber.stiffness_nm_per_rad),
            (*self.dampings_nms_per_rad, absorber.damping_nms_per_rad),
        )

    def state_space(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(A, b, c)`` from the motor torque to ``omega1``; state ``[omega_1 .. omega_n, T_1 .. T_{n-1}]``."""
        n = len(self.inertias_kgm2)
        m = 2 * n - 1
        a = np.zeros((m, m))
        for k in range(n - 1):  # spring k between inertia k and k+1: T_k' = c (w_k - w_k+1)
            c, d = self.stiffnesses_nm_per_rad[k], self.dampings_nms_per_rad[k]
            a[n + k, k], a[n + k, k + 1] = c, -c
            for i, sign in ((k, -1.0), (k + 1, 1.0)):  # torque on inertia k is -(T + d dw), on k+1 +(T + d dw)
                j = self.inertias_kgm2[i]
                a[i, n + k] += sign / j
                a[i, k] += sign * d / j
                a[i, k + 1] -= sign * d / j
        b = np.zeros(m)
        b[0] = 1.0 / self.inertias_kgm2[0]
        c_out = np.zeros(m)
        c_out[0] = 1.0
        return a, b, c_out

    def motor_speed_response(self, s: ArrayLike) -> ComplexArray:
        """``G(s) = omega1 / T_e`` on the points ``s``."""
        a, b, c = self.state_space()
        return response(siso(a, b, c, 0.0), s)


def chain_base_impedance(chain: ChainModel) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    """``H(s)``: torque in the first spring per base speed ``omega1``, the rest of the chain free.

    State ``[T_1 .. T_{n-1}, omega_2 .. omega_n]``; returns ``(A, b, c, d)`` with
    ``H = c (sI - A)^-1 b + d`` (``d`` = the first damper). ``Z = J1 s + H`` is
    the driving-point impedance at the motor.
    """
    j = chain.inertias_kgm2[1:]
    c = chain.stiffnesses_nm_per_rad
    d = chain.dampings_nms_per_rad
    n = len(j)
    m = 2 * n
    a = np.zeros((m, m))
    b = np.zeros(m)

    def rel(i: int) -> tuple[FloatArray, float]:  # relative speed across spring i: w_{i-1} - w_i (w_-1 = base)
        row = np.zeros(m)
        if i > 0:
            row[n + i - 1] = 1.0
        row[n + i] -= 1.0
        return row, (1.0 if i == 0 else 0.0)

    for i in range(n):
        r, rb = rel(i)
        a[i], b[i] = c[i] * r, c[i] * rb
        acc, accb = d[i] * r, d[i] * rb
        acc[i] += 1.0
        if i + 1 < n:
            r2, _ = rel(i + 1)
            acc = acc - d[i + 1] * r2
            acc[i + 1] -= 1.0
        a[n + i], b[n + i] = acc / j[i], accb / j[i]
    r0, rb0 = rel(0)
    out = d[0] * r0
    out[0] += 1.0
    return a, b, out, d[0] * rb0


@dataclass(frozen=True)
class MechanicalAbsorber:
    """``J_a``, ``c_a``, ``d_a`` of an absorber on the indirect-driven wheel (wheelset-referred)."""

    inertia_kgm2: float
    stiffness_nm_per_rad: float
    damping_nms_per_rad: float

    def __post_init__(self) -> None:
        require_fields_positive(self, "inertia_kgm2", "stiffness_nm_per_rad", "damping_nms_per_rad")

    @property
    def frequency_rad_s(self) -> float:
        """``sqrt(c_a / J_a)``."""
        return math.sqrt(self.stiffness_nm_per_rad / self.inertia_kgm2)


def tuned_absorber(
    model: ThreeInertiaModel, mass_ratio: float = 0.1, frequency_ratio: float = 1.0
) -> MechanicalAbsorber:
    """Den Hartog tuning to the reduced model's ``omega3`` (module docstring); ``J_a = mass_ratio J3``."""
    if not (math.isfinite(mass_ratio) and 0 < mass_ratio <= 2):
        raise ParameterError(f"mass_ratio must be in (0, 2], got {mass_ratio!r}")
    if not (math.isfinite(frequency_ratio) and 0.5 <= frequency_ratio <= 2):
        raise ParameterError(f"frequency_ratio must be in [0.5, 2], got {frequency_ratio!r}")
    _w2, w3 = model.natural_frequencies_rad_s()
    ja = mass_ratio * model.j3_kgm2
    wa = frequency_ratio * w3 / (1 + mass_ratio)
    zeta = math.sqrt(3 * mass_ratio / (8 * (1 + mass_ratio) ** 3))
    return MechanicalAbsorber(ja, ja * wa**2, 2 * zeta * ja * wa)


def siso(a: FloatArray, b: FloatArray, c: FloatArray, d: float) -> control.StateSpace:
    """A continuous SISO ``x' = A x + b u``, ``y = c x + d u`` as python-control's ``StateSpace``."""
    import control

    n = np.asarray(a).shape[0]
    return control.ss(
        np.asarray(a, dtype=float).reshape(n, n),
        np.asarray(b, dtype=float).reshape(n, 1),
        np.asarray(c, dtype=float).reshape(1, n),
        [[float(d)]],
    )


def response(sys_: control.StateSpace, s: ArrayLike) -> ComplexArray:
    """The frequency response of a SISO system on the points ``s`` (python-control's evaluation)."""
    pts = np.atleast_1d(np.asarray(s, dtype=complex))
    return np.atleast_1d(np.asarray(sys_(pts), dtype=complex))


def tustin(sys_: control.StateSpace, dt_s: float) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    """Tustin (bilinear) discretisation at ``dt_s`` (python-control's ``sample``): ``(A, b, c, d)``, 1-D b and c."""
    dsys = sys_.sample(dt_s, method="bilinear")
    return np.asarray(dsys.A), np.asarray(dsys.B)[:, 0], np.asarray(dsys.C)[0], float(dsys.D[0, 0])


def _times_lead(sys_: control.StateSpace, tau_s: float) -> control.StateSpace:
    """``(tau s + 1) H`` for a strictly proper ``H`` (``d = 0``): ``y + tau y'``."""
    a, b, c, d = sys_.A, sys_.B[:, 0], sys_.C[0], float(sys_.D[0, 0])
    if d != 0.0:
        raise ParameterError("(tau s + 1) H needs a strictly proper H")
    return siso(a, b, c + tau_s * c @ a, float(tau_s * c @ b))


def _remove_unobservable_origin_mode(sys_: control.StateSpace) -> control.StateSpace:
    """Drop the eigenvalue at ``s = 0`` that the output does not see (the rigid body of ``G_na`` behind ``J_a s``).

    With the right and left eigenvectors ``v0``, ``w0`` of that eigenvalue, the
    basis ``Q = [v0, N]`` (``N`` spanning the vectors orthogonal to ``w0``)
    block-diagonalises ``A``; ``c v0 = 0`` makes the ``v0`` coordinate
    unobservable and it is removed. The transfer function is unchanged (tested).

    Not ``control.minreal``: for a state space it needs SLICOT (``slycot``'s ``tb01pd``), and it removes
    whatever its tolerance finds near-cancelling; here exactly the one mode the derivation names goes.
    """
    a, b, c, d = sys_.A, sys_.B[:, 0], sys_.C[0], float(sys_.D[0, 0])
    lam, left, right = scipy.linalg.eig(a, left=True, right=True)
    k = int(np.argmin(np.abs(lam)))
    scale = float(np.max(np.abs(lam)))
    v0 = np.real_if_close(right[:, k]).real
    w0 = np.real_if_close(left[:, k]).real
    if abs(lam[k]) > 1e-9 * scale:
        raise ParameterError(f"no eigenvalue at s = 0 to remove (nearest {lam[k]!r})")
    seen = abs(float(c @ v0)) / (np.linalg.norm(c) * np.linalg.norm(v0))
    if seen > 1e-9:
        raise ParameterError(f"the s = 0 mode is observable (relative {seen:.1e}): F_T would hold an integrator")
    q = np.column_stack([v0, scipy.linalg.null_space(w0[None, :])])
    qi = np.linalg.inv(q)
    a2, b2, c2 = qi @ a @ q, qi @ b, c @ q
    return siso(a2[1:, 1:], b2[1:], c2[1:], d)


@dataclass(frozen=True)
class VirtualAbsorberDesign:
    """Case I or II of Eq. 6.31 for a chain model, absorber and actuator lag.

    Parameters
    ----------
    chain
        Reduced model without absorber (``G_na``), wheelset-referred, n >= 2 inertias.
    absorber
        The virtual absorber on the last inertia (``G_wa`` has n + 1 inertias).
    tau_s
        PT1 approximation of the actuator (Eq. 6.3).
    case
        :class:`AbsorberCase`.
    """

    chain: ChainModel
    absorber: MechanicalAbsorber
    tau_s: float = 1.36e-3
    case: AbsorberCase = AbsorberCase.SPEED
    blend: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.blend) and 0.0 <= self.blend <= 1.0):
            raise ParameterError(f"VirtualAbsorberDesign.blend must be in [0, 1], got {self.blend!r}")
        if not (math.isfinite(self.tau_s) and 0 < self.tau_s < 0.1):
            raise ParameterError(f"VirtualAbsorberDesign.tau_s must be in (0, 0.1) s, got {self.tau_s!r}")
        if not isinstance(self.case, AbsorberCase):
            raise ParameterError(f"VirtualAbsorberDesign.case must be an AbsorberCase, got {self.case!r}")

    def impedance_difference(self) -> control.StateSpace:
        """``H_wa - H_na`` (= ``Z_wa - Z_na``), parallel connection, strictly proper."""
        a1, b1, c1, d1 = chain_base_impedance(self.chain.with_absorber(self.absorber))
        a2, b2, c2, d2 = chain_base_impedance(self.chain)
        a = np.zeros((a1.shape[0] + a2.shape[0],) * 2)
        a[: a1.shape[0], : a1.shape[0]] = a1
        a[a1.shape[0] :, a1.shape[0] :] = a2
        return siso(a, np.concatenate([b1, b2]), np.concatenate([c1, -c2]), d1 - d2)

    def f_omega(self) -> control.StateSpace:
        """``F_Omega(s)``: case I (Eq. 6.45); zero in case II; ``blend`` times case I's in case III."""
        if self.case is AbsorberCase.TORQUE or (self.case is AbsorberCase.NOISE_OPTIMAL and self.blend == 0.0):
            return siso(np.zeros((0, 0)), np.zeros(0), np.zeros(0), 0.0)
        f = _times_lead(self.impedance_difference(), self.tau_s)
        w = self.blend if self.case is AbsorberCase.NOISE_OPTIMAL else 1.0
        return siso(f.A, f.B, w * f.C, w * float(f.D[0, 0]))

    def f_t(self) -> control.StateSpace:
        """``F_T(s)``: case II (Eq. 6.47); zero in case I; ``1 - blend`` times case II's in case III."""
        if self.case is AbsorberCase.SPEED or (self.case is AbsorberCase.NOISE_OPTIMAL and self.blend == 1.0):
            return siso(np.zeros((0, 0)), np.zeros(0), np.zeros(0), 0.0)
        diff = self.impedance_difference()
        d_a, d_b, d_c, d_d = diff.A, diff.B[:, 0], diff.C[0], float(diff.D[0, 0])
        a, b, c = self.chain.state_space()
        n, m = a.shape[0], d_a.shape[0]
        # series: T_e -> G_na -> omega1 -> (H_wa - H_na)
        a_s = np.zeros((n + m, n + m))
        a_s[:n, :n] = a
        a_s[n:, :n] = np.outer(d_b, c)
        a_s[n:, n:] = d_a
        b_s = np.concatenate([b, np.zeros(m)])
        c_s = np.concatenate([d_d * c, d_c])
        sys_ = _remove_unobservable_origin_mode(siso(a_s, b_s, c_s, 0.0))
        f = _times_lead(sys_, self.tau_s)
        w = 1.0 - self.blend if self.case is AbsorberCase.NOISE_OPTIMAL else 1.0
        return siso(f.A, f.B, w * f.C, w * float(f.D[0, 0]))

    def design_identity_residual(self, omega_rad_s: FloatArray) -> float:
        """Largest relative error of Eq. 6.31 on ``s = j omega``."""
        s = 1j * np.asarray(omega_rad_s, dtype=float)
        g_na = self.chain.motor_speed_response(s)
        g_wa = self.chain.with_absorber(self.absorber).motor_speed_response(s)
        ga = 1.0 / (self.tau_s * s + 1.0)
        lhs = response(self.f_t(), s) + response(self.f_omega(), s) * g_na
        rhs = (g_na - g_wa) / (ga * g_wa)
        return float(np.max(np.abs(lhs - rhs) / np.maximum(np.abs(rhs), 1e-300)))


@dataclass(frozen=True)
class AbsorberTuning:
    """What the runtime absorber is built from (the design stage): absorber, model damping, case."""

    mass_ratio: float = 0.05
    frequency_ratio: float = 1.1
    design_damping_ratio: float = 0.15
    tau_s: float = 1.36e-3
    case: AbsorberCase = AbsorberCase.SPEED
    blend: float = 0.0

    def design(self, model: ThreeInertiaModel) -> VirtualAbsorberDesign:
        """Eq. 6.31 for ``model`` (re-run on every new reduced model: the adaptation of Sec. 6.4.2)."""
        return VirtualAbsorberDesign(
            ChainModel.from_reduced(model, self.design_damping_ratio),
            tuned_absorber(model, self.mass_ratio, self.frequency_ratio),
            self.tau_s,
            self.case,
            self.blend,
        )


class VirtualAbsorberController:
    """Standard PI (anti-windup of Fig. 6.6) plus the virtual absorber feedbacks, discrete (Fig. 6.15).

    ``T* = PI(omega1* - omega1) - kappa (F_Omega omega1 + F_T T~e)``, motor side
    (``F_Omega / u^2``), Tustin at the control period; ``kappa`` fades the
    absorber in (Tab. 6.4). :meth:`retune` swaps the filters for a new reduced
    model bumplessly: the new filters start from the least-norm state that gives
    the same feedback torque.
    """

    def __init__(
        self,
        tuning: AbsorberTuning,
        model: ThreeInertiaModel,
        pi: PIParameters | None = None,
    ) -> None:
        self.pi_params = PIParameters() if pi is None else pi
        self.pi = PISpeedController(self.pi_params)
        self.tuning = tuning
        self.kappa = 1.0
        self._build(model)
        self._xw = np.zeros(self._aw.shape[0])
        self._xt = np.zeros(self._at.shape[0])
        self._w0: float | None = None
        self._last_feedback = 0.0

    def _build(self, model: ThreeInertiaModel) -> None:
        d = self.tuning.design(model)
        dt = self.pi_params.dt_s
        u2 = model.gear_ratio**2
        self.design = d
        fw, ft = d.f_omega(), d.f_t()
        if fw.nstates:
            aw, bw, cw, dw = tustin(fw, dt)
        else:
            aw, bw, cw, dw = np.zeros((0, 0)), np.zeros(0), np.zeros(0), 0.0
        if ft.nstates:
            at, bt, ct, dtt = tustin(ft, dt)
        else:
            at, bt, ct, dtt = np.zeros((0, 0)), np.zeros(0), np.zeros(0), 0.0
        self._aw, self._bw, self._cw, self._dw = aw, bw / u2, cw, dw / u2
        self._at, self._bt, self._ct, self._dt = at, bt, ct, dtt

    def reset(self) -> None:
        """PI and both feedback filters at rest; the speed offset taken again at the next sample."""
        self.pi.reset()
        self._xw = np.zeros(self._aw.shape[0])
        self._xt = np.zeros(self._at.shape[0])
        self._w0 = None
        self._last_feedback = 0.0

    def feedback_nm(self, motor_speed_rad_s: float, electromagnetic_torque_nm: float) -> float:
        """One step of ``F_Omega omega1 + F_T T~e``, motor side.

        The speed enters as the deviation from its first sample: ``F_Omega(0) = 0``,
        so a constant offset never matters, and the filter starts at rest.
        """
        if self._w0 is None:
            self._w0 = motor_speed_rad_s
        w = motor_speed_rad_s - self._w0
        te = electromagnetic_torque_nm
        y = float(self._cw @ self._xw) + self._dw * w + float(self._ct @ self._xt) + self._dt * te
        self._xw = self._aw @ self._xw + self._bw * w
        self._xt = self._at @ self._xt + self._bt * te
        self._last_feedback = y
        return y

    def retune(self, model: ThreeInertiaModel) -> None:
        """New filters for a new reduced model, bumplessly (module docstring of the class)."""
        old = self._last_feedback
        self._build(model)
        # least-norm filter states that reproduce the last feedback value
        c = np.concatenate([self._cw, self._ct])
        x = c * (old / float(c @ c)) if c.any() else c
        self._xw, self._xt = x[: self._cw.size].copy(), x[self._cw.size :].copy()

    def step(self, omega1_ref_rad_s: float, motor_speed_rad_s: float, electromagnetic_torque_nm: float) -> float:
        """Motor-side ``T*`` (limited by the PI's torque limit)."""
        fb = self.kappa * self.feedback_nm(motor_speed_rad_s, electromagnetic_torque_nm)
        lim = self.pi_params.torque_limit_nm
        return max(-lim, min(lim, self.pi.step(omega1_ref_rad_s - motor_speed_rad_s) - fb))

    def linear(self) -> DiscreteController:
        """The linear controller from ``[omega_meas, T~e]`` to ``T*`` for :mod:`linear_analysis`."""
        p = self.pi_params
        pic = p.linear()
        nw, nt, npi = self._aw.shape[0], self._at.shape[0], pic.a.shape[0]
        n = npi + nw + nt
        a = np.zeros((n, n))
        b = np.zeros((n, 2))
        a[:npi, :npi] = pic.a
        b[:npi] = pic.b
        a[npi : npi + nw, npi : npi + nw] = self._aw
        b[npi : npi + nw, 0] = self._bw
        a[npi + nw :, npi + nw :] = self._at
        b[npi + nw :, 1] = self._bt
        c = np.concatenate([pic.c, -self.kappa * self._cw, -self.kappa * self._ct])
        d = pic.d + np.array([-self.kappa * self._dw, -self.kappa * self._dt])
        return DiscreteController(a, b, c, d)
