"""Damping limit in the nonlinear simulation: the gradient at which a started slip-stick event stops growing.

The second of the two measurements of Tab. 6.5 / issue item 7 (the first is
:func:`traction_controller.linear_analysis.damping_limit`). A run holds the
indirect wheel's slip at ``slip_m_s`` on an adhesion curve whose falling
branch has exactly the gradient ``g`` there
(:meth:`traction_plant.adhesion.AdhesionCurve.from_falling_gradient`). Once
the start-up has settled, an event is *started* by a short burst at the
wheelset-torsion frequency added to ``T*``; the wheelset-shaft torque is
band-passed around that mode and the growth rate is the least-squares slope of
the log envelope over the 1.2 s after the burst, for as long as the event
stands clear of the noise-driven background (an event that grows saturates
in the nonlinear contact, one that decays dies down to the noise-driven
background). The limit is the gradient where the rate crosses zero (bisection).

A slope, not the ratio of two envelope samples: with a resonant feedback the
wheelset mode and the filter's own pole sit close together (curved-tooth
drive: 440 and 423 rad/s), the envelope beats with a period of about 0.4 s,
and a two-sample ratio reads the phase of the beat; it put the yellow virtual
filter's limit anywhere between -0.09 and -0.14 s/m.

The event is started only once the drive holds the operating point (the
50 ms means of the slip within 0.05 m/s of the demand for 0.3 s, by 8 s at the
latest; else the loop counts as unstable at that gradient). Without that check
two earlier figures were measured on the wrong part of the characteristic: the
branched drive's modal state design has a slow slip mode (8 rad/s, unstable
from -0.14 s/m, linearised) that the start-up over the adhesion maximum excites
for seconds, so at -0.14 s/m the event was kicked at 0.13 m/s slip, near the
maximum, and "decayed" (reported: "<= -0.145"); and the yellow virtual filter
never left 0.07 m/s slip (its DC gain, removed since by a washout:
:mod:`traction_controller.virtual_filters`).

Two regimes, both reported by ``traction damping-limit``:

* :func:`small_signal_damping_limit` (``nonlinear_limit_s_per_m``): an ideal
  encoder and a 500 N*m kick. The event stays inside the drive's torque
  headroom, so it measures the quantity the linearised loop (a) predicts, the
  gradient where the adhesion's negative damping cancels the active damping,
  with every other nonlinearity of the plant (adhesion characteristic, actuator
  lag and dead time, sampling) in the loop. This is the issue's two-way check.
* :func:`nonlinear_damping_limit` with its defaults
  (``nonlinear_limit_with_encoder_s_per_m``): the plant's encoder (quantisation
  and white noise, :class:`~traction_plant.components.SensorParameters`) and a
  4 kN*m kick, the large started event of the campaigns. Measured on the
  curved-tooth drive: the operating torque at 0.75 m/s slip is 5.8-7.8 kN*m of
  the 10 kN*m torque limit, the encoder alone holds a 2-8 kN*m background in
  the wheelset mode near the limit, and a large event then clips ``T*`` at the
  limit; a clipped damping torque damps less per unit amplitude, so a large
  event settles into a limit cycle (growth rate about +0.2 1/s) at gradients
  where a small one still decays (modal state at -0.14 s/m, ideal encoder:
  -1.1 1/s after a 2 kN*m kick, +1.0 1/s after a 4 kN*m kick, ``T*`` at
  10 kN*m). That is the practical limit with the real sensor and the real
  torque headroom: short of the small-signal one by 0.013-0.019 s/m for modal
  state control, 0.004-0.006 for the virtual absorber and 0.04-0.05 for the
  yellow virtual filter (both drives).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.signal

from traction_contract.errors import ParameterError
from traction_plant.adhesion import AdhesionCurve
from traction_plant.components import AdhesionProfile, AdhesionSegment, SensorParameters
from traction_plant.drivetrain import DriveTrainParameters
from traction_plant.simulation import PlantConfig

#: ``controller(omega1_ref_motor, measured_speed, measured_torque) -> T*``, built fresh per run.
#: The growth fit stops where the envelope falls below this multiple of the background before the kick ...
BACKGROUND_FACTOR = 2.0
#: ... provided at least this many samples (50 ms) stand above it; otherwise the whole window is fitted.
MIN_FIT_SAMPLES = 50
ControllerFactory = Callable[[], Callable[[float, float, float], float]]
#: The operating point is held when the 50 ms means of the slip stay this close to the demand for 0.3 s, m/s ...
SLIP_TOLERANCE_M_S = 0.05
#: ... which it must be by this time after the start (else the loop does not hold the slip: unstable), s.
SETTLE_MAX_S = 8.0
#: The small-signal measurement's encoder: no quantisation, no noise.
IDEAL_SENSOR = SensorParameters(encoder_counts_per_rev=0, speed_noise_std_rad_s=0.0)
#: The small-signal measurement's kick on ``T*``, N*m: well inside the 2-4 kN*m torque headroom at the limit.
SMALL_SIGNAL_KICK_NM = 500.0


def event_growth_rate_1_s(
    drivetrain: DriveTrainParameters,
    gradient_s_m: float,
    controller: ControllerFactory,
    slip_m_s: float = 0.75,
    sensor: SensorParameters | None = None,
    kick_at_s: float = 2.5,
    kick_nm: float = 4000.0,
    kick_cycles: int = 4,
    observe_s: float = 1.2,
    seed: int = 0,
    event_nm: float = 30_000.0,
    slip_tolerance_m_s: float = SLIP_TOLERANCE_M_S,
    settle_max_s: float = SETTLE_MAX_S,
) -> float:
    """Growth rate (1/s) of a started event's T67 amplitude at ``gradient_s_m``; > 0 means it grows.

    The slip demand ramps to ``slip_m_s`` in 0.3 s. The event is started,
    at ``kick_at_s`` or later, once the drive holds that operating point: the
    50 ms means of the indirect wheel's slip stay within
    ``slip_tolerance_m_s`` of it for 0.3 s (a design with a slow slip mode can
    take seconds to settle after the start-up crosses the adhesion maximum).
    It is started with a burst of ``kick_cycles`` periods of the
    wheelset-torsion frequency (amplitude ``kick_nm`` on ``T*``), so that it
    stands well above the noise-driven background. The rate is the
    least-squares slope of ``ln A`` (band envelope) over ``observe_s`` from just
    after the burst. ``inf`` when an event larger than ``event_nm`` runs already
    before the kick, or when the drive has not settled at the operating point by
    ``settle_max_s``: the loop is then unstable at this gradient in a slower mode
    than the event's, or the event would be measured on another part of the
    characteristic.
    """
    if not (math.isfinite(gradient_s_m) and gradient_s_m < 0):
        raise ParameterError(f"gradient_s_m must be a finite falling-branch gradient < 0, got {gradient_s_m!r}")
    curve = AdhesionCurve.from_falling_gradient(gradient_s_m, at_slip_m_s=slip_m_s)
    profile = AdhesionProfile(segments=(AdhesionSegment(0.0, curve, curve),))
    from traction_controller.design import SlipLoop, ramp

    cfg = PlantConfig(drivetrain, adhesion=profile, sensor=SensorParameters() if sensor is None else sensor, seed=seed)
    loop = SlipLoop(cfg, ramp(slip_m_s, 0.3))
    ctrl = controller()
    f3 = loop.wheelset_mode_hz
    dt = cfg.dt_s
    burst_s = kick_cycles / f3
    block = round(0.05 / dt)  # 50 ms means: the wheelset mode's slip oscillation averages out
    window = round(0.3 / dt)
    first_kick = round(kick_at_s / dt)
    tail = round((burst_s + observe_s + 0.3) / dt)
    capacity = round(max(settle_max_s, kick_at_s) / dt) + tail + 1
    t67 = np.empty(capacity)
    slip = np.empty(capacity)
    kick_k = -1
    k = 0
    while kick_k < 0 or k < kick_k + tail:
        if kick_k < 0 and k >= max(first_kick, window) and k % block == 0:
            means = slip[k - window : k].reshape(-1, block).mean(axis=1)
            if np.max(np.abs(means - slip_m_s)) <= slip_tolerance_m_s:
                kick_k = k
            elif k * dt >= settle_max_s:
                return math.inf
        t = k * dt
        burst = loop.burst_nm(t, kick_k * dt, kick_nm) if kick_k >= 0 and t < (kick_k * dt) + burst_s else 0.0
        o = loop.step(k, ctrl, burst)
        t67[k] = o.wheelset_shaft_torque_nm
        slip[k] = o.indirect_wheel_slip_m_s
        k += 1
    steps = k
    t67 = t67[:steps]
    kick_s = kick_k * dt
    b, a = scipy.signal.butter(2, (0.75 * f3, 1.25 * f3), btype="band", fs=1.0 / dt)
    env = np.abs(scipy.signal.hilbert(scipy.signal.filtfilt(b, a, t67)))
    time_s = np.arange(steps) * dt
    t_early = kick_s + burst_s + 0.05
    before = float(np.mean(env[(time_s >= kick_s - 0.3) & (time_s < kick_s)]))
    if before > event_nm:
        return math.inf  # a slip-stick event is already running before the kick
    # least-squares slope of ln(envelope) over the whole window: two close, lightly damped poles (the
    # wheelset mode and the filter's or observer's own) beat with a period of a few tenths of a second,
    # and a two-point ratio then reads the beat's phase instead of the decay
    # only while the event stands clear of the noise-driven background: a decayed event's envelope is the
    # background's, whose slope is zero, and would pull a fast decay towards "neither"
    t_w = time_s[(time_s >= t_early) & (time_s < t_early + observe_s)]
    e_w = env[(time_s >= t_early) & (time_s < t_early + observe_s)]
    below = np.flatnonzero(e_w < BACKGROUND_FACTOR * before)
    if below.size and below[0] >= MIN_FIT_SAMPLES:
        t_w, e_w = t_w[: below[0]], e_w[: below[0]]
    slope = np.polyfit(t_w - t_early, np.log(np.maximum(e_w, 1e-9)), 1)[0]
    return float(slope)


def mean_growth_rate_1_s(
    drivetrain: DriveTrainParameters, gradient_s_m: float, controller: ControllerFactory, seeds: int = 2, **kwargs: Any
) -> float:
    """:func:`event_growth_rate_1_s` averaged over ``seeds`` noise realisations (the encoder noise scatters it)."""
    return float(
        np.mean([event_growth_rate_1_s(drivetrain, gradient_s_m, controller, seed=s, **kwargs) for s in range(seeds)])
    )


def nonlinear_damping_limit(
    drivetrain: DriveTrainParameters,
    controller: ControllerFactory,
    low_s_m: float = -0.145,
    high_s_m: float = -0.01,
    tolerance_s_m: float = 0.0025,
    floor_s_m: float = -0.155,
    **kwargs: Any,
) -> float:
    """Gradient (s/m) where the mean event growth rate crosses zero, by bisection in ``[low, high]``.

    Raises when the event grows already at ``high``. When it still decays at ``low``, the bisection runs
    in ``[floor, low]`` instead (a design that damps beyond ``low``: the curved-tooth modal state tuning;
    -0.155 s/m is about the steepest branch ``AdhesionCurve.from_falling_gradient`` makes) and returns
    ``floor`` when it decays even there. The usual bracket stays ``[low, high]``, so that every limit
    found inside it keeps its bisection path.
    """
    if mean_growth_rate_1_s(drivetrain, high_s_m, controller, **kwargs) > 0:
        raise ParameterError(f"the event grows already at {high_s_m} s/m")
    lo, hi = low_s_m, high_s_m  # grows at lo, decays at hi
    if mean_growth_rate_1_s(drivetrain, low_s_m, controller, **kwargs) < 0:
        if mean_growth_rate_1_s(drivetrain, floor_s_m, controller, **kwargs) < 0:
            return floor_s_m
        lo, hi = floor_s_m, low_s_m
    while hi - lo > tolerance_s_m:
        mid = 0.5 * (lo + hi)
        if mean_growth_rate_1_s(drivetrain, mid, controller, **kwargs) > 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def small_signal_damping_limit(drivetrain: DriveTrainParameters, controller: ControllerFactory, **kwargs: Any) -> float:
    """:func:`nonlinear_damping_limit` of a small event (``SMALL_SIGNAL_KICK_NM``) with an ideal encoder.

    Noise-free runs are deterministic, so one run per gradient suffices. This is
    the nonlinear-plant counterpart of the linearised limit
    (:func:`traction_controller.linear_analysis.damping_limit`): see the module
    docstring for why a large event with the plant's encoder stops short of it.
    """
    kwargs.setdefault("sensor", IDEAL_SENSOR)
    kwargs.setdefault("kick_nm", SMALL_SIGNAL_KICK_NM)
    kwargs.setdefault("seeds", 1)
    return nonlinear_damping_limit(drivetrain, controller, **kwargs)
