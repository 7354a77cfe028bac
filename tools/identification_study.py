"""How well natural identification feeds the wear estimate: scatter over seeds (Sec. 4.5).

For each of three wear states of the branched drive (new; half worn and aged; fully worn and aged), records
of the identification run are simulated as the estimator's tests do: the standard PI with ``K_p`` lowered
(Sec. 4.5, Fig. 4.18: the closed-loop poles move back to the open-loop ones), curve I with a 10 % / 2 ms
fluctuating contact, slip held at 0.75 m/s, the first second dropped. The run is the stored calibration's
(``data/identification/branched.yaml``: ``K_p`` 250 N*m*s/rad, 16 s records, 8 per identification). For
``--groups`` groups of records (seeds ``g * records ...``) it identifies both frequencies by

* ``fft``: :func:`~traction_estimator.identification.natural_identification` on one record, as the
  estimator did until now (Welch spectrum, polynomial filtering, maxima search, resonance fit);
* ``pencil``: a parametric alternative on the same record, the matrix pencil (Hua & Sarkar 1990) on the
  record's autocovariance (lags 4 ms to 0.5 s at 250 Hz, after the same cubic detrend): a linear system
  driven by white noise has an autocovariance that is a sum of damped exponentials at its poles;
* ``fft, N events``: the spectra of the group's ``N`` records (separate vibration events) averaged, then
  the same maxima search and resonance fit;
* ``fft, N events, calibrated``: that, with the identification run's own bias removed
  (:meth:`~traction_estimator.identification_calibration.IdentificationCalibration.correct`).

It prints, per state and method, the mean and standard deviation of the relative ``omega2`` and ``omega3``
errors against the full model's eigenfrequencies and the 95th percentile of the ``r_w'`` and ``c_r'``
errors of the design stage's estimate from them; then where the run's own closed loop (the PI, the
contact's gradient) puts the two modes (:func:`closed_loop_shift`).

``--calibrate`` makes the calibration instead: at four wear states along the same wear path it simulates
``--identifications`` identifications of ``N`` records each (seeds from 1000, apart from the study's),
and writes each state's mean bias and its standard error to ``data/identification/branched.yaml``.

Usage: ``python tools/identification_study.py [--groups 20] [--json]`` (about 11 minutes on two cores);
``python tools/identification_study.py --calibrate [--identifications 12]`` (about 9 minutes; the stored
file was made so).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg
import scipy.signal
import yaml

from traction_contract.errors import TractionError
from traction_controller.design import SlipLoop
from traction_estimator.estimation import load_design_stage
from traction_estimator.identification import natural_identification
from traction_estimator.identification_calibration import (
    CALIBRATION_DIR,
    CalibrationPoint,
    IdentificationCalibration,
    IdentificationRun,
    load_identification_calibration,
)
from traction_estimator.reduced_model import full_model_reference
from traction_plant.adhesion import AdhesionCondition
from traction_plant.components import AdhesionProfile
from traction_plant.drivetrain import DriveTrain
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import PlantConfig

DRIVE = "branched"
STATES = ((1.0, 1.0), (0.949, 1.625), (0.898, 2.25))
#: the calibration's wear states: 0, 1/3, 2/3 and all of the way from new to the study's fully worn state
CALIBRATION_STATES = tuple((1.0 - f * 0.102, 1.0 + f * 1.25) for f in (0.0, 1 / 3, 2 / 3, 1.0))
CALIBRATION_SEED = 1000
SETTLE_S = 1.0
#: the run ``--calibrate`` calibrates (the seed's Fig. 4.18 lever: K_p lowered from the standard 2000)
RUN = IdentificationRun(
    kp_nms_per_rad=250.0,
    tn_s=0.05,
    slip_m_s=0.75,
    adhesion_condition="I",
    fluctuation_std=0.1,
    fluctuation_time_constant_s=0.002,
    record_s=16.0,
    records=8,
)


def condition(run: IdentificationRun) -> AdhesionCondition:
    """The run's named curve."""
    return AdhesionCondition[f"CURVE_{run.adhesion_condition}"]


def record(run: IdentificationRun, rw: float, cr: float, seed: int) -> np.ndarray:
    """The measured motor speed of one identification record (the first ``SETTLE_S`` dropped), rad/s."""
    params = load_drivetrain(DRIVE, rw, cr)
    segments = AdhesionProfile.constant(condition(run)).segments
    profile = AdhesionProfile(
        segments,
        fluctuation_std=run.fluctuation_std,
        fluctuation_time_constant_s=run.fluctuation_time_constant_s,
    )
    cfg = PlantConfig(params, adhesion=profile, seed=seed)
    loop = SlipLoop(cfg, lambda t: run.slip_m_s * min(1.0, t / 0.4))
    lim, dt, integ = cfg.actuator.torque_limit_nm, cfg.dt_s, [0.0]
    kp, ki = run.kp_nms_per_rad, run.kp_nms_per_rad / run.tn_s

    def pi(w_ref: float, w_meas: float, _te: float) -> float:
        err = w_ref - w_meas
        integ[0] += ki * err * dt
        cmd = kp * err + integ[0]
        if abs(cmd) > lim:
            integ[0] -= ki * err * dt
            cmd = float(np.clip(cmd, -lim, lim))
        return cmd

    settle = round(SETTLE_S / dt)
    steps = settle + round(run.record_s / dt)
    out = np.empty(steps)
    for k in range(steps):
        out[k] = loop.step(k, pi).measured_motor_speed_rad_s
    return out[settle:]


def _record_job(job: tuple[IdentificationRun, float, float, int]) -> np.ndarray:
    return record(*job)


def records(run: IdentificationRun, jobs: list[tuple[float, float, int]], workers: int) -> list[np.ndarray]:
    """The records of ``(r_w', c_r', seed)`` jobs, in order, on ``workers`` processes."""
    full = [(run, rw, cr, seed) for rw, cr, seed in jobs]
    if workers <= 1:
        return [_record_job(j) for j in full]
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        return pool.map(_record_job, full)


def reference(rw: float, cr: float) -> Any:
    """The full model's eigenfrequencies at a wear state (:func:`full_model_reference`)."""
    return full_model_reference(DriveTrain(load_drivetrain(DRIVE, rw, cr)))


def relative_errors(ref: Any, omega2: float, omega3: float) -> tuple[float, float]:
    """``omega2``, ``omega3`` against the full model's eigenfrequencies ``ref`` (identified / true - 1)."""
    return omega2 / ref.omega2_rad_s - 1, omega3 / ref.omega3_rad_s - 1


def study_pi(run: IdentificationRun, dt_s: float) -> Any:
    """The run's PI as a linear discrete controller for the linear closed loop (``x+ = x + g e``,
    ``T* = (K_p + g) e + x``, ``g = K_p dt / T_n``, ``e = -omega_meas``)."""
    from traction_controller.linear_analysis import DiscreteController

    kp = run.kp_nms_per_rad
    g = kp * dt_s / run.tn_s
    return DiscreteController(np.array([[1.0]]), np.array([[-g, 0.0]]), np.array([1.0]), np.array([-(kp + g), 0.0]))


def calibrate(run: IdentificationRun, identifications: int, workers: int) -> IdentificationCalibration:
    """The run's bias at :data:`CALIBRATION_STATES`: the mean of ``identifications`` identifications of
    ``run.records`` records each (seeds from :data:`CALIBRATION_SEED`)."""
    n = run.records * identifications
    jobs = [(rw, cr, CALIBRATION_SEED + k) for rw, cr in CALIBRATION_STATES for k in range(n)]
    recs = records(run, jobs, workers)
    points = []
    for i, (rw, cr) in enumerate(CALIBRATION_STATES):
        mine, ref = recs[i * n : (i + 1) * n], reference(rw, cr)
        errs = []
        for g in range(identifications):
            ident = natural_identification(mine[g * run.records : (g + 1) * run.records], 1e-3)
            errs.append(relative_errors(ref, ident.omega2_rad_s, ident.omega3_rad_s))
        arr = np.array(errs)
        points.append(
            CalibrationPoint(
                wheel_radius_ratio=round(rw, 6),
                rubber_stiffness_ratio=round(cr, 6),
                omega2_bias=float(arr[:, 0].mean()),
                omega3_bias=float(arr[:, 1].mean()),
                identifications=identifications,
                omega2_bias_standard_error=float(arr[:, 0].std(ddof=1) / np.sqrt(identifications)),
            )
        )
    return IdentificationCalibration(DRIVE, run, tuple(points))


def write_calibration(cal: IdentificationCalibration, path: Path) -> None:
    """The calibration file, with a header saying how it was made."""
    header = (
        f"# Identification bias of the {cal.name} drive under its natural identification run, written by\n"
        "# tools/identification_study.py --calibrate (do not edit). Per wear state: the mean relative error\n"
        "# (identified / full model - 1) of identifications that average the spectra of `records` records.\n"
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(header + yaml.safe_dump(cal.as_mapping(), sort_keys=False))


def closed_loop_shift(run: IdentificationRun, rw: float, cr: float) -> tuple[float, float]:
    """Where the identification run's own loop puts the two modes: the relative shift of the natural frequency
    ``|s|`` of the closed-loop poles nearest ``omega2`` and ``omega3`` against the full model's (the linearised
    drive-train with actuator and encoder, :func:`~traction_controller.linear_analysis.linear_plant`, at curve
    I's gradient at the held slip, under this study's PI, :func:`study_pi`)."""
    from traction_controller.linear_analysis import closed_loop, linear_plant
    from traction_plant.adhesion import AdhesionCurve

    params = load_drivetrain(DRIVE, rw, cr)
    ref = full_model_reference(DriveTrain(params))
    dt = 1e-3
    curve = AdhesionCurve.for_condition(condition(run))
    gradient = float(curve.gradient(run.slip_m_s))
    z = np.linalg.eigvals(closed_loop(linear_plant(params, gradient, dt), study_pi(run, dt)))
    s = np.log(z[np.abs(z) > 1e-9].astype(complex)) / dt
    w = np.abs(s[(s.imag > 2 * np.pi * 5) & (s.imag < 2 * np.pi * 150)])
    w2 = float(w[np.argmin(np.abs(w - ref.omega2_rad_s))])
    w3 = float(w[np.argmin(np.abs(w - ref.omega3_rad_s))])
    return w2 / ref.omega2_rad_s - 1, w3 / ref.omega3_rad_s - 1


def linear_fft_shift(run: IdentificationRun, rw: float, cr: float) -> tuple[float, float]:
    """What a linear model predicts the ``fft`` pipeline reads for ``omega2``: the expected Welch spectrum of the
    measured motor speed of the linear closed loop (:func:`closed_loop_shift`'s) driven by the contact's
    fluctuation (first-order noise at both wheels, the run's time constant), through the same resonance fit;
    ``(relative shift against the full model's omega2, gradient used)``.

    The expected spectrum is the Fourier transform of the autocovariance (a discrete Lyapunov solution)
    times the Hann window's autocorrelation. At the held slip the linear loop is unstable (the wheelset
    mode runs a limit cycle there), so the gradient is the steepest stable one of -0.06, -0.05, ... 0 s/m.
    """
    from traction_controller.linear_analysis import closed_loop, linear_plant
    from traction_estimator.identification import IdentificationSettings, SpectrumStatistics, _resonance_fit

    params = load_drivetrain(DRIVE, rw, cr)
    ref = full_model_reference(DriveTrain(params))
    dt, settings = 1e-3, IdentificationSettings()
    stats = SpectrumStatistics.of(round(run.record_s / dt), dt, settings)
    nper, pi = stats.nper, study_pi(run, dt)
    a_n = float(np.exp(-dt / run.fluctuation_time_constant_s))
    for gradient in (-0.06, -0.05, -0.04, -0.03, -0.02, -0.01, 0.0):
        plant = linear_plant(params, gradient, dt, wheel_inputs=True)
        assert plant.gamma_wheels is not None
        acl = closed_loop(plant, pi)
        n, npl = acl.shape[0], plant.phi.shape[0]
        a = np.zeros((n + 2, n + 2))
        a[:n, :n] = acl
        a[:npl, n:] = plant.gamma_wheels
        a[n:, n:] = a_n * np.eye(2)
        if np.max(np.abs(np.linalg.eigvals(a))) < 1.0:
            break
    else:
        return float("nan"), float("nan")
    q = np.zeros((n + 2, n + 2))
    q[n, n] = q[n + 1, n + 1] = 1.0 - a_n * a_n
    c = np.zeros(n + 2)
    c[:npl] = plant.c[0]
    v = scipy.linalg.solve_discrete_lyapunov(a, q) @ c
    r = np.empty(nper)
    for k in range(nper):
        r[k] = c @ v
        v = a @ v
    w = scipy.signal.get_window("hann", nper)
    rr = r * np.correlate(w, w, "full")[nper - 1 :] / float(np.sum(w * w))
    nfft = settings.pad_factor * nper
    seq = np.zeros(nfft)
    seq[:nper], seq[nfft - nper + 1 :] = rr, rr[1:][::-1]
    pxx = np.asarray(np.real(np.fft.rfft(seq)), dtype=np.float64)
    f = np.asarray(np.fft.rfftfreq(nfft, dt), dtype=np.float64)
    f2 = ref.omega2_rad_s / (2 * np.pi)
    near = (f > 0.8 * f2) & (f < 1.2 * f2)
    peak = float(f[near][np.argmax(pxx[near])])
    fit, _sigma = _resonance_fit(f, pxx, peak, settings.fit_half_width_hz, stats, dt)
    return fit / f2 - 1, gradient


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


def _estimate_errors(stage: Any, rw: float, cr: float, omega2: float, omega3: float) -> tuple[float, float]:
    """``|r_w'|`` and ``|c_r'|`` relative errors of the design stage's estimate (inf if it refuses)."""
    try:
        est = stage.estimate(omega2, omega3)
    except (TractionError, ValueError):
        return float("inf"), float("inf")
    return abs(est.rw_ratio / rw - 1), abs(est.cr_ratio / cr - 1)


def study(groups: int, cal: IdentificationCalibration, workers: int) -> list[dict[str, Any]]:
    """Every state and method: the error statistics (module docstring)."""
    stage = load_design_stage(DRIVE)
    run = cal.run
    n = run.records
    events = f"fft, {n} events"
    rows = []
    for rw, cr in STATES:
        ref = reference(rw, cr)
        recs = records(run, [(rw, cr, k) for k in range(groups * n)], workers)
        freqs: dict[str, list[tuple[float, float]]] = {
            "fft": [],
            "pencil": [],
            events: [],
            f"{events}, calibrated": [],
        }
        for g in range(groups):
            first = recs[g * n]
            one = natural_identification(first, 1e-3)
            freqs["fft"].append((one.omega2_rad_s, one.omega3_rad_s))
            modes = pencil_modes(first, 1e-3)
            low = [w for w in modes if w < 0.5 * (ref.omega2_rad_s + ref.omega3_rad_s)]
            high = [w for w in modes if w not in low]
            w2 = min(low, key=lambda w: abs(w - one.omega2_rad_s)) if low else float("nan")
            w3 = min(high, key=lambda w: abs(w - one.omega3_rad_s)) if high else float("nan")
            freqs["pencil"].append((w2, w3))
            many = natural_identification(recs[g * n : (g + 1) * n], 1e-3)
            freqs[events].append((many.omega2_rad_s, many.omega3_rad_s))
            freqs[f"{events}, calibrated"].append(cal.correct(many.omega2_rad_s, many.omega3_rad_s, stage))
            said = ", ".join(f"{k} {v[-1]}" for k, v in freqs.items())
            print(f"# r_w' {rw}, c_r' {cr}, group {g}: {said}", file=sys.stderr)
        shift2, shift3 = closed_loop_shift(run, rw, cr)
        linear2, linear_gradient = linear_fft_shift(run, rw, cr)
        for method, f in freqs.items():
            arr = np.array([relative_errors(ref, w2, w3) for w2, w3 in f])
            est = np.array([_estimate_errors(stage, rw, cr, w2, w3) for w2, w3 in f])
            rows.append(
                {
                    "wheel_radius_ratio": rw,
                    "rubber_stiffness_ratio": cr,
                    "method": method,
                    "records": n if method.startswith(events) else 1,
                    "kp_nms_per_rad": run.kp_nms_per_rad,
                    "omega2_error_mean": float(np.nanmean(arr[:, 0])),
                    "omega2_error_std": float(np.nanstd(arr[:, 0])),
                    "omega3_error_mean": float(np.nanmean(arr[:, 1])),
                    "omega3_error_std": float(np.nanstd(arr[:, 1])),
                    "rw_error_p95": float(np.percentile(est[:, 0], 95)),
                    "cr_error_p95": float(np.percentile(est[:, 1], 95)),
                    "groups": groups,
                    "omega2_closed_loop_shift": shift2,
                    "omega3_closed_loop_shift": shift3,
                    "omega2_linear_fft_shift": linear2,
                    "linear_fft_gradient_s_m": linear_gradient,
                }
            )
    return rows


def main(argv: list[str]) -> int:
    """Run and print (or calibrate and write)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--groups", type=int, default=20, help="groups of records per wear state (default 20)")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--workers", type=int, default=2, help="simulating processes (default 2)")
    parser.add_argument("--calibrate", action="store_true", help="make data/identification/branched.yaml")
    parser.add_argument("--identifications", type=int, default=12, help="per calibration state (default 12)")
    args = parser.parse_args(argv)
    if args.calibrate:
        cal = calibrate(RUN, args.identifications, args.workers)
        path = CALIBRATION_DIR / f"{DRIVE}.yaml"
        write_calibration(cal, path)
        print(f"wrote {path}")
        for p in cal.points:
            print(
                f"  r_w' {p.wheel_radius_ratio:.4f}, c_r' {p.rubber_stiffness_ratio:.4f}: omega2 bias "
                f"{p.omega2_bias:+.3%} (+- {p.omega2_bias_standard_error:.3%}), omega3 bias {p.omega3_bias:+.3%}"
            )
        return 0
    cal = load_identification_calibration(DRIVE)
    rows = study(args.groups, cal, args.workers)
    if args.json:
        print(json.dumps(rows))
        return 0
    print("| r_w', c_r' | method | ω2 error mean ± sd | ω3 error mean ± sd | r_w' error, p95 | c_r' error, p95 |")
    print("| --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(
            f"| {r['wheel_radius_ratio']}, {r['rubber_stiffness_ratio']} | {r['method']} | "
            f"{r['omega2_error_mean']:+.2%} ± {r['omega2_error_std']:.2%} | "
            f"{r['omega3_error_mean']:+.3%} ± {r['omega3_error_std']:.3%} | {r['rw_error_p95']:.2%} | "
            f"{r['cr_error_p95']:.1%} |"
        )
    print(f"\nK_p {rows[0]['kp_nms_per_rad']:g} N*m*s/rad, {rows[0]['groups']} groups per state")
    print("the identification loop's own shift of the modes (linear closed loop, |s| against the full model):")
    for r in rows[::4]:
        print(
            f"  r_w' {r['wheel_radius_ratio']}, c_r' {r['rubber_stiffness_ratio']}: "
            f"omega2 {r['omega2_closed_loop_shift']:+.2%}, omega3 {r['omega3_closed_loop_shift']:+.3%}; "
            f"the fft's omega2 a linear model predicts {r['omega2_linear_fft_shift']:+.2%} "
            f"(gradient {r['linear_fft_gradient_s_m']:g} s/m), calibrated "
            f"{cal.bias(r['rubber_stiffness_ratio'])[0]:+.2%}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
