"""Virtual filters (seed Sec. 6.5, Fig. 6.16-6.18) on the standard speed controller.

"Instead of a simple mechanical absorber, any filter function can be virtually
applied to the traction drive-train" (Sec. 6.5.1). The green filter (and the
resonant yellow one, see below) is a resonant speed feedback added to the
standard PI; the scheme's yellow pair is the virtual absorber:

    T* = PI(e) + kappa_g F_green(s) e + kappa_y F_yellow(s) e,      e = omega1* - omega1   (resonant yellow)
    T* = PI(e) + kappa_g F_green(s) e - kappa_y T_m / u                                    (absorber yellow)

    F(s) = K omega_b (cos(theta) s + sin(theta) omega_b) / (s^2 + 2 zeta omega_b s + omega_b^2)
           * s / (s + omega_w)

The washout ``s / (s + omega_w)`` (``WASHOUT_RAD_S``, 10 rad/s) gives the filter
zero gain at DC. Without it ``F(0) = K sin(theta)`` is a proportional speed gain
of its own (yellow filter of the curved-tooth drive: -468 N*m*s/rad); added
after the PI's own saturation it capped ``T*`` at the torque limit minus
``468 e``: at start-up the drive stuck at 0.07 m/s slip, below the adhesion
maximum, and never reached the falling branch it was tuned for (measured: T*
7.8 kN*m, speed error 4.7 rad/s for good). At the 65-70 Hz modes the washout
leads by about 1.4 degrees.

At its centre ``omega_b`` the filter acts like a damper of (very nearly) ``K / (2 zeta)``
N*m*s/rad on the motor, with a phase of ``-theta`` that compensates the loop's
delays there (actuator lag and dead time, the hold, the period-average encoder:
about 30 degrees at the 68 Hz wheelset mode); away from it it fades (strictly
proper: the encoder's high-frequency noise is not passed on). The filters are
tuned against the linearised *full* plant (:func:`traction_controller.design.virtual_filters.tune_filter`,
``tools/tune_virtual_filters.py``, ``data/virtual_filters/<drive>.yaml``):

* **yellow** (indirect-driven wheel; virtual absorber / active readhesion):
  in the scheme, the virtual absorber on the observer's indirect-driven wheel
  (:class:`~traction_controller.observer_absorber.ObserverAbsorberController`,
  ``absorber=`` of :class:`VirtualFilterController`), the filter pair
  "designed in analogy to Chapter 6.4.2" that Sec. 6.5.2 asks for. Without
  it, a resonant filter centred on the wheelset-torsion mode, tuned for the
  most negative damping limit within the encoder-noise budget
  (``virtual_filters_resonant`` of ``traction damping-limit``): it damps small
  events as well as the absorber or better, but a large event with the
  plant's encoder saturates ``T*`` and it loses 0.04-0.05 s/m there (the
  absorber 0.004-0.006), so the scheme uses the absorber. (The exact Eq. 6.31
  absorber of :mod:`traction_controller.virtual_absorber` cannot serve: its
  motor-clamped modes stay untouched on our drives.)
* **green** (direct-driven wheel; virtual protection): centred on the
  hollow-shaft / rubber mode, chosen for the largest decay rate of that mode
  at ``dmu/dDv = 0`` within a smaller noise budget, without giving up the
  standard damping limit.
* **red** (motor; virtual passive readhesion): the passive readhesion's T_r
  reduction (:mod:`traction_controller.passive`).

The looping state machine (Fig. 6.17, :class:`traction_controller.core.TractionControllerCore`)
applies them mutually exclusively: GO - green, PROCEED WITH CAUTION - yellow,
STOP - red on top of yellow (dropping the active filter while the event is at
its largest would only let it grow; the red filter takes torque off as the
coupling of Fig. 6.9 does). Transitions blend over ``blend_s`` (0 = switching).
"""

from __future__ import annotations

import enum
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.optimize
import scipy.signal
import yaml
from numpy.typing import NDArray

from traction_contract.errors import ParameterError
from traction_controller.linear_analysis import (
    DiscreteController,
)
from traction_controller.observer_absorber import ObserverAbsorberController
from traction_controller.speed import PIParameters, PISpeedController
from traction_controller.tuning import read_design_file
from traction_runtime.validation import require_positive

FloatArray = NDArray[np.float64]
#: Corner of the washout that makes every filter zero at DC (rad/s, module docstring).
WASHOUT_RAD_S = 10.0
FILTER_DIR = Path(__file__).resolve().parent / "data" / "virtual_filters"
#: Decay margin (1/s) the yellow filter keeps down to its damping limit
#: (:func:`~traction_controller.design.virtual_filters.design_virtual_filters`).
YELLOW_MARGIN_1_S = 2.0


class FilterRole(enum.Enum):
    """Where the filter is virtually mounted (Fig. 6.16)."""

    GREEN = "green"  # direct-driven wheel, mode 2: virtual protection
    YELLOW = "yellow"  # indirect-driven wheel, wheelset mode: virtual absorber / active readhesion
    RED = "red"  # motor: virtual passive readhesion


@dataclass(frozen=True)
class ResonantFilter:
    """``F(s)`` of the module docstring, motor side (torque per motor-speed error)."""

    gain_nms_per_rad: float
    phase_rad: float
    frequency_rad_s: float
    damping_ratio: float

    def __post_init__(self) -> None:
        require_positive("ResonantFilter.gain_nms_per_rad", self.gain_nms_per_rad, allow_zero=True)
        if not (math.isfinite(self.phase_rad) and -math.pi <= self.phase_rad <= math.pi):
            raise ParameterError(f"ResonantFilter.phase_rad must be in [-pi, pi], got {self.phase_rad!r}")
        if not (math.isfinite(self.frequency_rad_s) and 1.0 <= self.frequency_rad_s <= 2000.0):
            raise ParameterError(
                f"ResonantFilter.frequency_rad_s must be in [1, 2000] rad/s, got {self.frequency_rad_s!r}"
            )
        if not (math.isfinite(self.damping_ratio) and 0.005 <= self.damping_ratio <= 2.0):
            raise ParameterError(f"ResonantFilter.damping_ratio must be in [0.005, 2], got {self.damping_ratio!r}")

    def transfer_function(self) -> tuple[FloatArray, FloatArray]:
        """Numerator and denominator, descending powers of ``s`` (resonant part times the washout)."""
        k, th, w, z = self.gain_nms_per_rad, self.phase_rad, self.frequency_rad_s, self.damping_ratio
        num = np.array([k * w * math.cos(th), k * w * w * math.sin(th), 0.0])
        den = np.convolve([1.0, 2 * z * w, w * w], [1.0, WASHOUT_RAD_S])
        return num, den

    def response(self, s: complex) -> complex:
        """``F(s)``."""
        num, den = self.transfer_function()
        return complex(np.polyval(num, s) / np.polyval(den, s))

    @property
    def resonance_damping_nms_per_rad(self) -> float:
        """``K / (2 zeta)``: the virtual damper at the centre, ``|F(j omega_b)|`` of the resonant part.

        The washout scales it by ``omega_b / sqrt(omega_b^2 + omega_w^2)`` (0.9997 at 420 rad/s).
        """
        return self.gain_nms_per_rad / (2.0 * self.damping_ratio)

    def discrete(self, dt_s: float) -> tuple[FloatArray, FloatArray, FloatArray, float]:
        """Tustin state space ``(A, b, c, d)`` at ``dt_s``."""
        num, den = self.transfer_function()
        a, b, c, d = scipy.signal.tf2ss(num, den)
        ad, bd, cd, dd, _ = scipy.signal.cont2discrete((a, b, c, d), dt_s, method="bilinear")
        return ad, bd[:, 0], cd[0], float(dd[0, 0])


@dataclass(frozen=True)
class VirtualFilterTuning:
    """The design stage of one drive-train series (``data/virtual_filters/<name>.yaml``)."""

    drivetrain: str
    yellow: ResonantFilter
    green: ResonantFilter
    blend_s: float = 0.05
    linear_limit_s_per_m: float = 0.0
    noise_torque_rms_nm: float = 0.0
    noise_limit_nm: float = 450.0
    green_decay_1_s: float = 0.0
    standard_green_decay_1_s: float = 0.0
    margin_1_s: float = 0.0
    margin_limit_s_per_m: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.blend_s) and 0 <= self.blend_s <= 2.0):
            raise ParameterError(f"VirtualFilterTuning.blend_s must be in [0, 2] s, got {self.blend_s!r}")
        require_positive("VirtualFilterTuning.margin_1_s", self.margin_1_s, allow_zero=True)

    def to_yaml(self) -> str:
        """YAML text (``schema_version: 1``)."""
        data: dict[str, Any] = {"schema_version": 1, **asdict(self)}
        return yaml.safe_dump(data, sort_keys=False)


def load_virtual_filters(name_or_path: str | Path) -> VirtualFilterTuning:
    """Read a tuning by drive-train name or path; names the field and the reason when it is malformed."""
    path, data = read_design_file(name_or_path, FILTER_DIR, "virtual-filter tuning")
    try:
        yellow = ResonantFilter(**data.pop("yellow"))
        green = ResonantFilter(**data.pop("green"))
        return VirtualFilterTuning(yellow=yellow, green=green, **data)
    except (TypeError, KeyError) as exc:
        raise ParameterError(f"{path}: {exc}") from exc
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from exc


class VirtualFilterController:
    """Standard PI plus the green and yellow filters with blending weights (Fig. 6.17-6.18).

    ``absorber``: the yellow filter pair is the virtual absorber on the observer's indirect-driven wheel
    (:class:`~traction_controller.observer_absorber.ObserverAbsorberController`, Sec. 6.4.2, what Sec. 6.5.2
    asks of every filter pair); without it, the resonant yellow filter of ``tuning``. The absorber's own PI is
    not used: the filters share this controller's PI.
    """

    def __init__(
        self,
        tuning: VirtualFilterTuning,
        pi: PIParameters | None = None,
        absorber: ObserverAbsorberController | None = None,
        green: float = 1.0,
        yellow: float = 0.0,
    ) -> None:
        self.tuning = tuning
        self.pi_params = PIParameters() if pi is None else pi
        self.pi = PISpeedController(self.pi_params)
        self.absorber = absorber
        dt = self.pi_params.dt_s
        # with an absorber the yellow channel is the absorber, not the tuning's resonant filter
        self._filters = [tuning.green.discrete(dt)] + ([tuning.yellow.discrete(dt)] if absorber is None else [])
        self._x = [np.zeros(f[0].shape[0]) for f in self._filters]
        self._start = [float(green), float(yellow)]
        self.weights = list(self._start)  # green, yellow: the weights it starts with (the core's: green)
        self.targets = list(self._start)
        self._rate = 1.0 if tuning.blend_s == 0 else dt / tuning.blend_s

    def reset(self) -> None:
        """PI, filter states and the absorber at rest; the weights at those it was built with."""
        self.pi.reset()
        self._x = [np.zeros_like(x) for x in self._x]
        self.weights, self.targets = list(self._start), list(self._start)
        if self.absorber is not None:
            self.absorber.reset()

    def apply(self, green: float, yellow: float) -> None:
        """Target weights; reached by blending over ``blend_s`` (at once when it is 0)."""
        self.targets = [float(green), float(yellow)]

    def step(self, omega1_ref_rad_s: float, motor_speed_rad_s: float, electromagnetic_torque_nm: float) -> float:
        """Motor-side ``T*``, limited."""
        e = omega1_ref_rad_s - motor_speed_rad_s
        extra = 0.0
        for i, (a, b, c, d) in enumerate(self._filters):
            w, tgt = self.weights[i], self.targets[i]
            self.weights[i] = w = w + max(-self._rate, min(self._rate, tgt - w))
            y = float(c @ self._x[i]) + d * e
            self._x[i] = a @ self._x[i] + b * e  # every filter runs, so a blend starts from a live state
            extra += w * y
        if self.absorber is not None:  # the yellow channel: observer + absorber, always running
            w, tgt = self.weights[1], self.targets[1]
            self.weights[1] = w = w + max(-self._rate, min(self._rate, tgt - w))
            extra -= w * self.absorber.feedback_nm(motor_speed_rad_s, electromagnetic_torque_nm)
        lim = self.pi_params.torque_limit_nm
        # the PI's own windup prevention only: feeding the limited sum back into it (joint prevention)
        # was tried and lowers the nonlinear limit (branched -0.140 -> -0.100 s/m)
        return max(-lim, min(lim, self.pi.step(e) + extra))

    def linear(self, green: float = 0.0, yellow: float = 1.0) -> DiscreteController:
        """Linear controller at fixed weights (zero reference, ``y = [omega_meas, T~e]``)."""
        p = self.pi_params
        pic = p.linear()
        blocks: list[tuple[FloatArray, FloatArray, FloatArray, FloatArray]] = [(pic.a, pic.b, pic.c, pic.d)]
        for wt, (a, b, c, d) in zip((green, yellow), self._filters, strict=False):
            bb = np.zeros((a.shape[0], 2))
            bb[:, 0] = -b  # e = -omega_meas
            blocks.append((a, bb, wt * c, np.array([-wt * d, 0.0])))
        if self.absorber is not None:
            fb = self.absorber.feedback_linear()
            blocks.append((fb.a, fb.b, yellow * fb.c, yellow * fb.d))
        n = sum(bl[0].shape[0] for bl in blocks)
        am = np.zeros((n, n))
        bm = np.zeros((n, 2))
        cm = np.zeros(n)
        dm = np.zeros(2)
        k = 0
        for blk_a, blk_b, blk_c, blk_d in blocks:
            m = blk_a.shape[0]
            am[k : k + m, k : k + m] = blk_a
            bm[k : k + m] = blk_b
            cm[k : k + m] = blk_c
            dm += blk_d
            k += m
        return DiscreteController(am, bm, cm, dm)
