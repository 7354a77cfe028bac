"""How well natural identification feeds the wear estimate: scatter over seeds (issue 20, item 2; Sec. 4.5).

For each of three wear states of the branched drive (new; half worn and aged; fully worn and aged) and each
of ``--seeds`` contact seeds, a 17 s closed-loop record is simulated as the estimator's tests do (standard
PI with ``K_p`` lowered to 700 N*m*s/rad, curve I with a 10 % / 2 ms fluctuating contact, slip held at
0.75 m/s; the first second dropped), and both frequencies are identified by

* ``fft``: today's :func:`~traction_estimator.identification.natural_identification` (Welch spectrum,
  polynomial filtering, maxima search, resonance fit);
* ``pencil``: a parametric alternative, the matrix pencil (Hua & Sarkar 1990) on the record's autocovariance
  (lags 4 ms to 0.5 s at 250 Hz, after the same cubic detrend): a linear system driven by white noise has an
  autocovariance that is a sum of damped exponentials at its poles, so the pencil's poles are the modes'
  (natural frequency ``|s|``).

It prints, per state and method, the mean and standard deviation of the relative ``omega2`` and ``omega3``
errors against the full model's eigenfrequencies, and the 95th percentile of the ``c_r'`` error of the
design stage's estimate from them; then, per state, where the record's own closed loop (the PI, the contact's
gradient) puts the two modes (:func:`closed_loop_shift`), the part of the bias no estimator of the record's
frequencies removes. Usage: ``python tools/identification_study.py [--seeds 20] [--json]``
(about 4 minutes).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np
import scipy.linalg
import scipy.signal

from traction_controller.design import SlipLoop
from traction_estimator.estimation import load_design_stage
from traction_estimator.identification import natural_identification
from traction_estimator.reduced_model import full_model_reference
from traction_plant.adhesion import AdhesionCondition
from traction_plant.components import AdhesionProfile
from traction_plant.drivetrain import DriveTrain
from traction_plant.errors import TractionError
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import PlantConfig

STATES = ((1.0, 1.0), (0.949, 1.625), (0.898, 2.25))
KP_NMS_PER_RAD, TN_S, DURATION_S, SLIP_M_S = 700.0, 0.05, 17.0, 0.75


def record(rw: float, cr: float, seed: int) -> np.ndarray:
    """The measured motor speed of one identification run (the first second dropped), rad/s."""
    params = load_drivetrain("branched", rw, cr)
    segments = AdhesionProfile.constant(AdhesionCondition.CURVE_I).segments
    profile = AdhesionProfile(segments, fluctuation_std=0.1, fluctuation_time_constant_s=0.002)
    cfg = PlantConfig(params, adhesion=profile, seed=seed)
    loop = SlipLoop(cfg, lambda t: SLIP_M_S * min(1.0, t / 0.4))
    lim, dt, integ = cfg.actuator.torque_limit_nm, cfg.dt_s, [0.0]

    def pi(w_ref: float, w_meas: float, _te: float) -> float:
        err = w_ref - w_meas
        integ[0] += KP_NMS_PER_RAD / TN_S * err * dt
        cmd = KP_NMS_PER_RAD * err + integ[0]
        if abs(cmd) > lim:
            integ[0] -= KP_NMS_PER_RAD / TN_S * err * dt
            cmd = float(np.clip(cmd, -lim, lim))
        return cmd

    steps = round(DURATION_S / dt)
    out = np.empty(steps)
    for k in range(steps):
        out[k] = loop.step(k, pi).measured_motor_speed_rad_s
    return out[1000:]


def closed_loop_shift(rw: float, cr: float) -> tuple[float, float]:
    """Where the identification run's own loop puts the two modes: the relative shift of the natural frequency
    ``|s|`` of the closed-loop poles nearest ``omega2`` and ``omega3`` against the full model's (the linearised
    drive-train with actuator and encoder, :func:`~traction_controller.linear_analysis.linear_plant`, at curve
    I's gradient at the held slip, under this study's PI; ``x+ = x + g e``, ``T* = (K_p + g) e + x``,
    ``g = K_p dt / T_n``, ``e = -omega_meas``)."""
    from traction_controller.linear_analysis import DiscreteController, closed_loop, linear_plant
    from traction_plant.adhesion import AdhesionCurve

    params = load_drivetrain("branched", rw, cr)
    ref = full_model_reference(DriveTrain(params))
    dt = 1e-3
    gradient = float(AdhesionCurve.for_condition(AdhesionCondition.CURVE_I).gradient(SLIP_M_S))
    g = KP_NMS_PER_RAD * dt / TN_S
    pi = DiscreteController(
        np.array([[1.0]]), np.array([[-g, 0.0]]), np.array([1.0]), np.array([-(KP_NMS_PER_RAD + g), 0.0])
    )
    z = np.linalg.eigvals(closed_loop(linear_plant(params, gradient, dt), pi))
    s = np.log(z[np.abs(z) > 1e-9].astype(complex)) / dt
    w = np.abs(s[(s.imag > 2 * np.pi * 5) & (s.imag < 2 * np.pi * 150)])
    w2 = float(w[np.argmin(np.abs(w - ref.omega2_rad_s))])
    w3 = float(w[np.argmin(np.abs(w - ref.omega3_rad_s))])
    return w2 / ref.omega2_rad_s - 1, w3 / ref.omega3_rad_s - 1


def pencil_modes(x: np.ndarray, dt_s: float, order: int = 8, decimate: int = 4) -> list[float]:
    """Natural frequencies (rad/s, ascending) of the damped poles the matrix pencil finds in the record's
    autocovariance, between 10 and 120 Hz."""
    t = np.arange(x.size)
    y = x - np.polyval(np.polyfit(t, x, 3), t)
    y = scipy.signal.decimate(y, decimate, ftype="fir", zero_phase=True)
    d = dt_s * decimate
    y = y - y.mean()
    spec = np.fft.rfft(y, 2 * y.size)
    r = np.fft.irfft(spec * np.conj(spec))[1 : int(0.5 / d) + 1] / y.size  # lag 0 holds the white noise
    m = r.size
    L = m // 3
    _u, _s, vh = np.linalg.svd(scipy.linalg.hankel(r[: m - L], r[m - L - 1 :]), full_matrices=False)
    v = vh[:order].conj().T
    z = np.linalg.eigvals(np.linalg.pinv(v[:-1]) @ v[1:])
    s = np.log(z.astype(complex)) / d
    keep = (s.imag > 2 * np.pi * 10) & (s.imag < 2 * np.pi * 120) & (s.real < 0)
    return sorted(float(abs(v)) for v in s[keep])


def study(seeds: int) -> list[dict[str, Any]]:
    """Every state and method: the error statistics."""
    stage = load_design_stage("branched")
    rows = []
    for rw, cr in STATES:
        ref = full_model_reference(DriveTrain(load_drivetrain("branched", rw, cr)))
        errors: dict[str, list[tuple[float, float]]] = {"fft": [], "pencil": []}
        for seed in range(seeds):
            x = record(rw, cr, seed)
            fft = natural_identification(x, 1e-3)
            errors["fft"].append((fft.omega2_rad_s / ref.omega2_rad_s - 1, fft.omega3_rad_s / ref.omega3_rad_s - 1))
            modes = pencil_modes(x, 1e-3)
            low = [w for w in modes if w < 0.5 * (ref.omega2_rad_s + ref.omega3_rad_s)]
            high = [w for w in modes if w not in low]
            w2 = min(low, key=lambda w: abs(w - fft.omega2_rad_s)) if low else float("nan")
            w3 = min(high, key=lambda w: abs(w - fft.omega3_rad_s)) if high else float("nan")
            errors["pencil"].append((w2 / ref.omega2_rad_s - 1, w3 / ref.omega3_rad_s - 1))
            print(
                f"# r_w' {rw}, c_r' {cr}, seed {seed}: fft {errors['fft'][-1]}, pencil {errors['pencil'][-1]}",
                file=sys.stderr,
            )
        shift2, shift3 = closed_loop_shift(rw, cr)
        for method, e in errors.items():
            arr = np.array(e)
            cr_err = []
            for e2, e3 in arr:
                try:
                    est = stage.estimate(ref.omega2_rad_s * (1 + e2), ref.omega3_rad_s * (1 + e3))
                    cr_err.append(abs(est.cr_ratio / cr - 1))
                except (TractionError, ValueError):
                    cr_err.append(float("inf"))
            rows.append(
                {
                    "wheel_radius_ratio": rw,
                    "rubber_stiffness_ratio": cr,
                    "method": method,
                    "omega2_error_mean": float(np.nanmean(arr[:, 0])),
                    "omega2_error_std": float(np.nanstd(arr[:, 0])),
                    "omega3_error_mean": float(np.nanmean(arr[:, 1])),
                    "omega3_error_std": float(np.nanstd(arr[:, 1])),
                    "cr_error_p95": float(np.percentile(cr_err, 95)),
                    "seeds": seeds,
                    "omega2_closed_loop_shift": shift2,
                    "omega3_closed_loop_shift": shift3,
                }
            )
    return rows


def main(argv: list[str]) -> int:
    """Run and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = study(args.seeds)
    if args.json:
        print(json.dumps(rows))
        return 0
    print("| r_w', c_r' | method | ω2 error mean ± sd | ω3 error mean ± sd | c_r' error, 95th percentile |")
    print("| --- | --- | --- | --- | --- |")
    for r in rows:
        print(
            f"| {r['wheel_radius_ratio']}, {r['rubber_stiffness_ratio']} | {r['method']} | "
            f"{r['omega2_error_mean']:+.2%} ± {r['omega2_error_std']:.2%} | "
            f"{r['omega3_error_mean']:+.3%} ± {r['omega3_error_std']:.3%} | {r['cr_error_p95']:.1%} |"
        )
    print("\nthe identification loop's own shift of the modes (linear closed loop, |s| against the full model):")
    for r in rows[::2]:
        print(
            f"  r_w' {r['wheel_radius_ratio']}, c_r' {r['rubber_stiffness_ratio']}: "
            f"omega2 {r['omega2_closed_loop_shift']:+.2%}, omega3 {r['omega3_closed_loop_shift']:+.3%}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
