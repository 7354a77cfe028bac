"""A plain PI speed loop written in the tests (not the product's controller).

It closes the plant as in Fig. 2.10: the slip reference gives
``omega_1* = (v_t + dv*) / r_w * gear ratio`` and a PI (Eq. 2.1) on the
measured motor speed gives ``T*``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from traction_controller.design import SlipLoop
from traction_plant.simulation import PlantConfig

KP_NMS_PER_RAD = 2000.0
TN_S = 0.05


def run_pi(
    cfg: PlantConfig,
    duration_s: float,
    slip_reference: Callable[[float], float],
    kp: float = KP_NMS_PER_RAD,
    tn_s: float = TN_S,
) -> dict[str, NDArray[np.float64]]:
    """Closed-loop run; returns time series of the main signals (one per control step)."""
    loop = SlipLoop(cfg, slip_reference)  # the product's harness; the controller here is the tests' own
    lim = cfg.actuator.torque_limit_nm
    steps = round(duration_s / cfg.dt_s)
    keys = ("t", "t67", "t45", "te", "dv_i", "dv_d", "v", "grad_i", "w1", "cmd", "w1_meas", "te_est", "w6", "w7", "z")
    r_load = cfg.train.wheel_load_n * cfg.drivetrain.wheel_radius_m
    rec = {k: np.zeros(steps) for k in keys}
    integ = 0.0

    def pi(w_ref: float, w_meas: float, _te: float) -> float:
        nonlocal integ
        err = w_ref - w_meas
        integ += kp / tn_s * err * cfg.dt_s
        cmd = kp * err + integ
        if abs(cmd) > lim:  # classic anti-windup: stop integrating while saturated
            integ -= kp / tn_s * err * cfg.dt_s
            cmd = float(np.clip(cmd, -lim, lim))
        return cmd

    for k in range(steps):
        o = loop.step(k, pi)
        cmd = loop.command_nm
        values = (
            o.time_s,
            o.wheelset_shaft_torque_nm,
            o.hollow_shaft_torque_nm,
            o.electromagnetic_torque_nm,
            o.indirect_wheel_slip_m_s,
            o.direct_wheel_slip_m_s,
            o.train_speed_m_s,
            o.indirect_adhesion_gradient_s_m,
            o.inertia_speeds_rad_s[0],
            cmd,
            o.measured_motor_speed_rad_s,
            o.estimated_torque_nm,
            o.inertia_speeds_rad_s[cfg.drivetrain.direct_wheel - 1],
            o.inertia_speeds_rad_s[cfg.drivetrain.indirect_wheel - 1],
            (o.direct_adhesion_coefficient + o.indirect_adhesion_coefficient) * r_load,
        )
        for key, val in zip(keys, values, strict=True):
            rec[key][k] = val
    return rec


def ramp_hold(target_m_s: float, ramp_s: float = 0.4, start_s: float = 0.0) -> Callable[[float], float]:
    """Slip reference: ramp from 0 to ``target`` in ``ramp_s`` after ``start_s``, then hold."""

    def ref(t: float) -> float:
        return target_m_s * min(1.0, max(0.0, (t - start_s) / ramp_s))

    return ref


def amplitude(x: NDArray[np.float64]) -> float:
    """Half the peak-to-peak value of the oscillation around its mean."""
    return 0.5 * float(np.max(x) - np.min(x))


def dominant_frequency_hz(x: NDArray[np.float64], dt_s: float) -> float:
    """Frequency of the largest FFT peak of ``x`` (mean removed, Hann window)."""
    x = (x - x.mean()) * np.hanning(x.size)
    spec = np.abs(np.fft.rfft(x, n=8 * x.size))
    f = np.fft.rfftfreq(8 * x.size, dt_s)
    return float(f[np.argmax(spec)])
