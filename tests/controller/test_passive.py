"""Passive readhesion and its advanced front end (Sec. 6.1, Fig. 6.1, Tab. 6.1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests._support.closed_loop import ramp_hold, run_pi
from traction_contract.errors import ParameterError
from traction_controller.linear_analysis import pi_controller
from traction_controller.passive import (
    FrontEndParameters,
    GradientMapping,
    PassiveParameters,
    PassiveReadhesion,
    ReadhesionFrontEnd,
    Recommendation,
    calibrate_mapping,
    mode_growth_rate_1_s,
    recommendation,
)
from traction_estimator.estimation import load_design_stage
from traction_estimator.observers import FullOrderObserver
from traction_estimator.reduced_model import full_model_reference
from traction_plant.adhesion import AdhesionCurve
from traction_plant.components import AdhesionProfile, AdhesionSegment
from traction_plant.drivetrain import DriveTrain
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import PlantConfig

BRANCHED = load_drivetrain("branched")
PI = pi_controller(2000.0, 0.05)


def test_recommendations_of_tab_6_1() -> None:
    assert recommendation(0.0, 0.02) is Recommendation.NO_ACTION
    assert recommendation(0.0, -0.05) is Recommendation.ATTENTION
    assert recommendation(100.0, 0.02) is Recommendation.TP_EVALUATION
    assert recommendation(100.0, -0.05) is Recommendation.TR_REDUCTION


def test_mapping_reproduces_the_linearised_growth_rates() -> None:
    """sigma(g) of the wheelset mode is close to a line; the line is the mapping of Fig. 6.1."""
    mp = calibrate_mapping(BRANCHED, PI)
    for g in (-0.03, -0.07, -0.11):
        sigma, f = mode_growth_rate_1_s(BRANCHED, PI, g)
        assert mp.gradient_s_m(sigma) == pytest.approx(g, abs=0.004)
        assert f == pytest.approx(65.3, rel=0.02)
    # the crossing of sigma = 0 is the standard PI's damping limit (-0.05 s/m, test_linear_analysis)
    assert mp.gradient_s_m(0.0) == pytest.approx(-0.052, abs=0.004)


def test_front_end_measures_a_known_growth_rate() -> None:
    """A synthetic growing 65 Hz vibration with sigma = 4 1/s and a noise floor."""
    mp = GradientMapping(sigma0_1_s=-5.0, slope_1_s_per_s_m=-100.0, mode_frequency_hz=65.0)
    fe = ReadhesionFrontEnd(FrontEndParameters(65.0, max_amplitude_nm=50_000.0), mp)
    rng = np.random.default_rng(0)
    t = np.arange(2500) * 1e-3
    x = 2000.0 * np.exp(4.0 * t) * np.sin(2 * math.pi * 65.0 * t) + 300.0 * rng.standard_normal(t.size)
    outs = [(fe.step(float(v)).sigma_cl_1_s, fe.out.tp_nm) for v in x]
    sig = np.array([o[0] for o in outs])
    assert np.median(sig[1000:1500]) == pytest.approx(4.0, rel=0.1)
    assert mp.gradient_s_m(4.0) == pytest.approx(-0.09)
    assert outs[-1][1] > 0.0  # beyond A_max: T_p* > 0
    with pytest.raises(ParameterError, match="finite"):
        fe.step(float("nan"))


@pytest.mark.parametrize("gradient", [-0.06, -0.09, -0.12])
def test_gradient_estimate_during_growing_events(gradient: float, capsys: pytest.CaptureFixture[str]) -> None:
    """Acceptance: the front end on the virtual T67 reads the plant's dmu/dDv within 0.015 s/m while events grow."""
    curve = AdhesionCurve.from_falling_gradient(gradient)
    cfg = PlantConfig(BRANCHED, adhesion=AdhesionProfile(segments=(AdhesionSegment(0.0, curve, curve),)))
    run = run_pi(cfg, 5.0, ramp_hold(0.75))
    ref = full_model_reference(DriveTrain(BRANCHED))
    model = load_design_stage("branched").observer_model(ref.omega2_rad_s, ref.omega3_rad_s)
    t67 = FullOrderObserver(model, 1e-3).run(run["w1_meas"], run["te_est"])[:, 3]
    mp = calibrate_mapping(BRANCHED, PI)
    fe = ReadhesionFrontEnd(FrontEndParameters(mp.mode_frequency_hz), mp)
    est = np.empty(t67.size)
    env = np.empty(t67.size)
    for k, v in enumerate(t67):
        o = fe.step(float(v))
        est[k], env[k] = o.gradient_s_m, o.envelope_nm
    t = run["t"]
    peak = float(np.max(env[t > 0.5]))
    growing = (t > 0.5) & (env > 0.05 * peak) & (env < 0.5 * peak) & (np.gradient(env) > 0)
    got = float(np.median(est[growing]))
    true = float(np.median(run["grad_i"][growing]))
    with capsys.disabled():
        print(f"\ngradient {gradient}: plant {true:+.4f}, front end {got:+.4f} s/m ({growing.sum()} samples)")
    assert growing.sum() > 100
    assert abs(got - true) <= 0.015


def test_passive_readhesion_reduces_torque_while_it_vibrates() -> None:
    pr = PassiveReadhesion(PassiveParameters(65.0))
    t = np.arange(1000) * 1e-3
    quiet = 100.0 + 0.05 * np.sin(2 * math.pi * 65 * t)
    shaking = 100.0 + 2.0 * np.sin(2 * math.pi * 65 * t)
    out = [pr.step(float(w), 8000.0) for w in shaking]
    assert out[0] == 8000.0  # nothing before the envelope passes the threshold
    assert out[-1] == pytest.approx(0.0)  # 40 kN*m/s for 0.2 s+ takes all of the 8 kN*m
    for w in quiet:
        pr.step(float(w), 8000.0)
    # released at 5 kN*m/s for 1 s, less the few envelope time constants it takes to fall below the threshold
    assert pr.reduction_nm == pytest.approx(8000.0 - 5000.0, abs=250.0)
    assert pr.reduced_nms > 0.0
