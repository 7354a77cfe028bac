"""Actuator, speed sensor, train and adhesion-profile parameters (frozen, validated).

Seed references: actuator Eq. 2.2 (second-order lag plus dead time, design
form Eq. 6.1), train Eq. 2.12-2.16, wheel-rail coupling Eq. 2.17-2.18.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

from traction_contract.errors import ParameterError
from traction_plant.adhesion import AdhesionCondition, AdhesionCurve
from traction_runtime.validation import require_positive

G_M_S2 = 9.81


def _check(cls: str, name: str, value: float, lo: float, hi: float, lo_open: bool = False) -> None:
    ok = math.isfinite(value) and (value > lo if lo_open else value >= lo) and value <= hi
    if not ok:
        bound = f"({lo}, {hi}]" if lo_open else f"[{lo}, {hi}]"
        raise ParameterError(f"{cls}.{name} must be in {bound}, got {value!r}")


@dataclass(frozen=True)
class ActuatorParameters:
    """Torque control of converter and machine (Eq. 2.2).

    ``G_a(s) = e^{-t_d s} / (T^2 s^2 + 2 d T s + 1)`` with ``T = 1 / (2 pi f_bw)``.

    Parameters
    ----------
    bandwidth_hz
        ``f_bw`` of the lag (about 200 Hz in the seed), Hz.
    damping
        ``d`` of the lag, 1.
    dead_time_s
        ``t_d`` of the inverter's discrete switching, s.
    torque_limit_nm
        Limit of the reference torque at the motor shaft, N*m.
    """

    bandwidth_hz: float = 200.0
    damping: float = 0.7
    dead_time_s: float = 0.25e-3
    torque_limit_nm: float = 10_000.0

    def __post_init__(self) -> None:
        _check("ActuatorParameters", "bandwidth_hz", self.bandwidth_hz, 1.0, 5000.0)
        _check("ActuatorParameters", "damping", self.damping, 0.1, 5.0)
        _check("ActuatorParameters", "dead_time_s", self.dead_time_s, 0.0, 0.05)
        _check("ActuatorParameters", "torque_limit_nm", self.torque_limit_nm, 0.0, 1e6, lo_open=True)

    @property
    def time_constant_s(self) -> float:
        """``T`` of Eq. 2.2, s."""
        return 1.0 / (2.0 * math.pi * self.bandwidth_hz)


@dataclass(frozen=True)
class SensorParameters:
    """Incremental encoder on the motor shaft and the drive's torque estimate.

    The measured speed is the difference of two quantised angles over one
    control period plus seeded white noise, the limit the seed names for
    active damping (Sec. 6.6).

    Parameters
    ----------
    encoder_counts_per_rev
        Counts per revolution after quadrature (0: ideal, no quantisation).
    speed_noise_std_rad_s
        Standard deviation of the additive speed noise, rad/s.
    torque_noise_std_nm
        Standard deviation of the noise on the estimated torque T~e, N*m.
    """

    encoder_counts_per_rev: int = 8192
    speed_noise_std_rad_s: float = 0.02
    torque_noise_std_nm: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.encoder_counts_per_rev, int) or not 0 <= self.encoder_counts_per_rev <= 10**7:
            raise ParameterError(
                f"SensorParameters.encoder_counts_per_rev must be an int in [0, 1e7], "
                f"got {self.encoder_counts_per_rev!r}"
            )
        _check("SensorParameters", "speed_noise_std_rad_s", self.speed_noise_std_rad_s, 0.0, 100.0)
        _check("SensorParameters", "torque_noise_std_nm", self.torque_noise_std_nm, 0.0, 1e5)

    @property
    def angle_quantum_rad(self) -> float:
        """One encoder count, rad (0 for an ideal sensor)."""
        return 0.0 if self.encoder_counts_per_rev == 0 else 2 * math.pi / self.encoder_counts_per_rev


@dataclass(frozen=True)
class TrainParameters:
    """Lumped train (Eq. 2.14-2.16): wheel loads from the locomotive, inertia of the whole train.

    Parameters
    ----------
    locomotive_mass_kg
        ``m_l``, sets the wheel load ``N = m_l g / (2 n_a)``, kg (class 1016: about 86 t).
    train_mass_kg
        ``m_t``, whole train including the locomotive, kg.
    n_axles
        ``n_a``, driven axles; all transmit the same force (Eq. 2.16).
    resistance_n, resistance_n_per_m_s, resistance_n_per_m2_s2
        Davis coefficients of ``F_res = a + b v + c v^2``, N, N*s/m, N*s^2/m^2.
    """

    locomotive_mass_kg: float = 86_000.0
    train_mass_kg: float = 1_500_000.0
    n_axles: int = 4
    resistance_n: float = 15_000.0
    resistance_n_per_m_s: float = 300.0
    resistance_n_per_m2_s2: float = 12.0

    def __post_init__(self) -> None:
        _check("TrainParameters", "locomotive_mass_kg", self.locomotive_mass_kg, 1e3, 1e6)
        _check("TrainParameters", "train_mass_kg", self.train_mass_kg, self.locomotive_mass_kg, 1e8)
        if not isinstance(self.n_axles, int) or not 1 <= self.n_axles <= 12:
            raise ParameterError(f"TrainParameters.n_axles must be an int in [1, 12], got {self.n_axles!r}")
        for name in ("resistance_n", "resistance_n_per_m_s", "resistance_n_per_m2_s2"):
            _check("TrainParameters", name, getattr(self, name), 0.0, 1e7)

    @property
    def wheel_load_n(self) -> float:
        """Normal force on one wheel ``m_l g / (2 n_a)`` (Eq. 2.14-2.15), N."""
        return self.locomotive_mass_kg * G_M_S2 / (2 * self.n_axles)

    def resistance(self, speed_m_s: float) -> float:
        """Resistive force ``F_res(v)``, N; zero at standstill, opposing motion."""
        v = abs(speed_m_s)
        f = self.resistance_n + self.resistance_n_per_m_s * v + self.resistance_n_per_m2_s2 * v * v
        return math.copysign(f, speed_m_s) if v > 1e-3 else 0.0


class SegmentTrigger(Enum):
    """What starts an adhesion segment."""

    TIME = "time"
    DISTANCE = "distance"


@dataclass(frozen=True)
class AdhesionSegment:
    """From ``start`` (s or m) on, the two wheels see these curves (Fig. 3.6: I then III)."""

    start: float
    direct: AdhesionCurve
    indirect: AdhesionCurve
    condition: AdhesionCondition = AdhesionCondition.CUSTOM

    def __post_init__(self) -> None:
        require_positive("AdhesionSegment.start", self.start, allow_zero=True)


@dataclass(frozen=True)
class AdhesionProfile:
    """Adhesion along a run: segments by time or distance, plus seeded fluctuation.

    Parameters
    ----------
    segments
        Sorted by ``start``; the first must start at 0.
    trigger
        Whether ``start`` is simulation time (s) or train distance (m).
    fluctuation_std
        Relative standard deviation of the multiplicative noise on the adhesion
        force (an Ornstein-Uhlenbeck process per wheel), 1.
    fluctuation_time_constant_s
        Correlation time of that noise, s.
    """

    segments: tuple[AdhesionSegment, ...] = field(
        default_factory=lambda: (AdhesionProfile.constant(AdhesionCondition.CURVE_III).segments[0],)
    )
    trigger: SegmentTrigger = SegmentTrigger.TIME
    fluctuation_std: float = 0.0
    fluctuation_time_constant_s: float = 0.05

    def __post_init__(self) -> None:
        if not self.segments:
            raise ParameterError("AdhesionProfile.segments must not be empty")
        if self.segments[0].start != 0:
            raise ParameterError(f"AdhesionProfile.segments[0].start must be 0, got {self.segments[0].start!r}")
        starts = [s.start for s in self.segments]
        if starts != sorted(starts):
            raise ParameterError(f"AdhesionProfile.segments must be sorted by start, got {starts}")
        _check("AdhesionProfile", "fluctuation_std", self.fluctuation_std, 0.0, 0.5)
        _check(
            "AdhesionProfile",
            "fluctuation_time_constant_s",
            self.fluctuation_time_constant_s,
            1e-4,
            100.0,
        )

    @staticmethod
    def constant(condition: AdhesionCondition) -> AdhesionProfile:
        """Both wheels on one named curve for the whole run."""
        curve = AdhesionCurve.for_condition(condition)
        return AdhesionProfile(segments=(AdhesionSegment(0.0, curve, curve, condition),))

    @staticmethod
    def sequence(
        conditions: list[tuple[float, AdhesionCondition]],
        trigger: SegmentTrigger = SegmentTrigger.TIME,
        fluctuation_std: float = 0.0,
    ) -> AdhesionProfile:
        """Named curves switching at the given starts (e.g. Fig. 3.6: ``[(0, I), (3, III)]``)."""
        segs = []
        for start, cond in conditions:
            curve = AdhesionCurve.for_condition(cond)
            segs.append(AdhesionSegment(float(start), curve, curve, cond))
        return AdhesionProfile(tuple(segs), trigger, fluctuation_std)

    def segment_index(self, time_s: float, distance_m: float) -> int:
        """Index of the segment active at this time / distance."""
        x = time_s if self.trigger is SegmentTrigger.TIME else distance_m
        idx = 0
        for i, seg in enumerate(self.segments):
            if seg.start <= x:
                idx = i
        return idx


def torque_slip_slope_nms_per_rad(torque_nm: float, slip_frequency_hz: float, pole_pairs: int) -> float:
    """``k_s = T p / (2 pi f_slip)``: the slope ``-dT/domega_m`` of an induction machine's linear torque-slip
    range at one stator frequency, at the motor shaft, N*m*s/rad, from the torque ``T`` it gives at the slip
    frequency ``f_slip`` (the mechanical slip speed is ``2 pi f_slip / p``)."""
    return torque_nm * pole_pairs / (2.0 * math.pi * slip_frequency_hz)
