"""The modal state controller's tuner: pole parameters against the linearised full plant (Sec. 6.2).

What ``tools/tune_controllers.py`` runs; the stored result is read at run time by
:func:`traction_controller.tuning.load_tuning`. Method in the :mod:`traction_controller.tuning` docstring.
"""

from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np

from traction_contract.errors import ParameterError
from traction_controller.linear_analysis import damping_limit, linear_plant, noise_torque_rms, spectral_radius
from traction_controller.modal_state import ModalStateController
from traction_controller.tuning import (
    MARGIN_RADIUS,
    FloatArray,
    ModalStateTuning,
    design_model_for,
)
from traction_estimator.reduced_model import (
    ThreeInertiaModel,
)
from traction_plant.drivetrain import DriveTrainParameters


def _theta_to_tuning(params: DriveTrainParameters, x: FloatArray, noise_limit_nm: float) -> ModalStateTuning:
    return ModalStateTuning(
        drivetrain=params.name,
        decay2_1_s=float(math.exp(x[0])),
        decay3_1_s=float(math.exp(x[1])),
        frequency_scale2=float(x[2]),
        frequency_scale3=float(x[3]),
        rigid_pole_rad_s=float(math.exp(x[4])),
        observer_zeta=float(math.exp(x[5])),
        observer_frequency_scale=float(x[6]),
        observer_rigid_pole_rad_s=float(math.exp(x[7])),
        tau_s=float(math.exp(x[8])),
        linear_limit_s_per_m=0.0,
        noise_torque_rms_nm=0.0,
        noise_limit_nm=noise_limit_nm,
    )


def evaluate(params: DriveTrainParameters, tuning: ModalStateTuning, model: ThreeInertiaModel) -> tuple[float, float]:
    """``(linear limit, noise RMS)``; raises when unstable at ``g = 0``."""
    lc = ModalStateController(tuning.design(model)).linear()
    if spectral_radius(linear_plant(params, 0.0), lc) >= MARGIN_RADIUS:
        raise ParameterError(
            f"closed loop at dmu/dDv = 0 has a pole beyond |z| = {MARGIN_RADIUS} (decay < 2 1/s) on the full plant"
        )
    return damping_limit(params, lc, tolerance_s_m=2e-4), noise_torque_rms(params, lc)


def tune_modal_state(
    params: DriveTrainParameters, noise_limit_nm: float = 450.0, samples: int = 600, seed: int = 0
) -> ModalStateTuning:
    """Random search plus Nelder-Mead (module docstring); deterministic for a seed."""
    model = design_model_for(params)

    def objective(x: FloatArray) -> float:
        try:
            lim, noise = evaluate(params, _theta_to_tuning(params, x, noise_limit_nm), model)
        except (ParameterError, ValueError, np.linalg.LinAlgError):
            return 1.0
        return lim + max(0.0, noise - noise_limit_nm) / 1000.0

    # decay2, decay3, f-scale2, f-scale3, rigid pole, observer zeta, observer f-scale, observer pole, tau_s
    lo = np.array([0.5, 0.5, 0.9, 0.9, 10.0, 0.005, 0.85, 10.0, 1e-3])
    hi = np.array([10.0, 10.0, 1.1, 1.1, 60.0, 0.3, 1.15, 150.0, 3e-3])
    logs = np.array([True, True, False, False, True, True, False, True, True])
    lo = np.where(logs, np.log(lo), lo)
    hi = np.where(logs, np.log(hi), hi)
    from traction_controller.design import random_search_nelder_mead

    found = random_search_nelder_mead(
        objective, lo, hi, samples=samples, restarts=3, seed=seed, options={"maxfev": 300, "xatol": 1e-3}
    )
    if found.fun >= 1.0:
        raise ParameterError(f"{params.name}: no stable modal state design found in {samples} samples")
    t = _theta_to_tuning(params, found.x, noise_limit_nm)
    lim, noise = evaluate(params, t, model)
    return ModalStateTuning(**{**asdict(t), "linear_limit_s_per_m": lim, "noise_torque_rms_nm": noise})
