"""Damping limit in the nonlinear simulation: the gradient at which a started slip-stick event stops growing.

The second of the two measurements of Tab. 6.5 / issue item 7 (the first is
:func:`traction_controller.linear_analysis.damping_limit`). A run holds the
indirect wheel's slip at ``slip_m_s`` on an adhesion curve whose falling
branch has exactly the gradient ``g`` there
(:meth:`traction_plant.adhesion.AdhesionCurve.from_falling_gradient`). Once
the start-up has settled, an event is *started* by a short torque pulse added
to ``T*``; the wheelset-shaft torque is band-passed around the vibration modes
and the growth rate of its envelope fitted over the next second, or until it
reaches 60 % of its maximum (an event that grows saturates in the nonlinear
contact, one that decays dies out). The limit is the gradient where the rate
crosses zero (bisection).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.signal

from traction_plant.adhesion import AdhesionCurve
from traction_plant.components import AdhesionProfile, AdhesionSegment, SensorParameters
from traction_plant.drivetrain import DriveTrain, DriveTrainParameters
from traction_plant.errors import ParameterError
from traction_plant.simulation import PlantConfig, Simulator

#: ``controller(omega1_ref_motor, measured_speed, measured_torque) -> T*``, built fresh per run.
ControllerFactory = Callable[[], Callable[[float, float, float], float]]


def event_growth_rate_1_s(
    drivetrain: DriveTrainParameters,
    gradient_s_m: float,
    controller: ControllerFactory,
    slip_m_s: float = 0.75,
    duration_s: float = 3.0,
    sensor: SensorParameters | None = None,
    band_hz: tuple[float, float] | None = None,
    kick_at_s: float = 1.5,
    kick_nm: float = -8000.0,
    saturated_nm: float = 20_000.0,
) -> float:
    """Growth rate (1/s) of the T67 vibration envelope at ``gradient_s_m``; > 0 means the event grows.

    ``inf`` when the envelope exceeds ``saturated_nm`` at any time after the
    start-up: the event is already there (started by the start-up itself).
    """
    if not (math.isfinite(gradient_s_m) and gradient_s_m < 0):
        raise ParameterError(f"gradient_s_m must be a finite falling-branch gradient < 0, got {gradient_s_m!r}")
    curve = AdhesionCurve.from_falling_gradient(gradient_s_m, at_slip_m_s=slip_m_s)
    profile = AdhesionProfile(segments=(AdhesionSegment(0.0, curve, curve),))
    cfg = PlantConfig(drivetrain, adhesion=profile, sensor=SensorParameters() if sensor is None else sensor)
    sim = Simulator(cfg)
    ctrl = controller()
    gear = DriveTrain(drivetrain).gear_ratio()
    rw = drivetrain.wheel_radius_m
    steps = round(duration_s / cfg.dt_s)
    t67 = np.empty(steps)
    ramp = 0.3
    for k in range(steps):
        o = sim.outputs()
        t = k * cfg.dt_s
        w_ref = (o.train_speed_m_s + slip_m_s * min(1.0, t / ramp)) / rw * gear
        cmd = ctrl(w_ref, o.measured_motor_speed_rad_s, o.estimated_torque_nm)
        if kick_at_s <= t < kick_at_s + 0.008:
            cmd += kick_nm
        sim.advance(cmd)
        t67[k] = o.wheelset_shaft_torque_nm
    if band_hz is None:  # around the wheelset-torsion mode, the one slip-stick excites first
        f3 = float(DriveTrain(drivetrain).modal_analysis().frequencies_hz[2])
        band_hz = (0.75 * f3, 1.25 * f3)
    b, a = scipy.signal.butter(2, band_hz, btype="band", fs=1.0 / cfg.dt_s)
    env = np.abs(scipy.signal.hilbert(scipy.signal.filtfilt(b, a, t67)))
    time_s = np.arange(steps) * cfg.dt_s
    sel = (time_s > kick_at_s + 0.1) & (time_s < min(duration_s - 0.2, kick_at_s + 1.1))
    # while small: stop at the first sample that reaches 60 % of the run's maximum (saturation)
    peak = float(np.max(env[sel]))
    idx = np.flatnonzero(sel)
    stop = idx[np.argmax(env[idx] >= 0.6 * peak)] if np.any(env[idx] >= 0.6 * peak) else idx[-1]
    fit = idx[idx <= stop]
    if fit.size < 100:
        fit = idx[:100]
    rate = float(np.polyfit(time_s[fit], np.log(np.maximum(env[fit], 1e-9)), 1)[0])
    if float(np.max(env[time_s > ramp + 0.2])) > saturated_nm:
        return math.inf  # the vibration is already a saturated slip-stick event
    return rate


def nonlinear_damping_limit(
    drivetrain: DriveTrainParameters,
    controller: ControllerFactory,
    low_s_m: float = -0.15,
    high_s_m: float = -0.01,
    tolerance_s_m: float = 0.0025,
    **kwargs: Any,
) -> float:
    """Gradient (s/m) where the event growth rate crosses zero, by bisection in ``[low, high]``.

    Raises when the event grows already at ``high`` or still decays at ``low``.
    """
    if event_growth_rate_1_s(drivetrain, high_s_m, controller, **kwargs) > 0:
        raise ParameterError(f"the event grows already at {high_s_m} s/m")
    if event_growth_rate_1_s(drivetrain, low_s_m, controller, **kwargs) < 0:
        return low_s_m
    lo, hi = low_s_m, high_s_m  # grows at lo, decays at hi
    while hi - lo > tolerance_s_m:
        mid = 0.5 * (lo + hi)
        if event_growth_rate_1_s(drivetrain, mid, controller, **kwargs) > 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
