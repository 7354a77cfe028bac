"""The wheelset-shaft torque left under active damping, and what drives it (Fig. 6.21).

In ``fig6_21_virtual_absorber`` the wheelset-shaft torque T67 keeps an oscillation after each event is damped.
This tool measures it, per active scheme, as the RMS of T67 band-passed around each flexible mode (a
4th-order Butterworth, zero phase, +-15 % of the mode's frequency) over the settled part of each
adhesion segment, and finds its cause by taking the candidates away one at a time:

* ``as is``: the scenario (plant's encoder: 8192 counts/rev quantisation, 0.02 rad/s speed noise, torque
  noise; a smooth contact, no adhesion fluctuation);
* ``ideal sensor``: no quantisation, no noise;
* ``fluctuating contact``: the plant's encoder and a fluctuating adhesion coefficient (10 %, 2 ms, the
  natural identification's conditions);
* ``ideal sensor, fluctuating contact``.

Each variant is a real ``traction run`` (lockstep, one process) of the scenario with that scheme; the bag is
read back with the monitor's reader. Usage: ``python tools/residual_vibration.py [--json] [--scheme S ...]``
(about 3 minutes).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import scipy.signal
import yaml

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "src/traction_bringup/traction_bringup/scenarios/fig6_21_virtual_absorber.yaml"
SCHEMES = ("modal_state", "virtual_absorber", "virtual_filters")
IDEAL = {"sensor": {"encoder_counts_per_rev": 0, "speed_noise_std_rad_s": 0.0, "torque_noise_std_nm": 0.0}}
FLUCTUATING = {"adhesion": {"fluctuation_std": 0.1, "fluctuation_time_constant_s": 0.002}}
VARIANTS: dict[str, dict[str, Any]] = {
    "as is": {},
    "ideal sensor": IDEAL,
    "fluctuating contact": FLUCTUATING,
    "ideal sensor, fluctuating contact": {**IDEAL, **FLUCTUATING},
}
#: settled windows of the two adhesion segments (curve I from 0 s, curve III from 4 s), s
WINDOWS_S = ((2.0, 4.0), (6.0, 8.0))
BAND = 0.15


def run_variant(scheme: str, variant: dict[str, Any], directory: Path) -> Path:
    """Run the scenario with ``scheme`` and ``variant``'s overrides; the bag's path."""
    data = yaml.safe_load(SCENARIO.read_text())
    data["name"] = f"residual_{scheme}"
    data["controller"]["scheme"] = scheme
    for section, values in variant.items():
        data.setdefault(section, {}).update(values)
    path = directory / f"{scheme}-{len(list(directory.iterdir()))}.yaml"
    path.write_text(yaml.safe_dump(data))
    bag = path.with_suffix(".mcap")
    exe = str(Path(sys.executable).parent / "traction")
    res = subprocess.run(
        [exe, "run", str(path), "--single-process", "--out", str(bag), "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    if res.returncode != 0:
        raise SystemExit(f"traction run {path} failed ({res.returncode}):\n{res.stderr[-3000:]}")
    return bag


def band_rms(bag: Path, modes_rad_s: tuple[float, float]) -> dict[str, float]:
    """RMS of T67 in each mode's band over each window, N*m (keys ``mode2_I``, ``mode3_III``, ...)."""
    from traction_contract import PLANT_STATE
    from traction_monitor.bag import decoded
    from traction_runtime.timebase import stamp_seconds

    t, torque = [], []
    for _topic, _raw, msg in decoded(bag, PLANT_STATE):
        t.append(stamp_seconds(msg.header.stamp.sec, msg.header.stamp.nanosec))
        torque.append(msg.wheelset_shaft_torque_nm)
    ts, tq = np.asarray(t), np.asarray(torque)
    fs = 1.0 / float(np.median(np.diff(ts)))
    out: dict[str, float] = {}
    for name, w in zip(("mode2", "mode3"), modes_rad_s, strict=True):
        f_hz = w / (2.0 * np.pi)
        sos = scipy.signal.butter(4, [f_hz * (1 - BAND), f_hz * (1 + BAND)], btype="bandpass", fs=fs, output="sos")
        filtered = scipy.signal.sosfiltfilt(sos, tq)
        for segment, (a, b) in zip(("I", "III"), WINDOWS_S, strict=True):
            sel = (ts >= a) & (ts < b)
            out[f"{name}_{segment}"] = float(np.sqrt(np.mean(filtered[sel] ** 2)))
    return out


def main(argv: list[str]) -> int:
    """Measure and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scheme", action="append", choices=SCHEMES, help="repeatable; default: all three")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    from traction_estimator.reduced_model import full_model_reference
    from traction_plant.drivetrain import DriveTrain
    from traction_plant.params_io import load_drivetrain

    ref = full_model_reference(DriveTrain(load_drivetrain(yaml.safe_load(SCENARIO.read_text())["drivetrain"])))
    modes = (ref.omega2_rad_s, ref.omega3_rad_s)
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for scheme in args.scheme or SCHEMES:
            for label, variant in VARIANTS.items():
                rms = band_rms(run_variant(scheme, variant, Path(tmp)), modes)
                rows.append({"scheme": scheme, "variant": label, **rms})
                print(f"# {scheme}, {label}: {rms}", file=sys.stderr)
    if args.json:
        print(json.dumps({"modes_rad_s": modes, "rows": rows}))
        return 0
    labels = {
        "as is": "as is (plant's encoder, smooth contact)",
        "fluctuating contact": "fluctuating contact (10 %, 2 ms)",
    }
    print("| scheme | variant | ω2, I | ω2, III | ω3, I | ω3, III |")
    print("| --- | --- | --- | --- | --- | --- |")
    for r in rows:
        cells = " | ".join(f"{float(r[k]) / 1000:.2f}" for k in ("mode2_I", "mode2_III", "mode3_I", "mode3_III"))
        variant = labels.get(r["variant"], r["variant"]) if r["scheme"] == rows[0]["scheme"] else r["variant"]
        print(f"| {str(r['scheme']).replace('_', ' ')} | {variant} | {cells} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
