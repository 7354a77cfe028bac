"""Standard PI speed controller with anti-windup and the slip reference (Eq. 2.1, Fig. 2.10, 6.6).

PI controller (Eq. 2.1): ``G_c(s) = K_p (1 + 1/(T_N s))``, acting on the speed
error ``omega_1* - omega_1`` and commanding the reference torque ``T*``, which the
converter limits to ``+-T_max``. Two windup-prevention schemes (Fig. 6.6, Tab. 6.2):

* **classic** (Fig. 6.6a): the integral part stops integrating while the command
  is saturated (and the error would drive it further into saturation);
* **modified** (Fig. 6.6b): the controller is ``(k_P s + k_I) / (s + delta_1)``
  with a first-order element ``delta_1 / (s + delta_1)`` fed back from the
  *saturated* output and added before the saturation. Linear: ``v = C' e +
  delta_1/(s+delta_1) v`` gives ``v (s/(s+delta_1)) = (k_P s + k_I)/(s+delta_1) e``,
  i.e. exactly the PI; saturated, the only pole left is the stable ``-delta_1``, so
  nothing winds up. Both first-order parts are discretised exactly (ZOH).

``k_P = K_p`` and ``k_I = K_p / T_N``. The slip reference turns a demanded slip
``dv*`` into ``omega_1* = (v_t + dv*) / r_w * u`` with the ground speed ``v_t``,
the wheel radius ``r_w`` and the gear ratio ``u`` (the superimposed adhesion
controller of Fig. 2.10).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np

from traction_contract.errors import ParameterError
from traction_controller.linear_analysis import DiscreteController, pi_controller


class AntiWindup(Enum):
    """Windup prevention of the speed controller (Fig. 6.6)."""

    NONE = "none"
    CLASSIC = "classic"
    MODIFIED = "modified"


def require_finite_inputs(omega1_ref_rad_s: float, motor_speed_rad_s: float, electromagnetic_torque_nm: float) -> None:
    """Raise :class:`ParameterError` naming the first non-finite input of a controller step."""
    for label, v in (
        ("omega1_ref_rad_s", omega1_ref_rad_s),
        ("motor_speed_rad_s", motor_speed_rad_s),
        ("electromagnetic_torque_nm", electromagnetic_torque_nm),
    ):
        if not math.isfinite(v):
            raise ParameterError(f"{label} must be finite, got {v!r}")


@dataclass(frozen=True)
class PIParameters:
    """Standard speed controller.

    Parameters
    ----------
    kp_nms_per_rad
        Proportional gain ``K_p``, N*m*s/rad (torque per motor-speed error).
    tn_s
        Reset time ``T_N``, s.
    torque_limit_nm
        Reference-torque limit ``T_max``, N*m.
    anti_windup
        Scheme of Fig. 6.6.
    delta1_1_s
        Pole ``delta_1`` of the modified scheme, 1/s.
    dt_s
        Control period, s.

    Notes
    -----
    Tuning (the way a manufacturer would): the rigid-body loop ``J_total s
    omega = T`` with ``J_total`` referred to the motor (51.3 kg*m^2 for the
    branched drive, 39.8 for the curved-tooth one: ``sum J_i (omega_i /
    omega_1)^2`` over the rigid mode) and the falling adhesion branch's negative
    damping (about -520 N*m*s/rad at -0.12 s/m referred to the motor) must be
    stable, so ``K_p`` > 520; ``K_p`` = 2000 N*m*s/rad puts the branched drive's
    rigid-body pole at ``-(K_p + d_ad) / J`` = -29 to -39 1/s, well below the
    65 Hz mode and the 200 Hz actuator; ``T_N`` = 50 ms places the PI zero at
    20 rad/s. The PI damps the 2nd (wheelset) mode hardly at all: the branched
    drive's stability limit stays at -0.052 s/m (``traction damping-limit
    --drivetrain branched --scheme standard``; the seed's standard-PI value is
    -0.035 s/m, Tab. 6.5, and -0.04 for the highly stiff drive, Tab. 8.1).
    """

    kp_nms_per_rad: float = 2000.0
    tn_s: float = 0.05
    torque_limit_nm: float = 10_000.0
    anti_windup: AntiWindup = AntiWindup.MODIFIED
    delta1_1_s: float = 20.0
    dt_s: float = 1e-3

    def __post_init__(self) -> None:
        for name, lo, hi in (
            ("kp_nms_per_rad", 0.0, 1e6),
            ("tn_s", 1e-4, 100.0),
            ("torque_limit_nm", 1.0, 1e6),
            ("delta1_1_s", 1e-3, 1e4),
            ("dt_s", 1e-5, 0.1),
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and lo < v <= hi):
                raise ParameterError(f"PIParameters.{name} must be in ({lo}, {hi}], got {v!r}")
        if not isinstance(self.anti_windup, AntiWindup):
            raise ParameterError(f"PIParameters.anti_windup must be an AntiWindup, got {self.anti_windup!r}")

    @property
    def ki_nm_per_rad(self) -> float:
        """``k_I = K_p / T_N``, N*m/rad."""
        return self.kp_nms_per_rad / self.tn_s

    def linear(self) -> DiscreteController:
        """The PI in its linear range (Eq. 2.1, the modified windup form of Fig. 6.6b; zero reference).

        :func:`traction_controller.linear_analysis.pi_controller` at these gains and this period.
        """
        return pi_controller(self.kp_nms_per_rad, self.tn_s, self.delta1_1_s, self.dt_s)


class PISpeedController:
    """Discrete PI speed controller with saturation and windup prevention."""

    def __init__(self, params: PIParameters) -> None:
        self.params = p = params
        self._a = math.exp(-p.delta1_1_s * p.dt_s)
        #: the limit in force, N*m: ``torque_limit_nm``, or less under the driver's demand (:class:`TractionDemand`)
        self.limit_nm = p.torque_limit_nm
        self.reset()
        self.saturated = False

    def reset(self, integral_nm: float = 0.0) -> None:
        """Set the integral state so that the controller outputs ``integral_nm`` at zero error."""
        self.integral_nm = float(integral_nm)  # classic / none
        self._x1 = 0.0  # modified: C'(s) = k_P + (k_I - k_P delta1)/(s + delta1)
        self._x2 = float(integral_nm)  # modified: delta1/(s + delta1) of the saturated output
        self.saturated = False

    def step(self, error_rad_s: float) -> float:
        """One control period: speed error in, limited reference torque out."""
        p = self.params
        if not math.isfinite(error_rad_s):
            raise ParameterError(f"speed error must be finite, got {error_rad_s!r}")
        lim = self.limit_nm
        kp, ki = p.kp_nms_per_rad, p.ki_nm_per_rad
        if p.anti_windup is AntiWindup.MODIFIED:
            v = kp * error_rad_s + self._x1 + self._x2
            u = min(max(v, -lim), lim)
            a, d1 = self._a, p.delta1_1_s
            self._x1 = a * self._x1 + (1 - a) / d1 * (ki - kp * d1) * error_rad_s
            self._x2 = a * self._x2 + (1 - a) * u
        else:
            v = kp * error_rad_s + self.integral_nm
            u = min(max(v, -lim), lim)
            winding = v != u and (v > 0) == (error_rad_s > 0)
            if p.anti_windup is AntiWindup.NONE or not winding:
                self.integral_nm += ki * error_rad_s * p.dt_s
        self.saturated = u != v
        return u


class StandardController:
    """The standard speed controller (Eq. 2.1) as a :class:`traction_controller.schemes.Controller`.

    ``T* = PI(omega1* - omega1)``; the measured ``T~e`` is not used.
    """

    def __init__(self, params: PIParameters) -> None:
        self.pi = PISpeedController(params)

    def step(self, omega1_ref_rad_s: float, motor_speed_rad_s: float, electromagnetic_torque_nm: float) -> float:
        """Motor-side ``T*``, limited."""
        return self.pi.step(omega1_ref_rad_s - motor_speed_rad_s)

    def linear(self) -> DiscreteController:
        """:meth:`PIParameters.linear`."""
        return self.pi.params.linear()

    def reset(self) -> None:
        """Integrator at zero."""
        self.pi.reset()


def _check_schedule(
    prefix: str,
    name: str,
    times_s: tuple[float, ...],
    values: tuple[float, ...],
    bounds: tuple[float, float],
    unit: str,
) -> None:
    """A piecewise-linear schedule's breakpoints: equally long and non-empty, ascending finite times, values in
    ``bounds``; the ParameterError names ``<prefix>.times_s`` or ``<prefix>.<name>`` and the values."""
    if len(times_s) != len(values) or not times_s:
        raise ParameterError(
            f"{prefix}.times_s and {prefix}.{name} must be equally long and non-empty, got {times_s!r}, {values!r}"
        )
    if any(b < a for a, b in itertools.pairwise(times_s)) or not all(map(math.isfinite, times_s)):
        raise ParameterError(f"{prefix}.times_s must be finite and ascending, got {times_s!r}")
    lo, hi = bounds
    if any(not lo <= x <= hi for x in values):  # NaN fails too
        raise ParameterError(f"{prefix}.{name} must be finite and in [{lo:g}, {hi:g}]{unit}, got {values!r}")


@dataclass(frozen=True)
class SlipReference:
    """Demanded slip over time, piecewise linear through ``(time_s, slip_m_s)`` points."""

    times_s: tuple[float, ...] = (0.0, 0.4)
    slips_m_s: tuple[float, ...] = (0.0, 0.75)

    def __post_init__(self) -> None:
        _check_schedule("slip_reference", "slips_m_s", self.times_s, self.slips_m_s, (-5.0, 5.0), " m/s")

    @classmethod
    def from_points(cls, points: Sequence[Sequence[float]]) -> SlipReference:
        """From ``[[t0, s0], [t1, s1], ...]``."""
        try:
            times = tuple(float(p[0]) for p in points)
            slips = tuple(float(p[1]) for p in points)
        except (TypeError, IndexError, ValueError):
            raise ParameterError(f"slip reference points must be [time_s, slip_m_s] pairs, got {points!r}") from None
        return cls(times, slips)

    def slip(self, time_s: float) -> float:
        """``dv*`` at ``time_s`` (held beyond the last point)."""
        return float(np.interp(time_s, self.times_s, self.slips_m_s))

    def motor_speed_reference(
        self, time_s: float, ground_speed_m_s: float, wheel_radius_m: float, gear_ratio: float
    ) -> float:
        """``omega_1* = (v_t + dv*) / r_w * u``, rad/s."""
        return (ground_speed_m_s + self.slip(time_s)) / wheel_radius_m * gear_ratio


@dataclass(frozen=True)
class TractionDemand:
    """The driver's traction demand over time: the fraction of ``T_max`` the controller may command.

    The traction lever sets how much torque the driver asks for; the slip controller (Eq. 2.1) takes it back
    only when the slip reaches its reference. Here the lever scales the reference-torque limit,
    ``|T*| <= f(t) T_max`` with ``f`` piecewise linear through ``(time_s, fraction)`` points and held beyond
    the last one: below the adhesion limit the PI saturates at the demand (the windup prevention of Fig. 6.6
    holds it there), and beyond it the slip grows to its reference and the PI takes torque off. ``f = 1``
    throughout (the default) is the full limit.
    """

    times_s: tuple[float, ...] = (0.0,)
    fractions: tuple[float, ...] = (1.0,)

    def __post_init__(self) -> None:
        _check_schedule(
            "traction_demand", "fractions", self.times_s, self.fractions, (0.0, 1.0), " (of torque_limit_nm)"
        )

    @property
    def full(self) -> bool:
        """The whole limit at every time (no demand below ``T_max``)."""
        return all(x == 1.0 for x in self.fractions)

    def fraction(self, time_s: float) -> float:
        """``f(t)`` (held beyond the last point)."""
        return float(np.interp(time_s, self.times_s, self.fractions))
