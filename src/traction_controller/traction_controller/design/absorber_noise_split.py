"""Case III of the virtual absorber (Eq. 6.47-6.49): the noise-optimal split of the two feedbacks (analysis)."""

from __future__ import annotations

from dataclasses import dataclass

import scipy.linalg
import scipy.optimize
import scipy.signal

from traction_controller.linear_analysis import DiscreteController
from traction_controller.virtual_absorber import (
    AbsorberCase,
    AbsorberTuning,
    VirtualAbsorberController,
)
from traction_estimator.reduced_model import ThreeInertiaModel
from traction_plant.components import SensorParameters
from traction_plant.drivetrain import DriveTrainParameters


@dataclass(frozen=True)
class CaseIIIResult:
    """Case III on one drive-train: the blend and the noise and limits of the three cases."""

    blend: float
    noise_torque_rms_nm: float
    case_i_noise_torque_rms_nm: float
    case_ii_noise_torque_rms_nm: float
    linear_limit_s_per_m: float
    case_i_linear_limit_s_per_m: float
    case_ii_linear_limit_s_per_m: float


def noise_optimal_blend(
    params: DriveTrainParameters,
    model: ThreeInertiaModel,
    tuning: AbsorberTuning | None = None,
    sensor: SensorParameters | None = None,
) -> CaseIIIResult:
    """Case III (Eq. 6.49): the split of Eq. 6.31 with the least sensor-noise torque.

    Eq. 6.31 leaves one degree of freedom: ``F_Omega = w F_Omega,I`` and
    ``F_T = (1 - w) F_T,II`` solve it exactly for every ``w`` (``F_T,II = R``,
    ``F_Omega,I G_na = R``). ``w`` is chosen by a bounded scalar minimisation of
    :func:`traction_controller.linear_analysis.noise_torque_rms` on the
    linearised *full* plant with the given sensor model (encoder quantisation,
    speed noise, and the torque estimate's noise when it has any). The speed
    noise reaches ``T_e`` only through ``F_Omega`` and the torque-estimate noise
    only through ``F_T``: with the plant's default model (a noise-free
    ``T~e``) the optimum is ``w = 0``, case II; a noisy torque estimate moves it
    towards case I.
    """
    import dataclasses

    from traction_controller.linear_analysis import damping_limit, noise_torque_rms

    base = AbsorberTuning() if tuning is None else tuning

    def ctrl(case: AbsorberCase, w: float = 0.0) -> DiscreteController:
        t = dataclasses.replace(base, case=case, blend=w)
        return VirtualAbsorberController(t, model).linear()

    def noise(w: float) -> float:
        return noise_torque_rms(params, ctrl(AbsorberCase.NOISE_OPTIMAL, w), sensor=sensor)

    res = scipy.optimize.minimize_scalar(noise, bounds=(0.0, 1.0), method="bounded", options={"xatol": 1e-3})
    w_best, n_best = float(res.x), float(res.fun)
    for w_end in (0.0, 1.0):  # the bounded search never evaluates the ends themselves
        n_end = noise(w_end)
        if n_end < n_best:
            w_best, n_best = w_end, n_end
    return CaseIIIResult(
        blend=w_best,
        noise_torque_rms_nm=n_best,
        case_i_noise_torque_rms_nm=noise_torque_rms(params, ctrl(AbsorberCase.SPEED), sensor=sensor),
        case_ii_noise_torque_rms_nm=noise_torque_rms(params, ctrl(AbsorberCase.TORQUE), sensor=sensor),
        linear_limit_s_per_m=damping_limit(params, ctrl(AbsorberCase.NOISE_OPTIMAL, w_best)),
        case_i_linear_limit_s_per_m=damping_limit(params, ctrl(AbsorberCase.SPEED)),
        case_ii_linear_limit_s_per_m=damping_limit(params, ctrl(AbsorberCase.TORQUE)),
    )
