"""The design stage's offline fit and the estimation's error bounds (seed Sec. 4.4.4, Fig. 4.16, left half).

What ``tools/design_stage.py`` runs once per drive-train series, from the full model: the wear (and ageing)
sweep, the fit of ``J_s``, the ``omega_s`` surface, ``phi33`` and the calibrations
(:func:`compute_design_stage` -> :class:`~traction_estimator.estimation.DesignStage`), the estimate's error
over the sweep with the identification band (:func:`estimation_errors`) and the information bound no
estimator from ``(omega2, omega3)`` can beat (:func:`information_bound`). The method is the
:mod:`traction_estimator.estimation` docstring's; the nodes import only that module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
import scipy.optimize

from traction_estimator.estimation import (
    FITTED_RUBBER_STIFFNESS_RATIO_RANGE,
    FITTED_WHEEL_RADIUS_RATIO_RANGE,
    DesignStage,
    FloatArray,
    _surface,
    _surface_basis,
    estimate_arrays,
    omega2_on_wear_curve,
    wheelset_inertia_kgm2,
)
from traction_estimator.reduced_model import (
    full_model_reference,
    modal_approximation,
)
from traction_plant.drivetrain import DriveTrain, DriveTrainParameters


@dataclass(frozen=True)
class WearSweep:
    """Full-model truth over a wear/ageing grid (one row per state)."""

    wheel_radius_ratio: FloatArray
    rubber_stiffness_ratio: FloatArray
    omega2_rad_s: FloatArray
    omega3_rad_s: FloatArray
    total_inertia_kgm2: FloatArray
    wheelset_torque_per_motor_angle: FloatArray


def wear_sweep(params: DriveTrainParameters, wheel_radius_ratios: Any, rubber_stiffness_ratios: Any) -> WearSweep:
    """Frequencies and ``J_t`` of the full model on the grid ``r_w' x c_r'``."""
    rws, crs, w2, w3, jt, t67 = [], [], [], [], [], []
    for rw in np.atleast_1d(wheel_radius_ratios):
        for cr in np.atleast_1d(rubber_stiffness_ratios):
            ref = full_model_reference(DriveTrain(params.with_wear(float(rw), float(cr))))
            rws.append(float(rw))
            crs.append(float(cr))
            w2.append(ref.omega2_rad_s)
            w3.append(ref.omega3_rad_s)
            jt.append(ref.total_inertia_kgm2)
            t67.append(ref.wheelset_torque_per_motor_angle)
    return WearSweep(*(np.array(v) for v in (rws, crs, w2, w3, jt, t67)))


_BAND = np.array([(e2, e3) for e2 in (-1.0, 0.0, 1.0) for e3 in (-1.0, 0.0, 1.0)])


def wear_curve(sweep: WearSweep) -> tuple[float, ...]:
    """The cubic ``x = a . [1, y, y^2, y^3]`` (``x = omega2/omega2,new - 1``, ``y = omega3/omega3,new - 1``)
    through a wheel-wear sweep of a drive without rubber joints (:attr:`DesignStage.wear_curve_coefficients`;
    the last row of the sweep is the new condition)."""
    x = sweep.omega2_rad_s / sweep.omega2_rad_s[-1] - 1.0
    y = sweep.omega3_rad_s / sweep.omega3_rad_s[-1] - 1.0
    return tuple(float(c) for c in np.polyfit(y, x, 3)[::-1])


def _jt_errors(
    sweep: WearSweep,
    js: float,
    phi33: float,
    coef: FloatArray,
    w2n: float,
    w3n: float,
    band: float,
    curve: tuple[float, ...] = (),
) -> FloatArray:
    e = _BAND * band if band > 0 else np.zeros((1, 2))
    w2 = (sweep.omega2_rad_s[:, None] * (1.0 + e[None, :, 0])).ravel()
    w3 = (sweep.omega3_rad_s[:, None] * (1.0 + e[None, :, 1])).ravel()
    if curve:  # omega2 read off the wear curve, as DesignStage.on_wear_curve does
        w2 = omega2_on_wear_curve(w3, w2n, w3n, curve)
    ws = _surface(w2 / w2n - 1.0, w3 / w3n - 1.0, coef)
    j1, _c1, j2, _c2, j3 = estimate_arrays(w2, w3, ws, phi33, js)
    jt_true = np.repeat(sweep.total_inertia_kgm2, e.shape[0])
    err = (j1 + j2 + j3) / jt_true - 1.0
    return np.where(np.isfinite(err), err, 1.0)


#: The ``phi33`` values the design stage chooses from (its fine tuning, Fig. 4.16). The branched and rubber
#: drives choose the upper edge, 1.5; the criterion (the worst ``J_t`` error over the wear sweep with the
#: identification band) falls monotonically along the grid and beyond it tends to a limit as ``phi33`` -> inf:
#: 0.5720 % at 1.5, 0.5709 % at 1.9, 0.5675 % at 1000 (branched; rubber 0.5929 / 0.5916 / 0.5880 %;
#: the curved-tooth drive chooses 0.6, inside the grid). A wider grid would buy at most 0.005
#: percentage points of ``J_t`` (and nothing of ``c_r'``, fitted from the frequencies directly): the criterion
#: is flat there (``phi33_criterion``; the design files' comments, ``tests/estimator/test_estimation.py``).
PHI33_GRID = tuple(float(p) for p in np.arange(0.4, 1.5001, 0.1))


def _setup(
    params: DriveTrainParameters, n_grid: int
) -> tuple[WearSweep, float, float, float, FloatArray, bool, tuple[float, ...]]:
    has_rubber = any(s.rubber for s in params.shafts)
    rws = np.linspace(*FITTED_WHEEL_RADIUS_RATIO_RANGE, n_grid)
    crs = np.linspace(*FITTED_RUBBER_STIFFNESS_RATIO_RANGE, n_grid) if has_rubber else np.array([1.0])
    sweep = wear_sweep(params, rws, crs)
    ref = full_model_reference(DriveTrain(params.with_wear(1.0, 1.0)))
    start = modal_approximation(ref).model
    x0 = np.array([start.j1_kgm2, math.sqrt(start.c1_nm_per_rad / start.j1_kgm2), 0, 0, 0, 0, 0])
    curve = () if has_rubber else wear_curve(sweep)
    return sweep, ref.omega2_rad_s, ref.omega3_rad_s, ref.total_inertia_kgm2, x0, has_rubber, curve


def _phi33_fits(
    sweep: WearSweep,
    w2n: float,
    w3n: float,
    x0: FloatArray,
    has_rubber: bool,
    curve: tuple[float, ...],
    candidates: Any,
    frequency_error: float,
) -> list[tuple[float, float, str, FloatArray]]:
    """``(worst J_t error, phi33, calibration, [J_s, omega_s coefficients])`` per candidate and calibration."""

    def calibrate(p33: float, mode: str) -> tuple[FloatArray, float]:
        surface = has_rubber or mode == "band"
        n_free = 7 if surface else 2
        fit_band = frequency_error if mode == "band" else 0.0

        def unpack(t: FloatArray) -> tuple[float, FloatArray]:
            coef = np.zeros(6)
            coef[: n_free - 1] = t[1:]
            return float(t[0]), coef

        def res(t: FloatArray) -> FloatArray:
            js, coef = unpack(t)
            return _jt_errors(sweep, js, p33, coef, w2n, w3n, fit_band, curve)

        sol = scipy.optimize.least_squares(res, x0[:n_free], x_scale=np.abs(x0[:n_free]) + 1.0)
        js, coef = unpack(sol.x)
        worst = float(np.max(np.abs(_jt_errors(sweep, js, p33, coef, w2n, w3n, frequency_error, curve))))
        return np.concatenate([[js], coef]), worst

    fits = []
    for p33 in candidates:
        for mode in ("exact", "band"):
            theta, worst = calibrate(float(p33), mode)
            fits.append((worst, float(p33), mode, theta))
    return fits


def phi33_criterion(
    params: DriveTrainParameters, candidates: Any, frequency_error: float = 0.005, n_grid: int = 7
) -> list[float]:
    """The design stage's criterion at each ``phi33`` of ``candidates``: the worst relative ``J_t`` error over
    the wear sweep with the band ``omega (1 +- frequency_error)``, of the better calibration (what
    :func:`compute_design_stage` minimises over :data:`PHI33_GRID`)."""
    sweep, w2n, w3n, _jtn, x0, has_rubber, curve = _setup(params, n_grid)
    fits = _phi33_fits(sweep, w2n, w3n, x0, has_rubber, curve, candidates, frequency_error)
    return [min(fits[2 * i][0], fits[2 * i + 1][0]) for i in range(len(fits) // 2)]


def compute_design_stage(
    params: DriveTrainParameters,
    phi33: float | None = None,
    frequency_error: float = 0.005,
    n_grid: int = 7,
) -> DesignStage:
    """Compute the design-stage data from the full model (Fig. 4.16; method in the module docstring).

    Parameters
    ----------
    params
        The full drive-train (its wear fields are ignored: new condition is the reference).
    phi33
        Fine-tuning value; ``None`` chooses it on :data:`PHI33_GRID`.
    frequency_error
        Half-width of the identification error band on both frequencies (relative).
    n_grid
        Grid points per swept parameter.
    """
    new = params.with_wear(1.0, 1.0)
    dt_new = DriveTrain(new)
    sweep, w2n, w3n, jtn, x0, has_rubber, curve = _setup(params, n_grid)
    candidates = [float(phi33)] if phi33 is not None else list(PHI33_GRID)
    best: tuple[float, float, str, FloatArray] | None = None
    for fit in _phi33_fits(sweep, w2n, w3n, x0, has_rubber, curve, candidates, frequency_error):
        if best is None or fit[0] < best[0]:
            best = fit
    assert best is not None
    _, p33, mode, theta = best
    js, coef = float(theta[0]), theta[1:]

    def stage(
        c1_new: float, wheels_new: float, cr_coef: tuple[float, ...], vs_coef: tuple[float, ...] = (1.0,) + (0.0,) * 5
    ) -> DesignStage:
        return DesignStage(
            name=params.name,
            js_kgm2=js,
            phi33=p33,
            omega_s_coefficients=tuple(float(c) for c in coef),
            omega2_new_rad_s=w2n,
            omega3_new_rad_s=w3n,
            cr_coefficients=cr_coef,
            c1_new_nm_per_rad=c1_new,
            wheels_new_kgm2=wheels_new,
            wheelset_inertia_new_kgm2=wheelset_inertia_kgm2(dt_new),
            total_inertia_new_kgm2=jtn,
            wheel_disc_inertia_fraction=params.wheel_disc_inertia_fraction,
            gear_ratio=dt_new.gear_ratio(),
            calibration=mode,
            virtual_sensor_coefficients=vs_coef,
            wear_curve_coefficients=curve,
        )

    cr_coef: tuple[float, ...] = (1.0,) + (0.0,) * 9
    m_new = stage(1.0, 1.0, cr_coef).model(w2n, w3n)
    if has_rubber:
        x, y = sweep.omega2_rad_s / w2n - 1.0, sweep.omega3_rad_s / w3n - 1.0
        basis = _surface_basis(x, y, 10)
        a, *_ = np.linalg.lstsq(basis, sweep.rubber_stiffness_ratio, rcond=None)
        cr_coef = tuple(float(v) for v in a)
    provisional = stage(m_new.c1_nm_per_rad, m_new.j2_kgm2 + m_new.j3_kgm2, cr_coef)
    scale = np.array(
        [
            sweep.wheelset_torque_per_motor_angle[i]
            / provisional.model(
                float(sweep.omega2_rad_s[i]), float(sweep.omega3_rad_s[i])
            ).wheelset_torque_per_motor_angle()
            for i in range(sweep.omega2_rad_s.size)
        ]
    )
    xv, yv = sweep.omega2_rad_s / w2n - 1.0, sweep.omega3_rad_s / w3n - 1.0
    if has_rubber:
        vs, *_ = np.linalg.lstsq(_surface_basis(xv, yv, 6), scale, rcond=None)
    else:  # one free parameter (wear): a quadratic in y alone
        sub = _surface_basis(xv, yv, 6)[:, [0, 2, 5]]
        k, *_ = np.linalg.lstsq(sub, scale, rcond=None)
        vs = np.array([k[0], 0.0, k[1], 0.0, 0.0, k[2]])
    return stage(m_new.c1_nm_per_rad, m_new.j2_kgm2 + m_new.j3_kgm2, cr_coef, tuple(float(v) for v in vs))


def estimation_errors(
    stage: DesignStage,
    params: DriveTrainParameters,
    wheel_radius_ratios: Any,
    rubber_stiffness_ratios: Any,
    frequency_error: float = 0.005,
) -> dict[str, float]:
    """Worst relative errors of ``J_t``, ``r_w'`` and ``c_r'`` over a sweep (Fig. 4.15).

    Each state is estimated at the true frequencies and at the eight corners of
    the band ``omega (1 +- frequency_error)``. Returns signed worst errors
    (keys ``jt``, ``rw``, ``cr``) and the states where they occur.
    """
    sweep = wear_sweep(params, wheel_radius_ratios, rubber_stiffness_ratios)
    band = _BAND * frequency_error if frequency_error > 0 else np.zeros((1, 2))
    worst: dict[str, float] = {"jt": 0.0, "rw": 0.0, "cr": 0.0}
    where: dict[str, float] = {}
    for i in range(sweep.omega2_rad_s.size):
        for e2, e3 in band:
            est = stage.estimate(float(sweep.omega2_rad_s[i] * (1 + e2)), float(sweep.omega3_rad_s[i] * (1 + e3)))
            errs = {
                "jt": est.total_inertia_kgm2 / sweep.total_inertia_kgm2[i] - 1.0,
                "rw": est.rw_ratio / sweep.wheel_radius_ratio[i] - 1.0,
                "cr": est.cr_ratio / sweep.rubber_stiffness_ratio[i] - 1.0,
            }
            for k, v in errs.items():
                if abs(v) > abs(worst[k]):
                    worst[k] = v
                    where[f"{k}_at_rw"] = float(sweep.wheel_radius_ratio[i])
                    where[f"{k}_at_cr"] = float(sweep.rubber_stiffness_ratio[i])
    return {**worst, **where}


def information_bound(
    params: DriveTrainParameters,
    frequency_error: float = 0.005,
    wheel_radius_ratio: float = 1.0,
    rubber_stiffness_ratio: float = 1.0,
) -> dict[str, float]:
    """Smallest worst-case error any estimator can reach at one wear state with independent frequency errors.

    Linearised at ``(r_w', c_r')`` (default: new): ``d ln(omega2, omega3) = S d ln(r_w', c_r')`` by finite
    differences of the full model. For the wheel radius alone (no rubber joints, ``c_r`` known) the worst
    case of the best estimator over the box ``|d ln omega| <= e`` is ``e / max|S[:, 0]|`` (all weight on the
    more sensitive frequency); for both unknowns it is the row sums of ``|S^-1|`` times ``e``. ``J_t``
    follows ``r_w'`` by its own sensitivity ``d ln J_t / d ln r_w'`` (the wheel law's hub part ``1 - f``
    included; an earlier version took ``J_w ~ r_w^4`` and so understated the curved-tooth drive's ``r_w'``
    bound by its ``f`` = 0.8). Returned as relative errors of ``J_t``, ``r_w'`` and ``c_r'``.
    """
    h = 1e-4
    rw, cr = float(wheel_radius_ratio), float(rubber_stiffness_ratio)
    base = wear_sweep(params, [rw], [cr])
    ln_w = np.log([base.omega2_rad_s[0], base.omega3_rad_s[0]])
    s_r = wear_sweep(params, [rw * (1.0 - h)], [cr])  # downwards: r_w' = 1 is the range's edge
    col_r = (np.log([s_r.omega2_rad_s[0], s_r.omega3_rad_s[0]]) - ln_w) / math.log(1.0 - h)
    jt_per_rw = (math.log(s_r.total_inertia_kgm2[0]) - math.log(base.total_inertia_kgm2[0])) / math.log(1.0 - h)
    has_rubber = any(s.rubber for s in params.shafts)
    if not has_rubber:
        ln_rw = frequency_error / float(np.max(np.abs(col_r)))
        return {"jt": abs(jt_per_rw) * ln_rw, "rw": ln_rw, "cr": 0.0}
    s_c = wear_sweep(params, [rw], [cr * (1.0 + h)])
    col_c = (np.log([s_c.omega2_rad_s[0], s_c.omega3_rad_s[0]]) - ln_w) / math.log(1.0 + h)
    inv = np.linalg.inv(np.column_stack([col_r, col_c]))
    ln_rw, ln_cr = frequency_error * np.abs(inv).sum(axis=1)
    return {"jt": abs(jt_per_rw) * float(ln_rw), "rw": float(ln_rw), "cr": float(ln_cr)}


def worst_information_bound(
    params: DriveTrainParameters, wheel_radius_ratios: Any, rubber_stiffness_ratios: Any, frequency_error: float = 0.005
) -> dict[str, float]:
    """The largest :func:`information_bound` over a wear (and ageing) grid, per quantity (keys ``jt``, ``rw``,
    ``cr``, and ``<q>_at_rw`` / ``<q>_at_cr`` where it occurs).

    What a worst case over the whole wear range is to be held against: at each state no estimator does
    better than that state's bound, so none has a worst case below the largest of them (to first order).
    The bound at new condition alone is not it: the branched drive's ``c_r'`` bound grows from 2.97 % new to
    5.24 % worn and aged, because ageing stiffens the rubber joint and the frequencies then move less."""
    worst: dict[str, float] = {"jt": 0.0, "rw": 0.0, "cr": 0.0}
    where: dict[str, float] = {}
    for rw in np.atleast_1d(wheel_radius_ratios):
        for cr in np.atleast_1d(rubber_stiffness_ratios):
            for key, value in information_bound(params, frequency_error, float(rw), float(cr)).items():
                if value > worst[key]:
                    worst[key] = value
                    where[f"{key}_at_rw"], where[f"{key}_at_cr"] = float(rw), float(cr)
    return {**worst, **where}
