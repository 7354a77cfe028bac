"""Wheel-rail adhesion: longitudinal slip only (seed Sec. 2.1.2, Eq. 2.12-2.19; Fig. 3.2).

The seed's Eq. 2.19 (a road-vehicle model adapted to the rail) did not survive
text extraction. This module uses a smooth two-exponential characteristic
with the properties the seed names and that Polach's (2005) rail model shares:

.. math:: \\mu(\\Delta v) = \\mu_r (1 - e^{-B \\Delta v})
                           - \\mu_f (1 - e^{-\\Delta v / \\lambda}),
          \\qquad \\Delta v \\ge 0,

extended as an odd function to negative slip (braking). It has

* ``mu(0) = 0`` and the initial gradient ``B mu_r - mu_f / lambda`` (creep);
* a maximum near ``Delta v = ln(B mu_r lambda / mu_f) / (B - 1/lambda)``;
* a falling branch whose gradient ``-(mu_f / lambda) e^{-Delta v / lambda}``
  varies by ``e^{0.3/lambda}`` over 0.3 m/s of slip (about +-9 % for
  ``lambda`` = 1.6 m/s over 0.6-0.9 m/s, as Fig. 3.5 needs);
* a level-off at ``mu_r - mu_f`` at high slip.

:meth:`AdhesionCurve.from_falling_gradient` places a curve's falling branch at
a given gradient at a reference slip: curves (I), (II), (III) of Fig. 3.2 are
-0.06, -0.09 and -0.12 s/m at 0.75 m/s. Only ``mu_f`` changes between them,
like the seed's single parameter ``r`` (Sec. 2.1.2, Fig. 2.15).

The wheel-rail damping of Eq. 3.2 is not a model parameter: it is
``d_ad = d z / d omega = r_w^2 N dmu/d(Delta v)`` with the wheel load ``N``,
which the simulation produces by evaluating ``mu`` (checked in the tests).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from traction_contract.errors import ParameterError
from traction_runtime.validation import require_fields_positive

FloatArray = NDArray[np.float64]


class AdhesionCondition(Enum):
    """Named wheel-rail conditions (values match ``DriveTrainState.ADHESION_*``)."""

    DRY = 0
    CURVE_I = 1
    CURVE_II = 2
    CURVE_III = 3
    CUSTOM = 255

    @classmethod
    def parse(cls, text: str) -> AdhesionCondition:
        """``"I"``, ``"curve_iii"``, ``"dry"`` ... to a member; unknown names raise."""
        key = str(text).strip().upper().replace(" ", "_")
        aliases = {"I": "CURVE_I", "II": "CURVE_II", "III": "CURVE_III"}
        key = aliases.get(key, key)
        try:
            return cls[key]
        except KeyError:
            names = ", ".join(m.name.lower() for m in cls if m is not cls.CUSTOM)
            raise ParameterError(f"unknown adhesion condition {text!r}; use one of {names}, I, II, III") from None


#: Falling-branch gradients of Fig. 3.2 at the reference slip, s/m.
SEED_GRADIENTS_S_M = {
    AdhesionCondition.CURVE_I: -0.06,
    AdhesionCondition.CURVE_II: -0.09,
    AdhesionCondition.CURVE_III: -0.12,
}
REFERENCE_SLIP_M_S = 0.75


@dataclass(frozen=True)
class AdhesionCurve:
    """One adhesion characteristic ``mu(Delta v)``.

    Parameters
    ----------
    mu_rise
        ``mu_r``, asymptote of the rising term, 1.
    rise_s_per_m
        ``B``, rate of the rising term, s/m.
    mu_fall
        ``mu_f``, depth of the falling term, 1 (0: no falling branch).
    fall_scale_m_s
        ``lambda``, slip scale of the falling term, m/s.
    """

    mu_rise: float = 0.32
    rise_s_per_m: float = 25.0
    mu_fall: float = 0.2
    fall_scale_m_s: float = 1.6

    def __post_init__(self) -> None:
        require_fields_positive(self, "mu_rise", "rise_s_per_m", "fall_scale_m_s")
        if not (math.isfinite(self.mu_fall) and 0 <= self.mu_fall < self.mu_rise):
            raise ParameterError(f"AdhesionCurve.mu_fall must be in [0, mu_rise={self.mu_rise}), got {self.mu_fall!r}")

    @classmethod
    def from_falling_gradient(
        cls,
        gradient_s_m: float,
        at_slip_m_s: float = REFERENCE_SLIP_M_S,
        mu_rise: float = 0.32,
        rise_s_per_m: float = 25.0,
        fall_scale_m_s: float = 1.6,
    ) -> AdhesionCurve:
        """Curve whose gradient at ``at_slip_m_s`` is ``gradient_s_m`` (< 0 on the falling branch).

        From ``gradient(x) = mu_r B e^{-B x} - (mu_f / lambda) e^{-x / lambda} = g``:
        ``mu_f = (mu_r B e^{-B x} - g) lambda e^{x / lambda}`` (the rising term's
        residual slope is included exactly). For gradients so steep that the curve
        would not level off at a positive value, ``lambda`` is shortened until
        ``mu_f <= 0.98 mu_r``; the gradient at ``at_slip_m_s`` is still exact.
        """
        if not (math.isfinite(gradient_s_m) and -0.5 < gradient_s_m < 0):
            raise ParameterError(f"falling-branch gradient must be in (-0.5, 0) s/m, got {gradient_s_m!r}")
        rise_slope = mu_rise * rise_s_per_m * math.exp(-rise_s_per_m * at_slip_m_s)
        lam = fall_scale_m_s
        mu_fall = (rise_slope - gradient_s_m) * lam * math.exp(at_slip_m_s / lam)
        # very steep branches (beyond about -0.125 s/m): shorten lambda (towards the
        # minimum of mu_f at lambda = at_slip) until the curve still levels off at a
        # positive value, mu_f <= 0.98 mu_r
        while mu_fall > 0.98 * mu_rise and lam > at_slip_m_s:
            lam = max(at_slip_m_s, lam * 0.97)
            mu_fall = (rise_slope - gradient_s_m) * lam * math.exp(at_slip_m_s / lam)
        if mu_fall >= mu_rise:
            raise ParameterError(f"falling-branch gradient {gradient_s_m!r} s/m is too steep for mu_rise = {mu_rise}")
        return cls(mu_rise, rise_s_per_m, mu_fall, lam)

    @classmethod
    def for_condition(cls, condition: AdhesionCondition) -> AdhesionCurve:
        """The curve of a named condition (DRY: high adhesion, gentle falling branch)."""
        if condition is AdhesionCondition.DRY:
            return cls(mu_rise=0.42, rise_s_per_m=30.0, mu_fall=0.05, fall_scale_m_s=3.0)
        if condition is AdhesionCondition.CUSTOM:
            raise ParameterError("a CUSTOM adhesion condition needs explicit curve parameters")
        return cls.from_falling_gradient(SEED_GRADIENTS_S_M[condition])

    def mu(self, slip_m_s: ArrayLike) -> FloatArray:
        """Adhesion coefficient ``mu`` at slip velocity ``Delta v`` (odd in ``Delta v``)."""
        dv = np.asarray(slip_m_s, dtype=float)
        a = np.abs(dv)
        m = self.mu_rise * -np.expm1(-self.rise_s_per_m * a) - self.mu_fall * -np.expm1(-a / self.fall_scale_m_s)
        return np.asarray(np.sign(dv) * m)

    def gradient(self, slip_m_s: ArrayLike) -> FloatArray:
        """``d mu / d Delta v``, s/m (even in ``Delta v``)."""
        a = np.abs(np.asarray(slip_m_s, dtype=float))
        return np.asarray(
            self.mu_rise * self.rise_s_per_m * np.exp(-self.rise_s_per_m * a)
            - self.mu_fall / self.fall_scale_m_s * np.exp(-a / self.fall_scale_m_s)
        )

    def peak(self) -> tuple[float, float]:
        """``(slip at the maximum, mu_max)``, from ``gradient = 0`` (Newton on the closed form)."""
        b, lam = self.rise_s_per_m, self.fall_scale_m_s
        if self.mu_fall == 0:
            return math.inf, self.mu_rise
        x = math.log(b * self.mu_rise * lam / self.mu_fall) / (b - 1.0 / lam)
        for _ in range(30):
            g = float(self.gradient(x))
            dg = -self.mu_rise * b * b * math.exp(-b * x) + self.mu_fall / lam**2 * math.exp(-x / lam)
            x -= g / dg
        return x, float(self.mu(x))

    def level_off(self) -> float:
        """``mu`` for very large slip: ``mu_r - mu_f``."""
        return self.mu_rise - self.mu_fall
