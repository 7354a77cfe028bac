"""The tuner of the virtual absorber on the observer (Sec. 6.4.2) against the linearised full plant.

What ``tools/tune_virtual_absorber.py`` runs; the stored result is read at run time by
:func:`traction_controller.observer_absorber.load_observer_absorber`.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any

import numpy as np

from traction_contract.errors import ParameterError
from traction_controller.linear_analysis import (
    damping_limit,
    linear_plant,
    noise_torque_rms,
    spectral_radius,
)
from traction_controller.observer_absorber import (
    MARGIN_RADIUS,
    FloatArray,
    ObserverAbsorberController,
    ObserverAbsorberTuning,
)
from traction_estimator.reduced_model import ThreeInertiaModel
from traction_plant.drivetrain import DriveTrainParameters


def evaluate(
    params: DriveTrainParameters, tuning: ObserverAbsorberTuning, model: ThreeInertiaModel, margin_1_s: float = 0.0
) -> tuple[float, float, float]:
    """``(linear limit, limit with the decay margin, noise RMS)`` on the full plant; raises when unstable at 0."""
    lc = ObserverAbsorberController(tuning, model).linear()
    if spectral_radius(linear_plant(params, 0.0), lc) >= MARGIN_RADIUS:
        raise ParameterError(f"closed loop at dmu/dDv = 0 has a pole beyond |z| = {MARGIN_RADIUS} on the full plant")
    lim = damping_limit(params, lc, tolerance_s_m=5e-4)
    lim_m = damping_limit(params, lc, tolerance_s_m=5e-4, margin_1_s=margin_1_s) if margin_1_s > 0 else lim
    return lim, lim_m, noise_torque_rms(params, lc)


def _tuning_of(name: str, x: FloatArray, noise_limit_nm: float, margin_1_s: float) -> ObserverAbsorberTuning:
    return ObserverAbsorberTuning(
        drivetrain=name,
        mass_ratio=float(math.exp(x[0])),
        frequency_ratio=float(x[1]),
        modal_gain_scale=float(x[2]),
        observer_zeta=float(math.exp(x[3])),
        observer_frequency_scale=float(x[4]),
        observer_rigid_pole_rad_s=float(math.exp(x[5])),
        margin_1_s=margin_1_s,
        noise_limit_nm=noise_limit_nm,
    )


def tune_observer_absorber(
    params: DriveTrainParameters,
    model: ThreeInertiaModel,
    noise_limit_nm: float = 440.0,
    margin_1_s: float = 2.0,
    samples: int = 1500,
    restarts: int = 5,
    seed: int = 1,
) -> ObserverAbsorberTuning:
    """Seeded random search, then Nelder-Mead from the best few (deterministic for a seed).

    Objective: the damping limit with the decay margin, plus a penalty of 1 s/m
    per kN*m of noise torque above ``noise_limit_nm``; unstable or invalid
    points score 1.
    """

    def objective(x: FloatArray) -> float:
        try:
            t = _tuning_of(params.name, x, noise_limit_nm, margin_1_s)
            _lim, lim_m, noise = evaluate(params, t, model, margin_1_s)
        except (ParameterError, ValueError, np.linalg.LinAlgError):
            return 1.0
        return lim_m + max(0.0, noise - noise_limit_nm) / 1000.0

    # log mass ratio, frequency ratio, modal gain scale, log observer zeta, observer f-scale, log observer pole
    lo = np.array([math.log(0.02), 0.85, 0.3, math.log(0.01), 0.85, math.log(20.0)])
    hi = np.array([math.log(1.0), 1.3, 3.0, math.log(0.5), 1.15, math.log(300.0)])
    from traction_controller.design import random_search_nelder_mead

    found = random_search_nelder_mead(
        objective, lo, hi, samples=samples, restarts=restarts, seed=seed, options={"maxfev": 400, "xatol": 1e-4}
    )
    if found.fun >= 1.0:
        raise ParameterError(f"{params.name}: no stable virtual absorber found in {samples} samples")
    t = _tuning_of(params.name, found.x, noise_limit_nm, margin_1_s)
    lim, lim_m, noise = evaluate(params, t, model, margin_1_s)
    data: dict[str, Any] = {**asdict(t), "linear_limit_s_per_m": lim, "margin_limit_s_per_m": lim_m}
    data["noise_torque_rms_nm"] = noise
    return ObserverAbsorberTuning(**data)
