"""Modal estimators: virtual sensors of the reduced model (seed Ch. 5, Eq. 5.1-5.50).

All observers run on the reduced three-inertia model referred to the wheelset
(:mod:`traction_estimator.reduced_model`): input ``u = u_g T~e`` (motor torque
referred to the wheelset), measurement ``y = omega_r / u_g``. The readings are
de-scaled to drive-train positions (Eq. 5.38): the motor speed times ``u_g``;
the wheel speeds (``omega6``, ``omega7``) and shaft torques (``T45``, ``T67``)
are already at their own shafts.

* :class:`FullOrderObserver` - Luenberger estimator with the disturbance
  integrator ``z~1 + z~2`` (Eq. 5.6-5.15). The disturbance enters the wheels
  split by the separation factor ``a = 2 J3 / (J2 + J3)`` (Eq. 5.7): wheel 3
  receives ``a/2`` of it, wheel 2 ``(2 - a)/2``, so both wheels see the same
  acceleration ``z / (J2 + J3)`` (the physical reading the seed gives; the
  extracted Eq. 5.8 lost its factors 1/2; ``a = 1`` is the mean-value split).
* :class:`ReducedOrderObserver` - the four unmeasured states (Eq. 5.16-5.36),
  with the derivative-free state ``x_c = x_b - l y`` (Eq. 5.27).
* :func:`single_state_transfer_functions` - one state from two transfer
  functions ``F_T = N_T / Delta``, ``F_Omega = N_Omega / Delta`` (Eq. 5.37):
  the indirect approach by the Rosenbrock determinant (Eq. 5.39-5.44) and the
  direct approach (Eq. 5.45-5.50) which needs no observer gain.

Direct approach, derived (the extracted Eq. 5.49-5.50 are garbled)
--------------------------------------------------------------------
An estimate ``x~ = F_T u + F_Omega y`` is exact on the model when
``F_T + F_Omega G_y = G_x`` with ``G_y = c (sI - A)^-1 b``,
``G_x = r_a (sI - A)^-1 b``. Writing ``(sI - A)^-1 = sum_k A^k s^(-k-1)``,
``N_T(s) = [Delta(s) r_a - N_Omega(s) c] (sI - A)^-1 b`` is a polynomial only
if ``r_a Delta(A) = sum_k N_Omega,k c A^k`` (Eq. 5.49: a linear system with the
observability matrix), and then its coefficients are
``N_T,m = sum_{j > m} (Delta_j r_a - N_Omega,j c) A^(j-m-1) b`` (Eq. 5.50).

Discrete time
-------------
The model is discretised for the control period with a zero-order hold
(``scipy.linalg.expm`` of the augmented matrix) and the continuous design
poles ``p`` are mapped to ``z = exp(p T)``. The full-order observer is the
*current* estimator (the estimate at step ``k`` uses ``y[k]``):
``x_bar = Phi x[k-1] + Gamma u[k-1]``, ``x[k] = x_bar + L_c (y[k] - c x_bar)``,
error dynamics ``(I - L_c c) Phi`` with eigenvalues ``exp(p T)``. Gains come
from ``scipy.signal.place_poles`` on the dual system.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.signal
from numpy.typing import NDArray

from traction_contract.errors import ModelError, ParameterError
from traction_estimator.reduced_model import ThreeInertiaModel
from traction_runtime.validation import require_fields_positive

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: Names of the full-order state (Eq. 5.6).
FULL_STATE = ("omega1", "T12", "omega2", "T23", "omega3", "z")


def separation_factor(model: ThreeInertiaModel) -> float:
    """``a = 2 J3 / (J2 + J3)`` (Eq. 5.7)."""
    return 2.0 * model.j3_kgm2 / (model.j2_kgm2 + model.j3_kgm2)


def full_order_model(
    model: ThreeInertiaModel, separation: float | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(A, b, c)`` of the disturbance-extended model (Eq. 5.8-5.10), 6 states."""
    a5, b5, c5 = model.state_space()
    a_sep = separation_factor(model) if separation is None else float(separation)
    if not (math.isfinite(a_sep) and 0.0 <= a_sep <= 2.0):
        raise ParameterError(f"separation factor a must be in [0, 2], got {separation!r}")
    a = np.zeros((6, 6))
    a[:5, :5] = a5
    a[2, 5] = -(2.0 - a_sep) / (2.0 * model.j2_kgm2)
    a[4, 5] = -a_sep / (2.0 * model.j3_kgm2)
    b = np.append(b5, 0.0)
    c = np.append(c5, 0.0)
    return a, b, c


@dataclass(frozen=True)
class ObserverPoles:
    """Design poles of the estimators (Eq. 5.15, 5.25, 5.36).

    The two oscillatory pairs sit at the model's ``omega2`` and ``omega3``
    times ``frequency_scale`` with damping ratio ``zeta`` (Eq. 5.36 places them
    at ``-sigma_x +- i omega_x``); the full-order observer adds two real poles
    for the rigid-body speed and the disturbance integrator.

    Parameters
    ----------
    zeta
        Damping ratio of the oscillatory estimator poles, (0, 1).
    frequency_scale
        Natural frequency of those poles relative to the model's, > 0.
    rigid_pole_rad_s, disturbance_pole_rad_s
        Magnitudes of the two real poles (full order only), rad/s, distinct.
    """

    zeta: float = 0.2
    frequency_scale: float = 1.0
    rigid_pole_rad_s: float = 60.0
    disturbance_pole_rad_s: float = 40.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.zeta) and 0.0 < self.zeta < 1.0):
            raise ParameterError(f"ObserverPoles.zeta must be in (0, 1), got {self.zeta!r}")
        require_fields_positive(self, "frequency_scale", "rigid_pole_rad_s", "disturbance_pole_rad_s")
        if self.rigid_pole_rad_s == self.disturbance_pole_rad_s:
            raise ParameterError("ObserverPoles.rigid_pole_rad_s and disturbance_pole_rad_s must differ")

    def oscillatory(self, model: ThreeInertiaModel) -> ComplexArray:
        """The four complex poles (reduced order, Eq. 5.36)."""
        out = []
        for w in model.natural_frequencies_rad_s():
            wn = w * self.frequency_scale
            re, im = -self.zeta * wn, wn * math.sqrt(1.0 - self.zeta**2)
            out += [complex(re, im), complex(re, -im)]
        return np.array(out)

    def full(self, model: ThreeInertiaModel) -> ComplexArray:
        """All six poles of the full-order observer."""
        return np.concatenate(
            [self.oscillatory(model), np.array([-self.rigid_pole_rad_s, -self.disturbance_pole_rad_s], dtype=complex)]
        )


def zoh(a: FloatArray, b: FloatArray, dt_s: float) -> tuple[FloatArray, FloatArray]:
    """Zero-order-hold discretisation of ``dx/dt = A x + B u``.

    Parameters
    ----------
    a, b
        The continuous system and input matrices, shapes ``(n, n)`` and ``(n,)`` or ``(n, m)``.
    dt_s
        Sample period, s.

    Returns
    -------
    tuple of FloatArray
        ``(Phi, Gamma)`` with ``x[k+1] = Phi x[k] + Gamma u[k]``, from the matrix exponential of the
        augmented matrix ``[[A, B], [0, 0]] dt``.
    """
    n = a.shape[0]
    b2 = b.reshape(n, -1)
    m = np.zeros((n + b2.shape[1], n + b2.shape[1]))
    m[:n, :n] = a
    m[:n, n:] = b2
    e = scipy.linalg.expm(m * dt_s)
    return e[:n, :n], e[:n, n:].reshape(b.shape)


def observer_gain(a: FloatArray, c: FloatArray, poles: ComplexArray) -> FloatArray:
    """The observer gain that places the error poles (Eq. 5.11).

    Parameters
    ----------
    a
        System matrix, shape ``(n, n)``.
    c
        Output row, shape ``(n,)``.
    poles
        The ``n`` wanted eigenvalues of ``A - l c`` (complex ones in conjugate pairs).

    Returns
    -------
    FloatArray
        ``l``, shape ``(n,)``, with ``eig(A - l c) = poles``: ``scipy.signal.place_poles`` on the dual pair
        ``(A^T, c^T)``.
    """
    c2 = np.atleast_2d(c)
    res = scipy.signal.place_poles(a.T, c2.T, poles, method="YT")
    return np.asarray(res.gain_matrix, dtype=float).T.reshape(a.shape[0], c2.shape[0]).squeeze(-1)


def _check_dt(dt_s: float) -> float:
    if not (math.isfinite(dt_s) and 0.0 < dt_s <= 0.01):
        raise ParameterError(f"observer dt_s must be in (0, 0.01] s, got {dt_s!r}")
    return float(dt_s)


@dataclass(frozen=True)
class VirtualSensorReading:
    """De-scaled estimates at drive-train positions (Eq. 5.38, Fig. 8.2)."""

    motor_speed_rad_s: float  # omega~1 * u_g
    direct_wheel_speed_rad_s: float  # omega6
    indirect_wheel_speed_rad_s: float  # omega7
    hollow_shaft_torque_nm: float  # T45
    wheelset_shaft_torque_nm: float  # T67
    adhesion_torque_nm: float  # z~1 + z~2 (NaN for the reduced-order estimator)


class FullOrderObserver:
    """Discrete full-order Luenberger estimator with disturbance model (Eq. 5.6-5.15).

    Parameters
    ----------
    model
        The reduced model.
    dt_s
        Control period, s.
    poles
        Design poles (continuous).
    separation
        Separation factor ``a`` (default Eq. 5.7).
    """

    def __init__(
        self,
        model: ThreeInertiaModel,
        dt_s: float,
        poles: ObserverPoles | None = None,
        separation: float | None = None,
    ) -> None:
        self.model = model
        self.dt_s = _check_dt(dt_s)
        self.poles = ObserverPoles() if poles is None else poles
        self.a, self.b, self.c = full_order_model(model, separation)
        self.continuous_poles = self.poles.full(model)
        self.l_continuous = observer_gain(self.a, self.c, self.continuous_poles)
        self.phi, self.gamma = zoh(self.a, self.b, self.dt_s)
        self.discrete_poles = np.exp(self.continuous_poles * self.dt_s)
        lp = observer_gain(self.phi, self.c, self.discrete_poles)  # predictor gain
        self.l_current = np.linalg.solve(self.phi, lp)
        ilc = np.eye(6) - np.outer(self.l_current, self.c)
        # x[k] = (I - L c) Phi x[k-1] + (I - L c) Gamma u[k-1] + L y[k]
        self._m = np.empty((6, 8))
        self._m[:, :6] = ilc @ self.phi
        self._m[:, 6] = ilc @ self.gamma
        self._m[:, 7] = self.l_current
        self._z = np.zeros(8)
        self._x = np.zeros(6)
        self.u_g = model.gear_ratio
        self.initialised = False

    def error_matrix(self) -> FloatArray:
        """Discrete error dynamics ``(I - L_c c) Phi`` (eigenvalues ``exp(p T)``)."""
        return np.asarray(self._m[:, :6])

    def reset(self, motor_speed_rad_s: float | None = None) -> None:
        """Restart the estimate (all torques 0, every speed at the measured one)."""
        self._x[:] = 0.0
        if motor_speed_rad_s is not None:
            w = motor_speed_rad_s / self.u_g
            self._x[[0, 2, 4]] = w
        self._z[6] = 0.0
        self.initialised = motor_speed_rad_s is not None

    @property
    def state(self) -> FloatArray:
        """Current estimate ``[omega1, T12, omega2, T23, omega3, z]`` (wheelset-referred; a copy)."""
        return self._x.copy()

    @property
    def held_torque_nm(self) -> float:
        """``T~e`` held for the next prediction, N*m at the motor."""
        return float(self._z[6] / self.u_g)

    def load_state(self, state: FloatArray, held_torque_nm: float) -> None:
        """Continue from another observer's state (bumpless model change)."""
        x = np.asarray(state, dtype=float)
        if x.shape != (6,) or not np.all(np.isfinite(x)):
            raise ParameterError(f"observer state must be 6 finite values, got {x!r}")
        self._x[:] = x
        self._z[6] = held_torque_nm * self.u_g
        self.initialised = True

    def update(self, motor_speed_rad_s: float, electromagnetic_torque_nm: float) -> None:
        """One control step: measured ``omega_r`` and ``T~e`` of step ``k`` (motor side).

        ``T~e`` of this step is held for the next prediction (zero-order hold).
        """
        if not self.initialised:
            self.reset(motor_speed_rad_s)
        z = self._z
        z[:6] = self._x
        z[7] = motor_speed_rad_s / self.u_g
        np.dot(self._m, z, out=self._x)
        z[6] = electromagnetic_torque_nm * self.u_g

    def predict(self) -> None:
        """Advance one step without a measurement (a rejected sample): ``x = Phi x + Gamma u_held``."""
        self._x[:] = self.phi @ self._x + self.gamma * self._z[6]

    def reading(self) -> VirtualSensorReading:
        """De-scaled virtual sensors (Eq. 5.38)."""
        x = self._x
        return VirtualSensorReading(
            float(x[0] * self.u_g), float(x[2]), float(x[4]), float(x[1]), float(x[3]), float(x[5])
        )

    def run(self, motor_speed_rad_s: FloatArray, electromagnetic_torque_nm: FloatArray) -> FloatArray:
        """Whole-signal estimate, shape (N, 6), wheelset-referred (for offline analysis)."""
        w = np.asarray(motor_speed_rad_s, dtype=float)
        te = np.asarray(electromagnetic_torque_nm, dtype=float)
        out = np.empty((w.size, 6))
        self.reset(float(w[0]))
        for k in range(w.size):
            self.update(float(w[k]), float(te[k]))
            out[k] = self._x
        return out


class ReducedOrderObserver:
    """Discrete reduced-order estimator of ``[T12, omega2, T23, omega3]`` (Eq. 5.16-5.36).

    Partition of the five-state model (Eq. 5.28-5.33): ``x_a = omega1`` is
    measured, ``x_b`` is estimated. Discrete form (same partition of the ZOH
    model ``Phi``, ``Gamma``): ``x_c[k+1] = F x_c[k] + G_y y[k] + G_u u[k]``,
    ``x_b[k] = x_c[k] + l y[k]`` with ``F = Phi_bb - l Phi_ab`` (Eq. 5.27).
    """

    def __init__(self, model: ThreeInertiaModel, dt_s: float, poles: ObserverPoles | None = None) -> None:
        self.model = model
        self.dt_s = _check_dt(dt_s)
        self.poles = ObserverPoles() if poles is None else poles
        a, b, _c = model.state_space()
        self.a_aa, self.a_ab, self.a_ba, self.a_bb = a[0, 0], a[0, 1:], a[1:, 0], a[1:, 1:]
        self.b_a, self.b_b = b[0], b[1:]
        self.continuous_poles = self.poles.oscillatory(model)
        self.l_continuous = observer_gain(self.a_bb, self.a_ab, self.continuous_poles)  # Eq. 5.25
        phi, gam = zoh(a, b, self.dt_s)
        p_aa, p_ab, p_ba, p_bb = phi[0, 0], phi[0, 1:], phi[1:, 0], phi[1:, 1:]
        g_a, g_b = gam[0], gam[1:]
        self.discrete_poles = np.exp(self.continuous_poles * self.dt_s)
        ell = observer_gain(p_bb, p_ab, self.discrete_poles)
        self.l_discrete = ell
        f = p_bb - np.outer(ell, p_ab)
        self.f = f
        self._m = np.empty((4, 6))
        self._m[:, :4] = f
        self._m[:, 4] = f @ ell + p_ba - ell * p_aa
        self._m[:, 5] = g_b - ell * g_a
        self._z = np.zeros(6)
        self._xc = np.zeros(4)
        self._xb = np.zeros(4)
        self.u_g = model.gear_ratio
        self._y = 0.0
        self.initialised = False

    def reset(self, motor_speed_rad_s: float) -> None:
        """Restart with torques 0 and wheel speeds at the measured speed."""
        y = motor_speed_rad_s / self.u_g
        self._xb[:] = (0.0, y, 0.0, y)
        self._xc[:] = self._xb - self.l_discrete * y
        self._y = y
        self.initialised = True

    def update(self, motor_speed_rad_s: float, electromagnetic_torque_nm: float) -> None:
        """Advance to step ``k`` with ``y[k]``, using ``y[k-1]`` and ``u[k-1]`` (held)."""
        if not self.initialised:
            self.reset(motor_speed_rad_s)
            self._z[5] = electromagnetic_torque_nm * self.u_g
            return
        z = self._z
        z[:4] = self._xc
        z[4] = self._y
        np.dot(self._m, z, out=self._xc)
        self._y = motor_speed_rad_s / self.u_g
        np.add(self._xc, self.l_discrete * self._y, out=self._xb)
        z[5] = electromagnetic_torque_nm * self.u_g

    def reading(self) -> VirtualSensorReading:
        """De-scaled virtual sensors; the motor speed is the measurement itself."""
        x = self._xb
        return VirtualSensorReading(
            float(self._y * self.u_g), float(x[1]), float(x[3]), float(x[0]), float(x[2]), float("nan")
        )

    def run(self, motor_speed_rad_s: FloatArray, electromagnetic_torque_nm: FloatArray) -> FloatArray:
        """Whole-signal estimate of ``[T12, omega2, T23, omega3]``, shape (N, 4)."""
        w = np.asarray(motor_speed_rad_s, dtype=float)
        te = np.asarray(electromagnetic_torque_nm, dtype=float)
        out = np.empty((w.size, 4))
        self.initialised = False
        for k in range(w.size):
            self.update(float(w[k]), float(te[k]))
            out[k] = self._xb
        return out


# --- single state by two transfer functions (Sec. 5.3) ---------------------------------------------
@dataclass(frozen=True)
class SingleStateTransferFunctions:
    """``F_T = N_T / Delta`` (from ``u``) and ``F_Omega = N_Omega / Delta`` (from ``y``), Eq. 5.37.

    Coefficients in descending powers of ``s``.
    """

    n_t: FloatArray
    n_omega: FloatArray
    delta: FloatArray
    state: str = field(default="T23")

    def frequency_response(self, w_rad_s: FloatArray) -> tuple[ComplexArray, ComplexArray]:
        """``(F_T(j w), F_Omega(j w))``."""
        s = 1j * np.asarray(w_rad_s, dtype=float)
        den = np.polyval(self.delta, s)
        return np.polyval(self.n_t, s) / den, np.polyval(self.n_omega, s) / den


def _selector(state: str) -> FloatArray:
    if state not in FULL_STATE:
        raise ParameterError(f"unknown estimator state {state!r}; choose one of {', '.join(FULL_STATE)}")
    r = np.zeros(6)
    r[FULL_STATE.index(state)] = 1.0
    return r


def rosenbrock_numerator(a: FloatArray, b: FloatArray, c: FloatArray, d: float = 0.0) -> FloatArray:
    """Coefficients of ``det [[sI - A, -b], [c, d]]`` (Eq. 5.39), by evaluation and interpolation.

    The determinant is evaluated at ``n + 1`` points on a circle of radius
    ``rho = max|eig(A)|`` and the polynomial of degree ``n`` recovered by
    an inverse DFT (well conditioned there).
    """
    n = a.shape[0]
    rho = max(float(np.max(np.abs(np.linalg.eigvals(a)))), 1.0)
    k = np.arange(n + 1)
    pts = rho * np.exp(2j * np.pi * k / (n + 1))
    vals = np.empty(n + 1, dtype=complex)
    for i, s in enumerate(pts):
        m = np.zeros((n + 1, n + 1), dtype=complex)
        m[:n, :n] = s * np.eye(n) - a
        m[:n, n] = -b
        m[n, :n] = c
        m[n, n] = d
        vals[i] = np.linalg.det(m)
    # p(s) = sum_j a_j s^j at s_k = rho w^k, w = exp(2 pi i / (n+1)), gives vals_k = sum_j (a_j rho^j) w^(jk),
    # which numpy's forward FFT inverts (its kernel is w^(-jk))
    coef_asc = np.fft.fft(vals) / (n + 1) / rho ** np.arange(n + 1)
    return np.real(coef_asc[::-1])


def observer_transfer_functions(
    a: FloatArray, b: FloatArray, c: FloatArray, poles: ComplexArray, r_a: FloatArray, method: str = "direct"
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(N_T, N_Omega, Delta)`` of ``r_a x~`` of a Luenberger observer, descending powers (Eq. 5.39-5.50).

    ``x~' = A x~ + b u + l (y - c x~)`` with ``eig(A - l c) = poles``; ``r_a`` selects
    a state (Sec. 5.3) or is a feedback gain vector (Eq. 6.26-6.29). ``"direct"``
    never computes ``l`` (derivation in the module docstring), ``"indirect"`` uses
    the Rosenbrock determinants.
    """
    delta = np.real(np.poly(poles))  # [1, Delta_{n-1}, ..., Delta_0]
    n = a.shape[0]
    if method == "indirect":
        ell = observer_gain(a, c, poles)
        a_bar = a - np.outer(ell, c)
        n_t = rosenbrock_numerator(a_bar, b, r_a)[1:]  # degree <= n-1 (leading term is d = 0)
        n_om = rosenbrock_numerator(a_bar, ell, r_a)[1:]
        return n_t, n_om, delta
    if method != "direct":
        raise ParameterError(f"method must be 'direct' or 'indirect', got {method!r}")
    powers = [np.linalg.matrix_power(a, k) for k in range(n + 1)]
    # Eq. 5.49: sum_k N_omega,k c A^k = r_a Delta(A)
    obs = np.array([c @ powers[k] for k in range(n)])  # rows c A^k, k = 0..n-1
    rhs = sum(delta[n - j] * (r_a @ powers[j]) for j in range(n + 1))
    try:
        n_om_asc = np.linalg.solve(obs.T, rhs)
    except np.linalg.LinAlgError as exc:
        raise ModelError(f"model not observable from the motor speed: {exc}") from exc
    # Eq. 5.50: N_T,m = sum_{j>m} (Delta_j r_a - N_omega,j c) A^(j-m-1) b
    n_om_full = np.append(n_om_asc, 0.0)  # N_omega,n = 0
    n_t_asc = np.zeros(n)
    for m in range(n):
        acc = 0.0
        for j in range(m + 1, n + 1):
            acc += float((delta[n - j] * r_a - n_om_full[j] * c) @ powers[j - m - 1] @ b)
        n_t_asc[m] = acc
    return n_t_asc[::-1], n_om_asc[::-1], delta


def single_state_transfer_functions(
    model: ThreeInertiaModel, poles: ObserverPoles | None = None, state: str = "T23", method: str = "direct"
) -> SingleStateTransferFunctions:
    """``F_T`` and ``F_Omega`` of one state of the full-order estimator (Eq. 5.37-5.50).

    Parameters
    ----------
    method
        ``"indirect"``: Rosenbrock determinants with the gain ``l`` (Eq. 5.39-5.44);
        ``"direct"``: coefficient matching without ``l`` (Eq. 5.45-5.50, derivation
        in the module docstring).
    """
    poles = ObserverPoles() if poles is None else poles
    a, b, c = full_order_model(model)
    n_t, n_om, delta = observer_transfer_functions(a, b, c, poles.full(model), _selector(state), method)
    return SingleStateTransferFunctions(n_t, n_om, delta, state)
