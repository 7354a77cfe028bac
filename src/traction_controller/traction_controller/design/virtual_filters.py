"""The tuner of the virtual filters (Sec. 6.5) against the linearised full plant.

What ``tools/tune_virtual_filters.py`` runs; the stored result is read at run time by
:func:`traction_controller.virtual_filters.load_virtual_filters`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from traction_contract.errors import ParameterError
from traction_controller.linear_analysis import (
    DiscreteController,
    damping_limit,
    linear_plant,
    noise_torque_rms,
    spectral_radius,
)
from traction_controller.speed import PIParameters
from traction_controller.virtual_filters import (
    YELLOW_MARGIN_1_S,
    FilterRole,
    FloatArray,
    ResonantFilter,
    VirtualFilterController,
    VirtualFilterTuning,
)
from traction_plant.drivetrain import DriveTrain, DriveTrainParameters


# --- design stage -----------------------------------------------------------------------------------
def mode_decay_1_s(
    params: DriveTrainParameters, ctrl: DiscreteController, mode: int, gradient_s_m: float = 0.0
) -> float:
    """Smallest decay rate ``-Re(s)`` of the closed-loop poles ringing within +-50 % of the drive's mode ``mode``."""
    from traction_controller.linear_analysis import closed_loop

    w = 2 * math.pi * float(DriveTrain(params).modal_analysis().frequencies_hz[mode])
    dt = 1e-3
    z = np.linalg.eigvals(closed_loop(linear_plant(params, gradient_s_m, dt), ctrl))
    z = z[np.abs(z) > 1e-12]
    s = np.log(z.astype(complex)) / dt
    band = s[(s.imag > 0.5 * w) & (s.imag < 1.5 * w)]  # the mode and anything else ringing near it
    if band.size == 0:
        raise ParameterError(f"no closed-loop pole near mode {mode} ({w:.0f} rad/s)")
    return float(np.min(-band.real))


def _filter_of(x: FloatArray, w_ref: float) -> ResonantFilter:
    return ResonantFilter(
        float(math.exp(x[0])), float(np.clip(x[1], -math.pi, math.pi)), float(x[2] * w_ref), float(math.exp(x[3]))
    )


def tune_filter(
    params: DriveTrainParameters,
    role: FilterRole,
    noise_limit_nm: float,
    seed: int = 0,
    samples: int = 300,
    restarts: int = 4,
    pi: PIParameters | None = None,
    max_resonance_damping_nms_per_rad: float = math.inf,
    margin_1_s: float = 0.0,
) -> ResonantFilter:
    """Random search then Nelder-Mead over ``(log K, theta, omega_b / omega_mode, log zeta)``.

    Yellow: the most negative damping limit (grid of 0.01 s/m); green: the
    largest decay rate of mode 2 at ``dmu/dDv = 0`` with the standard damping
    limit kept. Both with the encoder-noise RMS at most ``noise_limit_nm``.
    """
    if role is FilterRole.RED:
        raise ParameterError("the red filter is the passive readhesion: nothing to tune here")
    p = PIParameters() if pi is None else pi
    pic = p.linear()
    mode = 2 if role is FilterRole.YELLOW else 1
    w_mode = 2 * math.pi * float(DriveTrain(params).modal_analysis().frequencies_hz[mode])
    plants = {float(g): linear_plant(params, float(g)) for g in np.arange(0.0, -0.1601, -0.01)}
    std_limit = _grid_limit(plants, pic)

    def controller(x: FloatArray) -> DiscreteController:
        f = _filter_of(x, w_mode)
        tun = VirtualFilterTuning(params.name, yellow=f, green=f)
        return VirtualFilterController(tun, p).linear(green=0.0, yellow=1.0)

    def objective(x: FloatArray) -> float:
        try:
            c = controller(x)
            if spectral_radius(plants[0.0], c) >= 1.0:
                return 1.0
            penalty = max(0.0, noise_torque_rms(params, c) - noise_limit_nm) / 1000.0
            peak = _filter_of(x, w_mode).resonance_damping_nms_per_rad
            penalty += max(0.0, peak / max_resonance_damping_nms_per_rad - 1.0)
            if role is FilterRole.YELLOW:
                return damping_limit(params, c, lowest_s_m=-0.16, tolerance_s_m=5e-4, margin_1_s=margin_1_s) + penalty
            if _grid_limit(plants, c) > std_limit:
                return 1.0
            return -mode_decay_1_s(params, c, mode) / 100.0 + penalty
        except (ParameterError, ValueError, np.linalg.LinAlgError):
            return 1.0

    from traction_controller.design import random_search_nelder_mead

    lo = np.array([math.log(100.0), -math.pi, 0.8, math.log(0.03)])
    hi = np.array([math.log(20_000.0), math.pi, 1.2, math.log(1.0)])
    # Nelder-Mead from every one of the best few samples, failed or not (the objective has plateaus)
    found = random_search_nelder_mead(
        objective,
        lo,
        hi,
        samples=samples,
        restarts=restarts,
        seed=seed,
        options={"maxiter": 300, "xatol": 1e-3},
        failed=None,
    )
    return _filter_of(found.x, w_mode)


def _grid_limit(plants: dict[float, Any], ctrl: DiscreteController) -> float:
    last = 0.0
    for g, plant in plants.items():
        if spectral_radius(plant, ctrl) >= 1.0:
            return last
        last = g
    return last


def design_virtual_filters(
    params: DriveTrainParameters,
    noise_limit_nm: float = 400.0,
    green_noise_limit_nm: float = 300.0,
    seed: int = 0,
    margin_1_s: float = YELLOW_MARGIN_1_S,
) -> VirtualFilterTuning:
    """Tune yellow and green for one drive-train and record what they reach (the YAML's figures).

    The yellow filter maximises the damping limit *with a decay margin*: down to
    the limit every closed-loop pole decays at >= ``margin_1_s``. Without it
    the optimum holds the wheelset mode barely stable (about 1.5 1/s) over a
    wide band of gradients and the nonlinear plant (curvature of the adhesion
    characteristic at the event's slip amplitude, the torque limit) tips it
    over: curved-tooth drive linear -0.141 s/m but nonlinear -0.09 s/m.
    """
    yellow = tune_filter(params, FilterRole.YELLOW, noise_limit_nm, seed, margin_1_s=margin_1_s)
    green = tune_filter(params, FilterRole.GREEN, green_noise_limit_nm, seed)
    tun = VirtualFilterTuning(params.name, yellow=yellow, green=green, noise_limit_nm=noise_limit_nm)
    ctrl = VirtualFilterController(tun)
    pi = PIParameters()
    std = pi.linear()
    lin = ctrl.linear(0.0, 1.0)
    return VirtualFilterTuning(
        params.name,
        yellow=yellow,
        green=green,
        linear_limit_s_per_m=damping_limit(params, lin),
        noise_torque_rms_nm=noise_torque_rms(params, lin),
        noise_limit_nm=noise_limit_nm,
        green_decay_1_s=mode_decay_1_s(params, ctrl.linear(1.0, 0.0), 1),
        standard_green_decay_1_s=mode_decay_1_s(params, std, 1),
        margin_1_s=margin_1_s,
        margin_limit_s_per_m=damping_limit(params, lin, margin_1_s=margin_1_s),
    )
