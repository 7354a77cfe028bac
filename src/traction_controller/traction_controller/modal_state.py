"""Modal state control with integral action and the extended observer (seed Sec. 6.2, Eq. 6.1-6.29).

Design model (Eq. 6.1-6.5), referred to the wheelset like the reduced model
(:mod:`traction_estimator.reduced_model`): ``x_c = [omega1, T12, omega2, T23,
omega3, T_e]`` with the electric part as a first-order lag ``tau_s``
(Eq. 6.3-6.4), input ``T*`` (wheelset-referred, ``u T*_motor``), output
``omega1``. Integral action on the speed error (Eq. 6.6) gives the seventh
state ``x_i``; the feedback ``r = [r1 .. r6, -r7]`` (Eq. 6.8) places the seven
closed-loop poles (``scipy.signal.place_poles``, Eq. 6.7):

* the two vibration modes at the model's ``omega2``, ``omega3`` (times
  ``frequency_scale``) with damping ratio ``zeta``,
* the electric pole left where the first-order lag has it (``-1/tau_s``),
* two real poles for the rigid-body speed and the integrator.

The mechanical states come from the extended observer of the estimator core
(:class:`traction_estimator.observers.FullOrderObserver`, Eq. 5.6-5.15); the
electric state is the measured ``T~e`` (Sec. 6.2.2: the observer order drops
by one). Feed-forward in its simplest form (Eq. 6.20-6.21): the speed states
are fed back relative to ``omega1*`` (``F1 = F3 = F5 = 1``), the torque states
absolutely (``F2 = F4 = F6 = F_V = 0``).

Two forms of the same controller
--------------------------------
* **time domain** (:meth:`ModalStateDesign.continuous`): observer + state
  feedback + integrator, continuous time;
* **frequency domain** (:meth:`ModalStateDesign.frequency_domain`, Eq.
  6.22-6.29): ``T* = -(N_T/Delta) T_e - (N_Omega/Delta) omega1 + r7 x_i`` with
  the observer polynomial ``Delta`` (Eq. 6.25), ``N_Omega`` and ``N_T`` from
  the direct approach with ``r_a = [r1 .. r5, 0]`` (Eq. 6.26, 6.28-6.29; the
  extracted formulas are garbled: they are the observer transfer functions of
  :func:`traction_estimator.observers.observer_transfer_functions` with ``r_a``
  as the output row, plus ``N_T6 = r6``, Eq. 6.27).

The tests close both forms around the design model and compare poles and
frequency responses. The runtime controller (:class:`ModalStateController`)
is the discrete counterpart at the control period: the augmented model is
discretised with a zero-order hold, the integrator is the forward sum of the
measured speed error, and the same poles are placed as ``exp(p T)``; with the
discrete (current) observer the closed loop on the design model has exactly
those poles plus the observer's (separation principle, tested).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.signal
from numpy.typing import NDArray

from traction_contract.errors import ParameterError
from traction_controller.linear_analysis import DiscreteController
from traction_controller.speed import require_finite_inputs
from traction_estimator.observers import (
    FullOrderObserver,
    ObserverPoles,
    full_order_model,
    observer_gain,
    observer_transfer_functions,
    zoh,
)
from traction_estimator.reduced_model import ThreeInertiaModel
from traction_runtime.validation import require_fields_positive, require_positive

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


@dataclass(frozen=True)
class ModalStatePoles:
    """Closed-loop poles of the modal state controller (Eq. 6.7).

    Parameters
    ----------
    zeta
        Damping ratio of the two vibration-mode pole pairs, (0, 1).
    frequency_scale
        Their natural frequency relative to the model's ``omega2``, ``omega3``.
    rigid_pole_rad_s, integral_pole_rad_s
        Magnitudes of the two real poles (rigid-body speed, integrator), distinct.
    decay_1_s
        If > 0, the vibration-mode poles are ``-decay +- j omega`` instead (Eq. 5.36
        style: a fixed added decay rate, which is what a gradient limit asks for).
    decay3_1_s, frequency_scale3
        Separate values for the wheelset mode (``omega3``); 0 = as for ``omega2``.
    """

    zeta: float = 0.25
    frequency_scale: float = 1.0
    rigid_pole_rad_s: float = 40.0
    integral_pole_rad_s: float = 15.0
    decay_1_s: float = 0.0
    decay3_1_s: float = 0.0
    frequency_scale3: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.zeta) and 0.0 < self.zeta < 1.0):
            raise ParameterError(f"ModalStatePoles.zeta must be in (0, 1), got {self.zeta!r}")
        require_fields_positive(self, "frequency_scale", "rigid_pole_rad_s", "integral_pole_rad_s")
        require_fields_positive(self, "decay_1_s", "decay3_1_s", "frequency_scale3", allow_zero=True)
        if self.rigid_pole_rad_s == self.integral_pole_rad_s:
            raise ParameterError("ModalStatePoles.rigid_pole_rad_s and integral_pole_rad_s must differ")

    def continuous(self, model: ThreeInertiaModel, tau_s: float) -> ComplexArray:
        """The seven continuous poles."""
        out: list[complex] = []
        for i, w in enumerate(model.natural_frequencies_rad_s()):
            third = i == 1
            wn = w * (self.frequency_scale3 if third and self.frequency_scale3 > 0 else self.frequency_scale)
            decay = self.decay3_1_s if third and self.decay3_1_s > 0 else self.decay_1_s
            if decay > 0:  # -sigma +- j omega (Eq. 5.36 style)
                re, im = -decay, wn
            else:
                re, im = -self.zeta * wn, wn * math.sqrt(1.0 - self.zeta**2)
            out += [complex(re, im), complex(re, -im)]
        out += [complex(-1.0 / tau_s), complex(-self.rigid_pole_rad_s), complex(-self.integral_pole_rad_s)]
        return np.array(out)


def design_model(model: ThreeInertiaModel, tau_s: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The design model of modal state control (Eq. 6.3-6.5): the reduced three-inertia model with the
    actuator as a first-order lag (Eq. 6.1), referred to the wheelset.

    Parameters
    ----------
    model
        The reduced three-inertia model (:class:`~traction_estimator.reduced_model.ThreeInertiaModel`).
    tau_s
        The actuator's time constant ``tau_s``, s.

    Returns
    -------
    tuple of FloatArray
        ``(A_c, b_c, c_c)``: system matrix, input column (``T*``) and the measured output row (the motor
        speed).

    Raises
    ------
    ParameterError
        ``tau_s`` not finite and positive.
    """
    require_positive("tau_s", tau_s)
    a5, _b5, _c5 = model.state_space()
    a = np.zeros((6, 6))
    a[:5, :5] = a5
    a[0, 5] = 1.0 / model.j1_kgm2
    a[5, 5] = -1.0 / tau_s
    b = np.zeros(6)
    b[5] = 1.0 / tau_s
    c = np.zeros(6)
    c[0] = 1.0
    return a, b, c


def _place(a: FloatArray, b: FloatArray, poles: ComplexArray) -> FloatArray:
    res = scipy.signal.place_poles(a, b.reshape(-1, 1), poles, method="YT")
    return np.asarray(res.gain_matrix, dtype=float).ravel()


@dataclass(frozen=True)
class ContinuousForm:
    """Continuous controller: gains and observer (time domain) and its frequency-domain numerators."""

    gains: FloatArray  # r = [r1 .. r6, -r7] (Eq. 6.8)
    a_ic: FloatArray
    b_ic: FloatArray
    observer_a: FloatArray
    observer_b: FloatArray
    observer_c: FloatArray
    observer_l: FloatArray
    observer_poles: ComplexArray
    controller_poles: ComplexArray


@dataclass(frozen=True)
class FrequencyForm:
    """``T* = -(N_T/Delta) T_e - (N_Omega/Delta) omega1 + r7 x_i`` (Eq. 6.22-6.29), descending powers."""

    n_t: FloatArray
    n_omega: FloatArray
    delta: FloatArray
    r7: float


@dataclass(frozen=True)
class ModalStateDesign:
    """Design of the modal state controller for one reduced model.

    Parameters
    ----------
    model
        Reduced model (wheelset-referred, with its gear ratio).
    poles
        Closed-loop controller poles.
    observer
        Poles of the extended observer.
    tau_s
        First-order approximation of the torque control + inverter + motor (Eq. 6.3).
    dt_s
        Control period.
    """

    model: ThreeInertiaModel
    poles: ModalStatePoles = field(default_factory=ModalStatePoles)
    observer: ObserverPoles = field(default_factory=ObserverPoles)
    tau_s: float = 1.36e-3
    dt_s: float = 1e-3

    def __post_init__(self) -> None:
        if not (math.isfinite(self.dt_s) and 0 < self.dt_s <= 0.01):
            raise ParameterError(f"ModalStateDesign.dt_s must be in (0, 0.01] s, got {self.dt_s!r}")
        design_model(self.model, self.tau_s)

    # --- continuous (Eq. 6.1-6.29) -----------------------------------------------------------
    def continuous(self) -> ContinuousForm:
        """Time-domain design in continuous time (Eq. 6.6-6.8) with the continuous observer."""
        a, b, c = design_model(self.model, self.tau_s)
        a_ic = np.zeros((7, 7))
        a_ic[:6, :6] = a
        a_ic[6, :6] = -c  # x_i' = omega1* - omega1 (Eq. 6.6)
        b_ic = np.append(b, 0.0)
        p = self.poles.continuous(self.model, self.tau_s)
        r = _place(a_ic, b_ic, p)
        ao, bo, co = full_order_model(self.model)
        po = self.observer.full(self.model)
        lo = observer_gain(ao, co, po)
        return ContinuousForm(r, a_ic, b_ic, ao, bo, co, lo, po, p)

    def frequency_domain(self, method: str = "direct") -> FrequencyForm:
        """``N_T``, ``N_Omega``, ``Delta`` of Eq. 6.22-6.29."""
        cf = self.continuous()
        r = cf.gains
        r_a = np.array([r[0], r[1], r[2], r[3], r[4], 0.0])  # Eq. 6.26 (no feedback of z~)
        n_t, n_om, delta = observer_transfer_functions(
            cf.observer_a, cf.observer_b, cf.observer_c, cf.observer_poles, r_a, method
        )
        n_t_full = r[5] * delta + np.concatenate([[0.0], n_t])  # N_t6 = r6 (Eq. 6.27)
        return FrequencyForm(n_t_full, n_om, delta, float(-r[6]))

    # --- discrete runtime design ------------------------------------------------------------
    def discrete_model(self) -> tuple[FloatArray, FloatArray]:
        """``(Phi_ic, Gamma_ic)`` of the runtime design model, state ``[x_m (5), T_e, x_i]``.

        The mechanics see ``T_e`` held over each period (as the observer assumes,
        ZOH of Eq. 5.1-5.5), the first-order lag is discretised exactly, and the
        integrator is the forward sum of the speed error.
        """
        a5, b5, c5 = self.model.state_space()
        phi_m, gam_m = zoh(a5, b5, self.dt_s)
        alpha = math.exp(-self.dt_s / self.tau_s)
        phi_ic = np.zeros((7, 7))
        phi_ic[:5, :5] = phi_m
        phi_ic[:5, 5] = gam_m
        phi_ic[5, 5] = alpha
        phi_ic[6, :5] = -self.dt_s * c5
        phi_ic[6, 6] = 1.0
        gam_ic = np.zeros(7)
        gam_ic[5] = 1.0 - alpha
        return phi_ic, gam_ic

    def discrete_gains(self) -> tuple[FloatArray, ComplexArray]:
        """Gains ``[r1 .. r6, -r7]`` placing ``exp(p T)`` on :meth:`discrete_model`."""
        phi_ic, gam_ic = self.discrete_model()
        pz = np.exp(self.poles.continuous(self.model, self.tau_s) * self.dt_s)
        return _place(phi_ic, gam_ic, pz), pz


class ModalStateController:
    """Discrete modal state controller with the extended observer (runtime form).

    ``step`` takes the motor-side speed reference, measured speed and ``T~e``
    and returns the limited motor-side ``T*``. Windup prevention: the
    integrator holds while the command is saturated in the direction of the
    error (Fig. 6.6a); the observer runs on the measured (saturated) ``T~e``,
    which is the controller windup prevention of Sec. 6.3.1.
    """

    def __init__(self, design: ModalStateDesign, torque_limit_nm: float = 10_000.0) -> None:
        self.design = design
        self.limit = require_positive("torque_limit_nm", torque_limit_nm)
        self.gains, self.discrete_poles = design.discrete_gains()
        self.observer = FullOrderObserver(design.model, design.dt_s, design.observer)
        self.u_g = design.model.gear_ratio
        self.x_i = 0.0
        self.saturated = False
        self.last_unlimited_nm = 0.0
        self._r_mech = np.append(self.gains[:5], 0.0)  # z~ is not fed back

    def reset(self, integral: float = 0.0) -> None:
        """Restart the observer and set the integrator (wheelset-referred torque units)."""
        self.observer.reset()
        self.x_i = float(integral)
        self.saturated = False

    def step(self, omega1_ref_rad_s: float, motor_speed_rad_s: float, electromagnetic_torque_nm: float) -> float:
        """One control period (motor-side quantities in and out)."""
        require_finite_inputs(omega1_ref_rad_s, motor_speed_rad_s, electromagnetic_torque_nm)
        u_g = self.u_g
        obs = self.observer
        obs.update(motor_speed_rad_s, electromagnetic_torque_nm)
        x = obs._x
        w_ref = omega1_ref_rad_s / u_g
        r = self.gains
        dev = (
            r[0] * (x[0] - w_ref)
            + r[1] * x[1]
            + r[2] * (x[2] - w_ref)
            + r[3] * x[3]
            + r[4] * (x[4] - w_ref)
            + r[5] * electromagnetic_torque_nm * u_g
        )
        v = (-dev - r[6] * self.x_i) / u_g  # r[6] = -r7
        self.last_unlimited_nm = v
        u = min(max(v, -self.limit), self.limit)
        self.saturated = u != v
        err = w_ref - motor_speed_rad_s / u_g
        winding = self.saturated and (v > 0) == (-r[6] * err > 0)
        if not winding:
            self.x_i += self.design.dt_s * err
        return u

    def track(self, torque_nm: float) -> None:
        """Shift the integrator so that the last output would have been ``torque_nm`` (bumpless start, Fig. 6.7).

        The output depends on ``x_i`` through ``-r[6] / u_g``; moving ``x_i`` by
        ``-(torque - v) u_g / r[6]`` makes the next output continue from ``torque_nm``.
        """
        r6 = self.gains[6]
        if r6 != 0.0:
            self.x_i -= (torque_nm - self.last_unlimited_nm) * self.u_g / r6

    def linear(self) -> DiscreteController:
        """The linear controller (zero reference) for :mod:`traction_controller.linear_analysis`.

        State ``[x~[k-1] (6), T~e[k-1], x_i[k]]``, input ``[omega_meas, T~e]`` (motor side).
        """
        obs = self.observer
        u_g = self.u_g
        m = obs._m
        mx, mu, my = m[:, :6], m[:, 6], m[:, 7]
        r = self.gains
        rm = self._r_mech
        dt = self.design.dt_s
        a = np.zeros((8, 8))
        b = np.zeros((8, 2))
        a[:6, :6] = mx
        a[:6, 6] = mu * u_g
        b[:6, 0] = my / u_g
        b[6, 1] = 1.0  # T~e[k] stored
        a[7, 7] = 1.0
        b[7, 0] = -dt / u_g
        # T* = (1/u_g) [-(rm . x~[k]) - r6 u_g T~e[k] - r[6] x_i]
        c = np.zeros(8)
        c[:6] = -(rm @ mx) / u_g
        c[6] = -(rm @ mu) * u_g / u_g
        c[7] = -r[6] / u_g
        d = np.array([-(rm @ my) / u_g / u_g, -r[5]])
        return DiscreteController(a, b, c, d)
