"""``traction identify``: natural identification of omega2, omega3 from a recorded bag (Sec. 4.5)."""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING

from traction_bringup.cli._common import wear_estimate
from traction_contract.errors import ParameterError
from traction_runtime.strict_json import dumps as json_dumps

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

HELP = "natural identification of omega2, omega3 from a recorded bag (Sec. 4.5)"


def build(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "bag",
        nargs="+",
        help="MCAP bag with drive/feedback (any namespace); several bags are several vibration events, whose "
        "spectra one identification averages (each cut to the same window)",
    )
    p.add_argument("--topic", default="", help="feedback topic (default: the one ending in drive/feedback)")
    p.add_argument("--start-s", type=float, default=0.0, help="skip this much of the record first, s")
    p.add_argument(
        "--duration-s", type=float, default=None, help="use at most this much after --start-s, s (default: all)"
    )
    p.add_argument("--band-hz", type=float, nargs=2, default=(8.0, 150.0), metavar=("F_MIN", "F_MAX"))
    p.add_argument("--min-snr", type=float, default=3.0, help="peak / median spectrum a mode must exceed")
    p.add_argument("--smoothing-hz", type=float, default=2.0, help="Savitzky-Golay width on the spectrum, Hz")
    p.add_argument("--drivetrain", default="", help="also estimate wear with this design stage (name or YAML)")
    p.add_argument(
        "--calibration",
        default="",
        help="remove the identification run's own bias before the estimate (a calibration name or YAML, "
        "data/identification/; needs --drivetrain; holds for the run it names: K_p, slip, contact)",
    )
    p.add_argument("--recover", action="store_true", help="read a truncated bag up to the damage")
    p.add_argument("--json", action="store_true", help="print a JSON object")


#: the shortest record ``traction identify`` accepts: 0.5 Hz frequency resolution (about 2 % of omega2 at 22 Hz)
IDENTIFY_MIN_WINDOW_S = 2.0


def run(args: argparse.Namespace) -> int:
    """Natural identification (Sec. 4.5) of omega2, omega3 from a bag's motor speed."""

    from traction_estimator.identification import IdentificationSettings, natural_identification

    if not (math.isfinite(args.start_s) and args.start_s >= 0.0):
        raise ParameterError(f"--start-s {args.start_s:g} must be a finite number of seconds >= 0")
    if args.duration_s is not None and not (math.isfinite(args.duration_s) and args.duration_s > 0.0):
        raise ParameterError(
            f"--duration-s {args.duration_s:g} must be a positive, finite number of seconds "
            "(leave it out to analyse the whole record)"
        )
    if args.calibration and not args.drivetrain:
        raise ParameterError(f"--calibration {args.calibration} needs --drivetrain (the design stage it corrects for)")
    windows = [_window(bag, args) for bag in args.bag]
    topic, dt, gaps = windows[0][1], windows[0][2], sum(w[3] for w in windows)
    if any(abs(w[2] - dt) > 1e-9 * dt for w in windows):
        raise ParameterError(
            "the bags' control periods differ: "
            + ", ".join(f"{b} {w[2] * 1e3:.3f} ms" for b, w in zip(args.bag, windows, strict=True))
        )
    n = min(w[0].size for w in windows)
    settings = IdentificationSettings(
        band_hz=(args.band_hz[0], args.band_hz[1]), min_snr=args.min_snr, smoothing_hz=args.smoothing_hz
    )
    res = natural_identification([w[0][:n] for w in windows], dt, settings)
    out: dict[str, object] = {**res.as_dict(), "topic": topic, "dt_s": dt, "step_gaps": gaps}
    w2, w3 = res.omega2_rad_s, res.omega3_rad_s
    if args.calibration:
        from traction_estimator.estimation import load_design_stage
        from traction_estimator.identification_calibration import load_identification_calibration

        cal = load_identification_calibration(args.calibration)
        w2, w3 = cal.correct(w2, w3, load_design_stage(args.drivetrain))
        out.update(
            {
                "calibration": cal.name,
                "calibration_kp_nms_per_rad": cal.run.kp_nms_per_rad,
                "omega2_corrected_rad_s": w2,
                "omega3_corrected_rad_s": w3,
            }
        )
    if args.drivetrain:
        out.update(wear_estimate("identify", args.drivetrain, w2, w3, res.sigma_rad_s, refuse_impossible=True))
    if args.json:
        print(json_dumps(out))
    else:
        events = f" in {res.records} records of {n} each" if res.records > 1 else ""
        print(
            f"{topic}: {res.samples} samples{events} ({res.duration_s:.2f} s, dt {dt * 1e3:.3f} ms, {gaps} step gaps)"
        )
        for name, om, sd, snr in (
            ("omega2", res.omega2_rad_s, res.sigma_rad_s[0], res.snr[0]),
            ("omega3", res.omega3_rad_s, res.sigma_rad_s[1], res.snr[1]),
        ):
            tau = 2 * math.pi
            print(f"{name} = {om:.2f} +- {sd:.2f} rad/s ({om / tau:.2f} +- {sd / tau:.2f} Hz, 1 sigma), SNR {snr:.1f}")
        if args.calibration:
            print(
                f"corrected for the identification run's bias ({args.calibration}, K_p "
                f"{out['calibration_kp_nms_per_rad']:g} N*m*s/rad): omega2 = {w2:.2f}, omega3 = {w3:.2f} rad/s"
            )
        if args.drivetrain:
            print(
                f"J_t' = {out['jt_ratio']:.4f} +- {out['jt_ratio_sigma']:.4f}, "
                f"c_r' = {out['cr_ratio']:.3f} +- {out['cr_ratio_sigma']:.3f}, "
                f"r_w' = {out['rw_ratio']:.4f} +- {out['rw_ratio_sigma']:.4f} (1 sigma, from the frequencies')"
            )
    return 0


def _window(bag: str, args: argparse.Namespace) -> tuple[NDArray[np.float64], str, float, int]:
    """One bag's motor speed in the ``--start-s`` / ``--duration-s`` window: ``(speed, topic, dt_s, step gaps)``."""
    import numpy as np

    from traction_monitor.records import feedback_record

    rec = feedback_record(bag, args.topic, recover=args.recover)
    topic, st, w, dt = rec.topic, rec.steps, rec.motor_speed_rad_s, rec.dt_s
    t = rec.stamps_s
    span = float(t[-1] - t[0])
    if not 0.0 <= args.start_s < span:
        raise ParameterError(f"--start-s {args.start_s:g} is outside the record: {topic} covers {span:.2f} s")
    window = span - args.start_s if args.duration_s is None else min(args.duration_s, span - args.start_s)
    if window < IDENTIFY_MIN_WINDOW_S:
        raise ParameterError(
            f"an identification window of {window:.2f} s is too short: its spectrum resolves 1/T = "
            f"{1 / window:.2f} Hz (a 0.5 s window put f2 20 % off); give at least {IDENTIFY_MIN_WINDOW_S:g} s "
            f"(0.5 Hz, about 2 % of omega2)"
        )
    sel = t - t[0] >= args.start_s
    if args.duration_s is not None:
        sel &= t - t[0] < args.start_s + args.duration_s
    gaps = int(np.count_nonzero(np.diff(st[sel]) != 1))
    return np.asarray(w[sel], dtype=float), topic, dt, gaps
