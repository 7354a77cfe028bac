"""The virtual absorber as the seed describes it working: an absorber on the *estimated* indirect-driven wheel.

Why not Eq. 6.31 alone
----------------------
:mod:`traction_controller.virtual_absorber` solves the design equation Eq.
6.30-6.31 exactly (cases I-III) and proves what that costs: an exact solution
matches ``omega1 / T*`` by cancelling the plant's zeros (the motor-clamped
modes) with controller poles, so the wheelset mode that lies next to such a
zero keeps the standard loop's damping limit (-0.04 s/m on the curved-tooth
drive). The seed's result (-0.12 s/m, Tab. 6.5 / 8.1) needs a controller that
does not cancel.

The absorber on the observer (Fig. 6.11b / 6.12b with the estimator of Ch. 5)
-----------------------------------------------------------------------------
The seed mounts the absorber "virtually ... to the reduced model at the same
location in the drive-train, namely the indirect-driven wheel", fed by ``T~e``
and ``omega_r`` (Fig. 6.12b). Here that is done literally:

1. the extended observer (:class:`traction_estimator.observers.FullOrderObserver`,
   Eq. 5.6-5.15) estimates the indirect-driven wheel's speed ``omega~3`` from
   ``omega_r`` and ``T~e``;
2. the mechanical absorber of Sec. 6.4.1 (``J_a = mu J3``, Den Hartog ``c_a``,
   ``d_a`` tuned to ``frequency_ratio * omega3``, :func:`tuned_absorber`) is
   simulated on that speed: ``z_a' = omega~3 - omega_a``,
   ``J_a omega_a' = c_a z_a + d_a (omega~3 - omega_a)``; the torque it would
   exert on the wheel is ``-T_a`` with ``T_a = c_a z_a + d_a (omega~3 - omega_a)``;
3. the motor cannot push on the wheel, so it applies the torque with the same
   *modal* force on the wheelset mode: with that mode's shape ``phi``
   (speeds of the reduced model), ``phi1 T_m = -phi3 T_a``, i.e.
   ``T_m = -g (phi3 / phi1) T_a`` (wheelset-referred), ``g`` = ``modal_gain_scale``
   (1 = exact modal equivalence; the tuning absorbs the actuator lag).

``T* = PI(omega1* - omega1) - kappa T_m / u`` (Fig. 6.15: the standard PI
unchanged, ``kappa`` fades the absorber in, Tab. 6.4). As a linear two-input
controller this *is* an ``F_T(s)``, ``F_Omega(s)`` pair of Fig. 6.12b
(:meth:`ObserverAbsorberController.linear`) -- one that does not satisfy Eq. 6.31
exactly and therefore does not cancel the hidden mode.

Adaptation (Sec. 6.4.2, last paragraph): on every new reduced model the
observer, the absorber (``J3``, ``omega3``) and the modal gain (``phi3 / phi1``)
are re-derived with the stored ratios (:meth:`ObserverAbsorberController.retune`,
bumpless: observer and absorber states carried over).

Design stage: the six ratios are tuned per drive-train against the linearised
*full* plant (:func:`~traction_controller.design.virtual_absorber.tune_observer_absorber`,
``tools/tune_virtual_absorber.py``,
``data/virtual_absorber/<name>.yaml``): the most negative damping limit with
every pole decaying at ``margin_1_s`` or faster, the encoder-noise ``T_e`` RMS
at most ``noise_limit_nm`` (below modal state control's, Sec. 6.6.1).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import scipy.optimize
import scipy.signal
import yaml
from numpy.typing import NDArray

from traction_contract.errors import ParameterError
from traction_controller.linear_analysis import (
    DiscreteController,
)
from traction_controller.speed import PIParameters, PISpeedController, require_finite_inputs
from traction_controller.tuning import read_design_file
from traction_controller.virtual_absorber import MechanicalAbsorber, tuned_absorber
from traction_estimator.observers import FullOrderObserver, ObserverPoles
from traction_estimator.reduced_model import ThreeInertiaModel
from traction_runtime.validation import require_positive

FloatArray = NDArray[np.float64]
ABSORBER_DIR = Path(__file__).resolve().parent / "data" / "virtual_absorber"
#: Every closed-loop pole at dmu/dDv = 0 decays at >= 2 1/s on the full plant (as the modal state tuning).
MARGIN_RADIUS = math.exp(-2.0 * 1e-3)

_RANGES: dict[str, tuple[float, float]] = {
    "mass_ratio": (0.005, 2.0),
    "frequency_ratio": (0.5, 2.0),
    "modal_gain_scale": (-20.0, 20.0),
    "observer_zeta": (1e-4, 0.999),
    "observer_frequency_scale": (0.5, 2.0),
    "observer_rigid_pole_rad_s": (1.0, 2000.0),
}


@dataclass(frozen=True)
class ObserverAbsorberTuning:
    """Design stage of one drive-train series and the figures it reaches (module docstring)."""

    drivetrain: str
    mass_ratio: float
    frequency_ratio: float
    modal_gain_scale: float
    observer_zeta: float
    observer_frequency_scale: float
    observer_rigid_pole_rad_s: float
    linear_limit_s_per_m: float = 0.0
    margin_1_s: float = 0.0
    margin_limit_s_per_m: float = 0.0
    noise_torque_rms_nm: float = 0.0
    noise_limit_nm: float = 440.0

    def __post_init__(self) -> None:
        for key, (lo, hi) in _RANGES.items():
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
                raise ParameterError(f"ObserverAbsorberTuning.{key} must be in [{lo}, {hi}], got {v!r}")
        for key in ("linear_limit_s_per_m", "margin_1_s", "margin_limit_s_per_m", "noise_torque_rms_nm"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ParameterError(f"ObserverAbsorberTuning.{key} must be a finite number, got {v!r}")
        require_positive("ObserverAbsorberTuning.noise_limit_nm", self.noise_limit_nm)

    def observer_poles(self) -> ObserverPoles:
        """Poles of the extended observer (disturbance pole at 0.6 x the rigid pole, as the modal state tuning)."""
        return ObserverPoles(
            zeta=self.observer_zeta,
            frequency_scale=self.observer_frequency_scale,
            rigid_pole_rad_s=self.observer_rigid_pole_rad_s,
            disturbance_pole_rad_s=0.6 * self.observer_rigid_pole_rad_s,
        )

    def absorber(self, model: ThreeInertiaModel) -> MechanicalAbsorber:
        """``J_a``, ``c_a``, ``d_a`` for ``model`` (Den Hartog at ``frequency_ratio * omega3``)."""
        return tuned_absorber(model, self.mass_ratio, self.frequency_ratio)

    def to_yaml(self) -> str:
        """YAML text (``schema_version: 1``)."""
        return yaml.safe_dump({"schema_version": 1, **asdict(self)}, sort_keys=False)


def load_observer_absorber(name_or_path: str | Path) -> ObserverAbsorberTuning:
    """Stored tuning by drive-train name or YAML path; errors name the file, the field and the reason."""
    path, data = read_design_file(name_or_path, ABSORBER_DIR, "virtual absorber tuning")
    fields = set(ObserverAbsorberTuning.__dataclass_fields__)
    if set(data) - fields or {"drivetrain", *_RANGES} - set(data):
        raise ParameterError(
            f"{path}: fields differ: unknown {sorted(set(data) - fields)}, "
            f"missing {sorted({'drivetrain', *_RANGES} - set(data))}"
        )
    try:
        return ObserverAbsorberTuning(**data)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from exc


def modal_gain(model: ThreeInertiaModel) -> float:
    """``phi3 / phi1`` of the wheelset-torsion mode (``omega3``) of the reduced model (speeds, Eq. 5.1-5.5).

    The motor torque with the same modal force on that mode as a torque on the
    indirect-driven wheel, per unit of the latter. Raises when the motor is
    (nearly) a node of the mode: no motor torque could act on it.
    """
    a5, _b5, _c5 = model.state_space()
    lam, vecs = np.linalg.eig(a5)
    w3 = model.natural_frequencies_rad_s()[1]
    i = int(np.argmin(np.abs(lam - 1j * w3)))
    v = vecs[:, i]
    ratio = complex(v[0] / v[4])
    if abs(ratio) < 1e-3:
        raise ParameterError(f"the motor is a node of the wheelset mode (phi1/phi3 = {abs(ratio):.1e}): no modal gain")
    return float((1.0 / ratio).real)


class ObserverAbsorberController:
    """Standard PI + the absorber on the observer's indirect-driven wheel, discrete (module docstring).

    ``step`` takes the motor-side speed reference, measured speed and ``T~e``
    and returns the limited motor-side ``T*``; ``kappa`` (0-1) fades the
    absorber in (Tab. 6.4). The observer is shared with the front end
    (``observer``).
    """

    def __init__(
        self, tuning: ObserverAbsorberTuning, model: ThreeInertiaModel, pi: PIParameters | None = None
    ) -> None:
        self.tuning = tuning
        self.pi_params = PIParameters() if pi is None else pi
        self.pi = PISpeedController(self.pi_params)
        self.kappa = 1.0
        self._xa = np.zeros(2)
        self._w0: float | None = None
        self.last_feedback_nm = 0.0
        self._build(model)

    def _build(self, model: ThreeInertiaModel) -> None:
        dt = self.pi_params.dt_s
        self.model = model
        self.u_g = model.gear_ratio
        self.observer = FullOrderObserver(model, dt, self.tuning.observer_poles())
        self.absorber = ab = self.tuning.absorber(model)
        ja, ca, da = ab.inertia_kgm2, ab.stiffness_nm_per_rad, ab.damping_nms_per_rad
        a = np.array([[0.0, -1.0], [ca / ja, -da / ja]])
        b = np.array([[1.0], [da / ja]])
        c = np.array([[ca, -da]])
        d = np.array([[da]])
        ad, bd, cd, dd, _ = scipy.signal.cont2discrete((a, b, c, d), dt, method="bilinear")
        self._ad, self._bd, self._cd, self._dd = ad, bd[:, 0], cd[0], float(dd[0, 0])
        self.gain = self.tuning.modal_gain_scale * modal_gain(model)  # T_m = -gain T_a (wheelset-referred)

    def reset(self) -> None:
        """PI, observer and absorber at rest (the observer restarts at the next measured speed)."""
        self.pi.reset()
        self.observer.reset()
        self._xa = np.zeros(2)
        self._w0 = None
        self.last_feedback_nm = 0.0

    def feedback_nm(self, motor_speed_rad_s: float, electromagnetic_torque_nm: float) -> float:
        """Update the observer and the absorber; the motor-side torque ``T_m / u`` the absorber asks for.

        The absorber sees ``omega~3`` relative to its first estimate (a spring-mass
        absorber exerts no torque on a constant speed, so the offset only
        avoids a start transient).
        """
        obs = self.observer
        obs.update(motor_speed_rad_s, electromagnetic_torque_nm)
        w3 = float(obs._x[4])
        if self._w0 is None:
            self._w0 = w3
        d3 = w3 - self._w0
        t_a = float(self._cd @ self._xa) + self._dd * d3
        self._xa = self._ad @ self._xa + self._bd * d3
        self.last_feedback_nm = fb = self.gain * t_a / self.u_g
        return fb

    def step(self, omega1_ref_rad_s: float, motor_speed_rad_s: float, electromagnetic_torque_nm: float) -> float:
        """Motor-side ``T*`` (limited by the PI's torque limit)."""
        require_finite_inputs(omega1_ref_rad_s, motor_speed_rad_s, electromagnetic_torque_nm)
        fb = self.kappa * self.feedback_nm(motor_speed_rad_s, electromagnetic_torque_nm)
        lim = self.pi_params.torque_limit_nm
        return max(-lim, min(lim, self.pi.step(omega1_ref_rad_s - motor_speed_rad_s) - fb))

    def retune(self, model: ThreeInertiaModel) -> None:
        """New observer, absorber and modal gain for a new reduced model; states carried over (bumpless)."""
        obs = self.observer
        state, held, started = obs.state, obs.held_torque_nm, obs.initialised
        xa, w0 = self._xa.copy(), self._w0
        self._build(model)
        if started:
            self.observer.load_state(state, held)
        self._xa, self._w0 = xa, w0

    def linear(self) -> DiscreteController:
        """The linear controller from ``[omega_meas, T~e]`` (motor side) to ``T*`` for :mod:`linear_analysis`.

        State ``[PI (2), x~[k-1] (6), T~e[k-1], x_a (2)]``; the same equations as :meth:`step`
        in the unsaturated range (tested).
        """
        p = self.pi_params
        pic = p.linear()
        u = self.u_g
        m = self.observer._m
        mx, mu, my = m[:, :6], m[:, 6], m[:, 7]
        n = 2 + 6 + 1 + 2
        a = np.zeros((n, n))
        b = np.zeros((n, 2))
        c = np.zeros(n)
        d = np.zeros(2)
        a[:2, :2], b[:2], c[:2], d[:] = pic.a, pic.b, pic.c, pic.d
        a[2:8, 2:8] = mx
        a[2:8, 8] = mu * u
        b[2:8, 0] = my / u
        b[8, 1] = 1.0
        # omega~3[k] = r_x x~[k-1] + r_t T~e[k-1] + r_y omega_meas[k]
        r_x, r_t, r_y = mx[4], mu[4] * u, my[4] / u
        a[9:, 9:] = self._ad
        a[9:, 2:8] += np.outer(self._bd, r_x)
        a[9:, 8] += self._bd * r_t
        b[9:, 0] += self._bd * r_y
        g = -self.kappa * self.gain / u  # T* += -kappa gain T_a / u
        c[9:] += g * self._cd
        c[2:8] += g * self._dd * r_x
        c[8] += g * self._dd * r_t
        d[0] += g * self._dd * r_y
        return DiscreteController(a, b, c, d)

    def feedback_linear(self) -> DiscreteController:
        """The absorber's share of :meth:`linear` alone: ``-kappa T_m / u`` from ``[omega_meas, T~e]``, no PI.

        The PI's two states lead :meth:`linear`'s state vector and feed nothing else, so the rest is the
        observer and absorber (the yellow channel of
        :class:`~traction_controller.virtual_filters.VirtualFilterController`).
        """
        full = self.linear()
        p = self.pi_params
        pic = p.linear()
        k = pic.a.shape[0]
        return DiscreteController(full.a[k:, k:].copy(), full.b[k:].copy(), full.c[k:].copy(), full.d - pic.d)
