"""Passive readhesion and its advanced front end (seed Sec. 6.1, Fig. 6.1, Tab. 6.1).

:class:`ReadhesionFrontEnd` works on the virtual wheelset-shaft torque
``T~67`` of the modal estimator, sample by sample:

1. band-pass around the wheelset-torsion mode (a second-order section per
   edge, ``scipy.signal.butter`` as SOS, stepped in place): the alternating
   component, i.e. the slip-stick vibration;
2. its envelope: ``|x|`` low-passed and scaled by ``pi/2`` (the mean of
   ``|sin|`` is ``2/pi``);
3. the tolerance band: ``T_p* = max(0, envelope - A_max)`` (the nonlinearity
   suppressing negative values), the output to the passive controller;
4. the closed-loop damping ``sigma_cl``: the least-squares slope of
   ``ln(envelope)`` over a sliding window - the long one (``window_s``) for the
   slowly growing events near the limit, the short one (``short_window_s``)
   once that one shows fast growth (above ``fast_growth_1_s``), which the long
   window would smear into the saturation;
5. the mapping ``sigma_cl -> dmu/dDv``: ``g = (sigma_cl - sigma_0) / k`` where
   ``sigma_0`` is the growth rate of the mode at ``g = 0`` (the drive's and the
   speed controller's damping, the seed's ``sigma_sys + sigma_pi``) and ``k`` the
   slope ``d sigma / d g``; both come from the linearised full plant with the
   actual speed controller (:func:`calibrate_mapping`), so the "constant factor"
   of the seed is computed, not guessed;
6. the recommendation of Tab. 6.1 from the signs of ``T_p*`` and ``g``.

:class:`PassiveReadhesion` is the state-of-the-art scheme: a band-pass on the
motor speed at the same mode; while its envelope exceeds a threshold the
reference torque is reduced by an integrator, and released again at a set rate.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
import scipy.signal
from numpy.typing import NDArray

from traction_contract.errors import ParameterError
from traction_controller.linear_analysis import DiscreteController, closed_loop, linear_plant
from traction_plant.drivetrain import DriveTrainParameters
from traction_runtime.validation import require_fields_positive

FloatArray = NDArray[np.float64]


class Recommendation(enum.IntEnum):
    """Tab. 6.1; values equal ``ControllerStatus.RECOMMENDATION_*``."""

    NO_ACTION = 0  # T_p* = 0, gradient > 0
    ATTENTION = 1  # T_p* = 0, gradient < 0
    TP_EVALUATION = 2  # T_p* > 0, gradient > 0
    TR_REDUCTION = 3  # T_p* > 0, gradient < 0


def recommendation(tp_nm: float, gradient_s_m: float) -> Recommendation:
    """Tab. 6.1."""
    if tp_nm > 0.0:
        return Recommendation.TR_REDUCTION if gradient_s_m < 0.0 else Recommendation.TP_EVALUATION
    return Recommendation.ATTENTION if gradient_s_m < 0.0 else Recommendation.NO_ACTION


@dataclass(frozen=True)
class GradientMapping:
    """``g = (sigma_cl - sigma_0) / k`` (Fig. 6.1 mapping), from :func:`calibrate_mapping`."""

    sigma0_1_s: float
    slope_1_s_per_s_m: float
    mode_frequency_hz: float

    def gradient_s_m(self, sigma_cl_1_s: float) -> float:
        """The adhesion gradient that explains a closed-loop growth rate."""
        return (sigma_cl_1_s - self.sigma0_1_s) / self.slope_1_s_per_s_m


def mode_growth_rate_1_s(
    drivetrain: DriveTrainParameters, ctrl: DiscreteController, gradient_s_m: float
) -> tuple[float, float]:
    """``(growth rate, frequency)`` of the closed-loop wheelset-torsion mode at ``gradient_s_m``.

    The mode is the closed-loop eigenvalue nearest to the drive's 3rd
    eigenfrequency; growth rate ``ln|z| / T`` (positive: growing).
    """
    from traction_plant.drivetrain import DriveTrain

    f3 = float(DriveTrain(drivetrain).modal_analysis().frequencies_hz[2])
    dt = 1e-3
    z = np.linalg.eigvals(closed_loop(linear_plant(drivetrain, gradient_s_m, dt), ctrl))
    f = np.abs(np.angle(z)) / (2 * np.pi * dt)
    i = int(np.argmin(np.abs(f - f3) + 1e3 * (np.imag(z) < 0)))
    return float(math.log(abs(z[i])) / dt), float(f[i])


def calibrate_mapping(
    drivetrain: DriveTrainParameters, ctrl: DiscreteController, gradients_s_m: FloatArray | None = None
) -> GradientMapping:
    """Least-squares line ``sigma(g)`` of the wheelset mode over ``gradients_s_m`` (default -0.14..0)."""
    g = np.linspace(-0.14, 0.0, 15) if gradients_s_m is None else np.asarray(gradients_s_m, dtype=float)
    rates = np.array([mode_growth_rate_1_s(drivetrain, ctrl, float(x))[0] for x in g])
    slope, sigma0 = np.polyfit(g, rates, 1)
    f = mode_growth_rate_1_s(drivetrain, ctrl, float(g[-1]))[1]
    if not slope < 0:
        raise ParameterError(f"the wheelset mode does not lose damping as the gradient falls (slope {slope:.3g})")
    return GradientMapping(float(sigma0), float(slope), f)


class _SOS:
    """Second-order sections stepped sample by sample (transposed direct form II)."""

    def __init__(self, sos: FloatArray) -> None:
        self.sos = np.asarray(sos, dtype=float)
        self.z = np.zeros((self.sos.shape[0], 2))

    def step(self, x: float) -> float:
        for i in range(self.sos.shape[0]):
            b0, b1, b2, _a0, a1, a2 = self.sos[i]
            z = self.z[i]
            y = b0 * x + z[0]
            z[0] = b1 * x - a1 * y + z[1]
            z[1] = b2 * x - a2 * y
            x = y
        return x


@dataclass(frozen=True)
class FrontEndParameters:
    """Settings of the advanced front end.

    Parameters
    ----------
    mode_frequency_hz
        Centre of the band-pass (the wheelset-torsion mode).
    bandwidth
        Relative half-width of the band-pass.
    envelope_time_constant_s
        Low-pass of ``|x|``.
    max_amplitude_nm
        ``A_max``: vibration amplitude tolerated without triggering (tolerance band).
    window_s, short_window_s, fast_growth_1_s
        Sliding windows of the ``ln(envelope)`` slope and the switch between them.
    min_envelope_nm
        Below this the slope is not evaluated (noise floor); the gradient then reads 0.
    dt_s
        Control period.
    """

    mode_frequency_hz: float
    bandwidth: float = 0.25
    envelope_time_constant_s: float = 0.01
    max_amplitude_nm: float = 30_000.0
    window_s: float = 0.5
    short_window_s: float = 0.2
    fast_growth_1_s: float = 3.0
    min_envelope_nm: float = 1_500.0
    dt_s: float = 1e-3

    def __post_init__(self) -> None:
        require_fields_positive(
            self,
            "mode_frequency_hz",
            "envelope_time_constant_s",
            "max_amplitude_nm",
            "window_s",
            "short_window_s",
            "fast_growth_1_s",
            "min_envelope_nm",
            "dt_s",
        )
        if not 0.05 <= self.bandwidth <= 0.6:
            raise ParameterError(f"FrontEndParameters.bandwidth must be in [0.05, 0.6], got {self.bandwidth!r}")
        if self.mode_frequency_hz * (1 + self.bandwidth) >= 0.5 / self.dt_s:
            raise ParameterError(f"band-pass around {self.mode_frequency_hz} Hz reaches the Nyquist frequency")


@dataclass
class FrontEndOutput:
    """One sample of the front end (Fig. 6.1 outputs)."""

    envelope_nm: float = 0.0
    tp_nm: float = 0.0  # T_p*
    sigma_cl_1_s: float = 0.0
    gradient_s_m: float = 0.0
    recommendation: Recommendation = Recommendation.NO_ACTION


class ReadhesionFrontEnd:
    """Advanced passive-readhesion front end (module docstring), streaming."""

    def __init__(self, params: FrontEndParameters, mapping: GradientMapping) -> None:
        self.params = p = params
        self.mapping = mapping
        f = p.mode_frequency_hz
        self._bp = _SOS(
            scipy.signal.butter(
                2, (f * (1 - p.bandwidth), f * (1 + p.bandwidth)), "bandpass", fs=1 / p.dt_s, output="sos"
            )
        )
        self._alpha = math.exp(-p.dt_s / p.envelope_time_constant_s)
        self._env = 0.0
        n = max(8, round(p.window_s / p.dt_s))
        ns = min(n, max(8, round(p.short_window_s / p.dt_s)))
        self._n, self._ns = n, ns
        self._buf = np.zeros(n)
        self._lin = np.zeros(n)  # the buffer in time order (reused, no allocation per step)
        self._head = 0
        self._count = 0
        t = np.arange(n) * p.dt_s
        self._t = t - t.mean()
        self._tt = float(self._t @ self._t)
        ts = np.arange(ns) * p.dt_s
        self._ts = ts - ts.mean()
        self._tts = float(self._ts @ self._ts)
        self.out = FrontEndOutput()

    def step(self, virtual_t67_nm: float) -> FrontEndOutput:
        """One sample of ``T~67``."""
        if not math.isfinite(virtual_t67_nm):
            raise ParameterError(f"virtual T67 must be finite, got {virtual_t67_nm!r}")
        p = self.params
        x = self._bp.step(virtual_t67_nm)
        self._env = self._alpha * self._env + (1 - self._alpha) * abs(x) * (math.pi / 2)
        env = self._env
        self._buf[self._head] = math.log(max(env, 1.0))
        self._head = (self._head + 1) % self._n
        self._count += 1
        o = self.out
        o.envelope_nm = env
        o.tp_nm = max(0.0, env - p.max_amplitude_nm)
        if self._count >= self._n and env >= p.min_envelope_nm:
            h = self._head
            y = self._lin
            y[: self._n - h] = self._buf[h:]
            y[self._n - h :] = self._buf[:h]
            fast = float(self._ts @ y[self._n - self._ns :]) / self._tts
            o.sigma_cl_1_s = fast if fast > p.fast_growth_1_s else float(self._t @ y) / self._tt
            o.gradient_s_m = self.mapping.gradient_s_m(o.sigma_cl_1_s)
        else:
            o.sigma_cl_1_s = 0.0
            o.gradient_s_m = 0.0
        o.recommendation = recommendation(o.tp_nm, o.gradient_s_m)
        return o


@dataclass(frozen=True)
class PassiveParameters:
    """State-of-the-art passive readhesion: band-pass on omega_1, torque reduction while it vibrates."""

    mode_frequency_hz: float
    threshold_rad_s: float = 0.5
    reduction_rate_nm_per_s: float = 40_000.0
    release_rate_nm_per_s: float = 5_000.0
    envelope_time_constant_s: float = 0.01
    dt_s: float = 1e-3

    def __post_init__(self) -> None:
        require_fields_positive(
            self,
            "mode_frequency_hz",
            "threshold_rad_s",
            "reduction_rate_nm_per_s",
            "release_rate_nm_per_s",
            "envelope_time_constant_s",
            "dt_s",
        )


class PassiveReadhesion:
    """Reduces the reference torque while the motor speed vibrates at the mode (Sec. 6.1.1)."""

    def __init__(self, params: PassiveParameters) -> None:
        self.params = p = params
        f = p.mode_frequency_hz
        self._bp = _SOS(scipy.signal.butter(2, (0.75 * f, 1.25 * f), "bandpass", fs=1 / p.dt_s, output="sos"))
        self._alpha = math.exp(-p.dt_s / p.envelope_time_constant_s)
        self.envelope_rad_s = 0.0
        self.reduction_nm = 0.0
        self.reduced_nms = 0.0  # integral of the reduction: the torque lost to passive readhesion

    def step(self, motor_speed_rad_s: float, torque_reference_nm: float) -> float:
        """Limit ``T*`` by the current reduction; returns the reduced reference."""
        p = self.params
        x = self._bp.step(motor_speed_rad_s)
        self.envelope_rad_s = self._alpha * self.envelope_rad_s + (1 - self._alpha) * abs(x) * (math.pi / 2)
        if self.envelope_rad_s > p.threshold_rad_s:
            self.reduction_nm += p.reduction_rate_nm_per_s * p.dt_s
        else:
            self.reduction_nm = max(0.0, self.reduction_nm - p.release_rate_nm_per_s * p.dt_s)
        self.reduction_nm = min(self.reduction_nm, abs(torque_reference_nm))
        out = torque_reference_nm - math.copysign(self.reduction_nm, torque_reference_nm)
        self.reduced_nms += abs(torque_reference_nm - out) * p.dt_s
        return out
