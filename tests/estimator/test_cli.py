"""``traction identify`` and ``traction estimate``: the offline entry points of the estimator."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests._support.closed_loop import ramp_hold, run_pi
from traction_estimator.estimation import load_design_stage
from traction_estimator.identification import natural_identification
from traction_monitor.bag import BagWriter
from traction_plant.adhesion import AdhesionCondition
from traction_plant.components import AdhesionProfile
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import PlantConfig

pytestmark = pytest.mark.ros


def _traction(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "traction_bringup.cli", *args], capture_output=True, text=True, timeout=120, check=False
    )


def test_estimate_prints_the_documented_keys() -> None:
    res = _traction("estimate", "--drivetrain", "branched", "--omega2", "194.23", "--omega3", "512.56", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    for key in ("jt_ratio", "cr_ratio", "rw_ratio", "j1_kgm2", "c1_nm_per_rad", "j2_kgm2", "c2_nm_per_rad", "j3_kgm2"):
        assert key in out
    want = load_design_stage("branched").estimate(194.23, 512.56)
    assert out["rw_ratio"] == pytest.approx(want.rw_ratio, rel=1e-12)
    assert out["rw_ratio"] == pytest.approx(0.898, rel=0.003)  # fully worn (Eq. 4.37)
    assert out["law"] == "calibrated"
    bad = _traction("estimate", "--omega2", "500", "--omega3", "400")
    assert bad.returncode == 2 and "omega2 = 500.0 rad/s must be below omega3" in bad.stderr


def test_estimate_by_the_literal_law() -> None:
    """``--law literal``: Eq. 4.55-4.56 as written, the same J_t and model."""
    from traction_estimator.estimation import EstimationLaw

    args = ("estimate", "--drivetrain", "branched", "--omega2", "194.23", "--omega3", "512.56", "--json")
    res = _traction(*args, "--law", "literal")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    want = load_design_stage("branched").estimate(194.23, 512.56, EstimationLaw.LITERAL)
    assert out["law"] == "literal" and out["cr_ratio"] == pytest.approx(want.cr_ratio, rel=1e-12)
    assert out["rw_ratio"] == pytest.approx(want.rw_ratio, rel=1e-12) and out["rw_ratio"] < 0.86
    bad = _traction(*args, "--law", "seed")
    assert bad.returncode == 2 and "invalid choice: 'seed'" in bad.stderr


def _feedback_bag(bag: Path, run: dict[str, np.ndarray]) -> None:
    """A bag of ``/axle1/drive/feedback`` from a closed-loop run."""
    from rclpy.serialization import serialize_message
    from traction_msgs.msg import DriveFeedback

    with BagWriter(bag) as w:
        w.add_topic("/axle1/drive/feedback", "traction_msgs/msg/DriveFeedback")
        for k, (speed, te) in enumerate(zip(run["w1_meas"], run["te_est"], strict=True)):
            msg = DriveFeedback(step=k, motor_speed_rad_s=float(speed), electromagnetic_torque_nm=float(te))
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
            w.write("/axle1/drive/feedback", serialize_message(msg), k * 1_000_000)


def test_identify_reads_a_recorded_bag(tmp_path: Path) -> None:
    segs = AdhesionProfile.constant(AdhesionCondition.CURVE_I).segments
    profile = AdhesionProfile(segs, fluctuation_std=0.1, fluctuation_time_constant_s=0.002)
    run = run_pi(
        PlantConfig(load_drivetrain("branched", 0.898, 2.25), adhesion=profile), 17.0, ramp_hold(0.75), kp=700.0
    )
    bag = tmp_path / "nid.mcap"
    _feedback_bag(bag, run)
    res = _traction("identify", str(bag), "--start-s", "1", "--drivetrain", "branched", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    want = natural_identification(np.asarray(run["w1_meas"][1000:]), 1e-3)
    assert out["omega2_rad_s"] == pytest.approx(want.omega2_rad_s, rel=1e-9)
    assert out["omega3_rad_s"] == pytest.approx(want.omega3_rad_s, rel=1e-9)
    assert out["topic"] == "/axle1/drive/feedback" and out["step_gaps"] == 0
    assert out["dt_s"] == pytest.approx(1e-3)
    assert out["rw_ratio"] == pytest.approx(0.898, rel=0.01)
    # each frequency with its uncertainty, carried into the wear estimate
    assert out["f2_sigma_hz"] == pytest.approx(want.sigma_rad_s[0] / (2 * np.pi), rel=1e-6)
    assert 0 < out["f2_sigma_hz"] < 1.0 and 0 < out["f3_sigma_hz"] < 1.0
    assert 0 < out["cr_ratio_sigma"] < 0.5 and 0 < out["rw_ratio_sigma"] < 0.05
    text = _traction("identify", str(bag), "--start-s", "1", "--drivetrain", "branched")
    assert text.returncode == 0 and "rad/s (" in text.stdout and "+- " in text.stdout and "1 sigma" in text.stdout
    # a bag without feedback, and a missing one, are clear errors
    empty = tmp_path / "empty.mcap"
    with BagWriter(empty) as w:
        w.add_topic("/plant/state", "traction_msgs/msg/DriveTrainState")
    res = _traction("identify", str(empty))
    assert res.returncode == 2 and "no DriveFeedback" in res.stderr
    res = _traction("identify", str(tmp_path / "missing.mcap"))
    assert res.returncode == 2 and "does not exist" in res.stderr
    # windows are validated against the record and the frequency resolution they give
    res = _traction("identify", str(bag), "--start-s", "50")
    assert (
        res.returncode == 2 and "--start-s 50 is outside the record: /axle1/drive/feedback covers 17.00 s" in res.stderr
    )
    res = _traction("identify", str(bag), "--start-s", "1", "--duration-s", "0.5")
    assert res.returncode == 2 and "window of 0.50 s is too short" in res.stderr and "at least 2 s" in res.stderr


def test_identify_averages_several_events_and_removes_the_calibrated_bias(tmp_path: Path) -> None:
    """Several bags are several vibration events, one identification over their averaged
    spectra; ``--calibration`` removes the identification run's bias before the estimate."""
    from traction_estimator.identification_calibration import load_identification_calibration

    cal = load_identification_calibration("branched")
    segs = AdhesionProfile.constant(AdhesionCondition.CURVE_I).segments
    profile = AdhesionProfile(segs, fluctuation_std=0.1, fluctuation_time_constant_s=0.002)
    params = load_drivetrain("branched", 0.949, 1.625)
    bags, speeds = [], []
    for seed in (0, 1):
        run = run_pi(PlantConfig(params, adhesion=profile, seed=seed), 9.0, ramp_hold(0.75), kp=cal.run.kp_nms_per_rad)
        bags.append(tmp_path / f"event{seed}.mcap")
        _feedback_bag(bags[-1], run)
        speeds.append(np.asarray(run["w1_meas"][1000:]))
    args = ("identify", *map(str, bags), "--start-s", "1", "--drivetrain", "branched")
    res = _traction(*args, "--calibration", "branched", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    # the bag's own period (1e-3 to the last bits of the stamps): a period 1e-15 off moves the resonance
    # fit's window edge by a bin
    want = natural_identification(speeds, out["dt_s"])
    assert out["records"] == 2 and out["samples"] == 16000
    assert out["omega2_rad_s"] == pytest.approx(want.omega2_rad_s, rel=1e-9)
    stage = load_design_stage("branched")
    w2, w3 = cal.correct(want.omega2_rad_s, want.omega3_rad_s, stage)
    assert out["omega2_corrected_rad_s"] == pytest.approx(w2, rel=1e-9)
    assert out["omega3_corrected_rad_s"] == pytest.approx(w3, rel=1e-9)
    assert out["cr_ratio"] == pytest.approx(stage.estimate(w2, w3).cr_ratio, rel=1e-9)
    assert out["calibration"] == "branched" and out["calibration_kp_nms_per_rad"] == cal.run.kp_nms_per_rad
    plain = json.loads(_traction(*args, "--json").stdout)
    assert plain["omega2_rad_s"] == out["omega2_rad_s"] and "omega2_corrected_rad_s" not in plain
    text = _traction(*args, "--calibration", "branched")
    assert text.returncode == 0 and "in 2 records of 8000 each" in text.stdout
    assert "corrected for the identification run's bias" in text.stdout
    bad = _traction("identify", str(bags[0]), "--calibration", "branched")
    assert bad.returncode == 2 and "--calibration branched needs --drivetrain" in bad.stderr
    bad = _traction(*args, "--calibration", "nosuch")
    assert bad.returncode == 2 and "nosuch" in bad.stderr


def test_an_estimate_outside_the_fitted_wear_range_says_it_is_an_extrapolation() -> None:
    """``traction estimate`` extrapolated silently (curved-tooth at the seed's locomotive
    frequencies 157.4 / 445.4 rad/s gave r_w' 0.985). A drive the full model puts inside the wear grid is not
    flagged; one worn past it (r_w' 0.85) is, naming the range."""
    from traction_estimator.reduced_model import full_model_reference
    from traction_plant.drivetrain import DriveTrain

    stage = load_design_stage("branched")
    inside = full_model_reference(DriveTrain(load_drivetrain("branched", 0.95, 1.5)))
    assert stage.extrapolation(inside.omega2_rad_s, inside.omega3_rad_s) is None
    worn = full_model_reference(DriveTrain(load_drivetrain("branched", 0.85, 1.0)))
    why = stage.extrapolation(worn.omega2_rad_s, worn.omega3_rad_s)
    assert (
        why is not None
        and "omega3 = 559.3 rad/s is outside" in why
        and "fitted over r_w' 0.898..1.0, c_r' 1.0..2.25" in why
    )
    res = _traction(
        "estimate", "--drivetrain", "unbranched_curved_tooth", "--omega2", "157.4", "--omega3", "445.4", "--json"
    )
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert (
        out["extrapolated"] is True
        and "omega2 = 157.4 rad/s is outside the fitted 197.2..220.0 rad/s" in out["warning"]
    )
    assert "traction estimate: warning: unbranched_curved_tooth" in res.stderr and "(no rubber joints)" in res.stderr
    ok = _traction("estimate", "--drivetrain", "branched", "--omega2", "150", "--omega3", "450", "--json")
    assert ok.returncode == 0 and json.loads(ok.stdout)["extrapolated"] is False and "warning" not in ok.stderr


def _sine_bag(bag: Path, modes_rad_s: tuple[float, ...], seconds: float = 8.0) -> Path:
    """A feedback bag whose motor speed rings at the given frequencies over white noise (seed 0)."""
    t = np.arange(round(seconds * 1000)) * 1e-3
    rng = np.random.default_rng(0)
    speed = 40.0 + rng.normal(0.0, 0.02, t.size) + sum(0.5 * np.sin(w * t) for w in modes_rad_s)
    _feedback_bag(bag, {"w1_meas": speed, "te_est": np.zeros(t.size)})
    return bag


@pytest.mark.parametrize("value", ["0", "-5", "inf", "nan"])
def test_identify_refuses_a_window_that_is_not_positive_and_finite(tmp_path: Path, value: str) -> None:
    """``--duration-s 0``, ``-5`` and ``inf`` analysed the whole record in silence."""
    bag = _sine_bag(tmp_path / "s.mcap", (138.0, 515.0))
    res = _traction("identify", str(bag), "--duration-s", value)
    assert res.returncode == 2, res.stdout
    assert f"--duration-s {float(value):g} must be a positive, finite number of seconds" in res.stderr


def test_identify_refuses_a_mode_that_no_wear_explains(tmp_path: Path) -> None:
    """A record ringing at 410 and 600 rad/s (the wheelset mode taken for omega2) gave c_r' 108.7 and r_w'
    0.776 with exit 0; it is refused with exit 2 and why. Without --drivetrain it is only an identification."""
    bag = _sine_bag(tmp_path / "s.mcap", (410.0, 600.0))
    res = _traction("identify", str(bag), "--drivetrain", "branched")
    assert res.returncode == 2, res.stdout
    line = res.stderr.strip().splitlines()[-1]
    assert line.startswith("traction identify: error: branched: identified omega2 = 41"), line
    assert "another mode, not wear" in line
    assert _traction("identify", str(bag)).returncode == 0


def test_an_impossible_stiffness_or_wheel_is_refused_and_a_plausible_one_passes() -> None:
    """c_r' <= 0 and r_w' outside what a wheel can be are refused even with both modes in range; the design
    stage's own frequencies at a worn state pass."""
    from traction_bringup.cli._common import impossible_estimate
    from traction_estimator.estimation import EstimationLaw
    from traction_estimator.reduced_model import full_model_reference
    from traction_plant.drivetrain import DriveTrain

    stage = load_design_stage("branched")
    ref = full_model_reference(DriveTrain(load_drivetrain("branched", 0.949, 1.5)))
    assert impossible_estimate(stage, ref.omega2_rad_s, ref.omega3_rad_s, EstimationLaw.CALIBRATED) is None
    box = stage.fitted_range_rad_s()
    assert box is not None
    (lo2, hi2), (lo3, hi3) = box
    found = {"c_r'": False, "r_w'": False}
    for w2 in np.linspace(0.8 * lo2, 1.2 * hi2, 21):
        for w3 in np.linspace(0.8 * lo3, 1.2 * hi3, 21):
            est = stage.estimate(w2, w3, EstimationLaw.CALIBRATED)
            why = impossible_estimate(stage, w2, w3, EstimationLaw.CALIBRATED)
            if est.cr_ratio <= 0:
                assert why is not None and "is not a stiffness ratio" in why, (w2, w3, why)
                found["c_r'"] = True
            elif not 0.85 <= est.rw_ratio <= 1.02:
                assert why is not None and "is no wheel of this drive" in why, (w2, w3, why)
                found["r_w'"] = True
            else:
                assert why is None, (w2, w3, why)
    assert all(found.values()), found
