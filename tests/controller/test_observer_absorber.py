"""The virtual absorber on the observer's indirect-driven wheel: modal gain, absorber filter, runtime form,
the stored tunings, the core's re-tuning and the damping limits two ways."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.linalg

from tests._support.limit_targets import assert_limits_agree, damping_limit_json
from traction_contract.errors import ParameterError
from traction_controller.controller_design import build_core, design_model_at_wear
from traction_controller.core import Scheme
from traction_controller.linear_analysis import damping_limit, linear_plant, noise_torque_rms, spectral_radius
from traction_controller.observer_absorber import (
    ObserverAbsorberController,
    load_observer_absorber,
    modal_gain,
)
from traction_controller.speed import PIParameters
from traction_controller.tuning import design_model_for, load_tuning
from traction_estimator.reduced_model import ThreeInertiaModel
from traction_plant.params_io import load_drivetrain

DRIVES = ("branched", "unbranched_curved_tooth")


@pytest.fixture(scope="module")
def curved_model() -> ThreeInertiaModel:
    return design_model_for(load_drivetrain("unbranched_curved_tooth"))


def test_modal_gain_is_the_mode_shape_ratio_of_the_mass_stiffness_problem(curved_model: ThreeInertiaModel) -> None:
    """phi3/phi1 of the wheelset mode, against scipy.linalg.eigh of K phi = w^2 M phi (angles, not the state space)."""
    m = curved_model
    mass = np.diag([m.j1_kgm2, m.j2_kgm2, m.j3_kgm2])
    c1, c2 = m.c1_nm_per_rad, m.c2_nm_per_rad
    stiff = np.array([[c1, -c1, 0.0], [-c1, c1 + c2, -c2], [0.0, -c2, c2]])
    w2, vecs = scipy.linalg.eigh(stiff, mass)
    phi = vecs[:, int(np.argmax(w2))]  # the highest mode: wheelset torsion
    assert math.sqrt(float(np.max(w2))) == pytest.approx(m.natural_frequencies_rad_s()[1], rel=1e-9)
    assert modal_gain(m) == pytest.approx(phi[2] / phi[0], rel=1e-9)
    with pytest.raises(ParameterError, match="node of the wheelset mode"):
        # a motor so heavy that it stands still in the mode
        modal_gain(ThreeInertiaModel(1e12, m.c1_nm_per_rad, m.j2_kgm2, m.c2_nm_per_rad, m.j3_kgm2, m.gear_ratio))


def test_absorber_filter_is_the_mechanical_absorbers_impedance(curved_model: ThreeInertiaModel) -> None:
    """T_a / omega3 of the discrete absorber = J_a s (c_a + d_a s) / (J_a s^2 + d_a s + c_a) (Sec. 6.4.1)."""
    ctrl = ObserverAbsorberController(load_observer_absorber("unbranched_curved_tooth"), curved_model)
    ab = ctrl.absorber
    dt = ctrl.pi_params.dt_s
    for w in (50.0, 200.0, 400.0, 430.0, 600.0):
        s = 1j * w
        analytic = (
            ab.inertia_kgm2
            * s
            * (ab.stiffness_nm_per_rad + ab.damping_nms_per_rad * s)
            / (ab.inertia_kgm2 * s * s + ab.damping_nms_per_rad * s + ab.stiffness_nm_per_rad)
        )
        z = np.exp(1j * w * dt)
        wd = 2.0 / dt * math.tan(w * dt / 2.0)  # Tustin maps the analogue frequency wd onto w
        sd = 1j * wd
        analytic_warped = (
            ab.inertia_kgm2
            * sd
            * (ab.stiffness_nm_per_rad + ab.damping_nms_per_rad * sd)
            / (ab.inertia_kgm2 * sd * sd + ab.damping_nms_per_rad * sd + ab.stiffness_nm_per_rad)
        )
        discrete = ctrl._cd @ np.linalg.solve(z * np.eye(2) - ctrl._ad, ctrl._bd) + ctrl._dd
        assert discrete == pytest.approx(analytic_warped, rel=1e-9)
        assert abs(discrete - analytic) <= 0.15 * abs(analytic)  # frequency warping at 1 kHz only


def test_runtime_controller_equals_its_linear_form(curved_model: ThreeInertiaModel) -> None:
    tuning = load_observer_absorber("unbranched_curved_tooth")
    ctrl = ObserverAbsorberController(tuning, curved_model)
    ctrl.kappa = 0.7
    lin = ctrl.linear()
    rng = np.random.default_rng(3)
    w = np.concatenate([[0.0], 0.5 * rng.standard_normal(300)])
    te = np.concatenate([[0.0], 300.0 * rng.standard_normal(300)])
    x = np.zeros(lin.a.shape[0])
    for k in range(w.size):
        y = np.array([w[k], te[k]])
        ref = float(lin.c @ x + lin.d @ y)
        x = lin.a @ x + lin.b @ y
        assert ctrl.step(0.0, float(w[k]), float(te[k])) == pytest.approx(ref, rel=1e-9, abs=1e-6)
    with pytest.raises(ParameterError, match="motor_speed_rad_s"):
        ctrl.step(0.0, float("nan"), 0.0)


@pytest.mark.parametrize("name", DRIVES)
def test_stored_tunings_reproduce_their_figures(name: str) -> None:
    """The files are current; the absorber makes less encoder noise than modal state control (Sec. 6.6.1)."""
    params = load_drivetrain(name)
    t = load_observer_absorber(name)
    lin = ObserverAbsorberController(t, design_model_for(params)).linear()
    assert spectral_radius(linear_plant(params, 0.0), lin) < math.exp(-2e-3)
    assert damping_limit(params, lin, tolerance_s_m=5e-4) == pytest.approx(t.linear_limit_s_per_m, abs=1e-3)
    margin = damping_limit(params, lin, tolerance_s_m=5e-4, margin_1_s=t.margin_1_s)
    assert margin == pytest.approx(t.margin_limit_s_per_m, abs=1e-3)
    noise = noise_torque_rms(params, lin)
    assert noise == pytest.approx(t.noise_torque_rms_nm, rel=1e-3)
    modal = load_tuning(name)
    assert noise < modal.noise_torque_rms_nm
    print(
        f"\n{name}: virtual absorber linear {t.linear_limit_s_per_m:+.4f} s/m, with {t.margin_1_s:g} 1/s margin "
        f"{t.margin_limit_s_per_m:+.4f} s/m, noise {noise:.0f} N*m (modal state {modal.noise_torque_rms_nm:.0f})"
    )
    assert t.linear_limit_s_per_m <= -0.12


def test_bad_tuning_files_are_refused_with_the_field(tmp_path: Path) -> None:
    good = load_observer_absorber("branched")
    bad = tmp_path / "bad.yaml"
    bad.write_text(good.to_yaml().replace(f"mass_ratio: {good.mass_ratio}", "mass_ratio: -1.0"), encoding="utf-8")
    with pytest.raises(ParameterError, match=r"bad.yaml: ObserverAbsorberTuning.mass_ratio must be in"):
        load_observer_absorber(bad)
    bad.write_text(good.to_yaml() + "colour: yellow\n", encoding="utf-8")
    with pytest.raises(ParameterError, match=r"unknown \['colour'\]"):
        load_observer_absorber(bad)
    bad.write_text("schema_version: 1\nmass_ratio: [\n", encoding="utf-8")
    with pytest.raises(ParameterError, match="not valid YAML"):
        load_observer_absorber(bad)
    with pytest.raises(ParameterError, match="no file"):
        load_observer_absorber("no_such_drive")
    with pytest.raises(ParameterError, match="observer_zeta"):
        dataclasses.replace(good, observer_zeta=1.5)


def test_core_adapts_the_absorber_to_a_new_reduced_model_bumplessly(curved_model: ThreeInertiaModel) -> None:
    """What the node does on estimator/reduced_model: re-tune, no torque step beyond one step's change."""
    core = build_core(Scheme.VIRTUAL_ABSORBER, PIParameters(), "unbranched_curved_tooth")
    w = 300.0
    out = [core.step(k, w + 0.2, w + 0.05 * np.sin(0.4 * k), 5000.0) for k in range(300)]
    steady_change = max(abs(b - a) for a, b in zip(out[-50:-1], out[-49:], strict=True))
    worn = ThreeInertiaModel(
        curved_model.j1_kgm2,
        curved_model.c1_nm_per_rad,
        curved_model.j2_kgm2 * 0.93,
        curved_model.c2_nm_per_rad * 1.02,
        curved_model.j3_kgm2 * 0.93,
        curved_model.gear_ratio,
    )
    note = core.adapt(worn)
    assert "re-tuned" in note and core.absorber is not None
    t = load_observer_absorber("unbranched_curved_tooth")
    assert core.absorber.absorber == t.absorber(worn)
    assert core.absorber.gain == pytest.approx(t.modal_gain_scale * modal_gain(worn))
    assert core.observer is core.absorber.observer  # the front end reads the re-tuned observer
    assert core.absorber.absorber.frequency_rad_s > t.absorber(curved_model).frequency_rad_s  # lighter wheels
    after = core.step(300, w + 0.2, w + 0.05 * np.sin(0.4 * 300), 5000.0)
    assert abs(after - out[-1]) <= 2 * steady_change + 1.0
    modal = build_core(Scheme.MODAL_STATE, PIParameters(), "unbranched_curved_tooth")
    assert "design stage kept" in modal.adapt(worn)


def _estimator_start_up_record(name: str) -> Any:
    """What the estimator node publishes first on estimator/reduced_model (its design stage, new condition)."""
    from traction_estimator.core import VirtualSensorCore
    from traction_estimator.estimation import load_design_stage

    return VirtualSensorCore(load_design_stage(name)).record


@pytest.mark.parametrize("name", DRIVES)
def test_the_estimator_start_up_message_gives_the_design_model(name: str) -> None:
    """The controller takes the wear estimate, not the estimator's five parameters (another reduction)."""
    rec = _estimator_start_up_record(name)
    design = design_model_for(load_drivetrain(name))
    mine = design_model_at_wear(name, rec.estimate.rw_ratio, rec.estimate.cr_ratio)
    assert mine == design  # new condition: exactly the design stage's model
    est = rec.model  # same frequencies and total inertia, other mode shapes
    assert est.natural_frequencies_rad_s() == pytest.approx(design.natural_frequencies_rad_s(), rel=1e-6)
    assert est.j1_kgm2 + est.j2_kgm2 + est.j3_kgm2 == pytest.approx(
        design.j1_kgm2 + design.j2_kgm2 + design.j3_kgm2,
        rel=2e-3,  # J_t estimated: 0.05 % off
    )
    # another reduction: the parameters differ by more than 10 % (branched J3 95 against 199 kg*m^2; curved-tooth,
    # whose estimate reads omega3 on the wear curve, J2 123 against 139 and c2 8.7 against 9.9 MN*m/rad)
    pairs = [(est.j1_kgm2, design.j1_kgm2), (est.j2_kgm2, design.j2_kgm2), (est.j3_kgm2, design.j3_kgm2)]
    pairs += [(est.c1_nm_per_rad, design.c1_nm_per_rad), (est.c2_nm_per_rad, design.c2_nm_per_rad)]
    assert max(abs(a / b - 1.0) for a, b in pairs) > 0.1


def test_wear_estimates_are_rounded_clipped_or_refused() -> None:
    params = load_drivetrain("unbranched_curved_tooth")
    worn = design_model_at_wear(params.name, 0.9504, 1.0)
    assert worn == design_model_for(params.with_wear(0.95, 1.0))  # r_w' on a 0.001 grid
    assert design_model_at_wear(params.name, 1.004, 0.996) == design_model_for(params)  # noise past new: new
    with pytest.raises(ParameterError, match="wheel_radius_ratio"):
        design_model_at_wear(params.name, 1.2, 1.0)
    with pytest.raises(ParameterError, match="rubber_stiffness_ratio = nan"):
        design_model_at_wear(params.name, 1.0, math.nan)


def _fig3_6_peak_on_iii(core: Any) -> float:
    """Peak T67 envelope on curve III of the Fig. 3.6 cycle (I, then III from 4 s), curved-tooth drive."""
    from traction_controller.speed import SlipReference
    from traction_monitor.analysis import torsion_envelope
    from traction_plant.config import plant_config_from_parameters
    from traction_plant.drivetrain import DriveTrain
    from traction_plant.simulation import Simulator

    cfg, _ = plant_config_from_parameters(
        {"drivetrain": "unbranched_curved_tooth", "adhesion.conditions": ["I", "III"], "adhesion.starts": [0.0, 4.0]}
    )
    sim = Simulator(cfg)
    dt = DriveTrain(cfg.drivetrain)
    gear, rw = dt.gear_ratio(), cfg.drivetrain.wheel_radius_m
    ref = SlipReference((0.0, 0.4), (0.0, 0.75))
    t67 = np.empty(8000)
    for k in range(t67.size):
        o = sim.outputs()
        w_ref = ref.motor_speed_reference(k * cfg.dt_s, o.train_speed_m_s, rw, gear)
        sim.advance(core.step(k, w_ref, o.measured_motor_speed_rad_s, o.estimated_torque_nm))
        t67[k] = o.wheelset_shaft_torque_nm
    f3 = float(dt.modal_analysis().frequencies_hz[2])
    env = torsion_envelope(t67, (0.75 * f3, 1.25 * f3), cfg.dt_s)
    return float(env[4000:].max())


def test_adapting_to_the_estimator_parameters_would_undo_the_absorber() -> None:
    """Why the node re-derives its model: on the estimator's estimation model the absorber loses curve III."""
    name = "unbranched_curved_tooth"
    rec = _estimator_start_up_record(name)
    ours = build_core(Scheme.VIRTUAL_ABSORBER, PIParameters(), name, max_amplitude_nm=18_000.0)
    ours.adapt(design_model_at_wear(name, rec.estimate.rw_ratio, rec.estimate.cr_ratio))
    theirs = build_core(Scheme.VIRTUAL_ABSORBER, PIParameters(), name, max_amplitude_nm=18_000.0)
    theirs.adapt(rec.model)
    peak_ours, peak_theirs = _fig3_6_peak_on_iii(ours), _fig3_6_peak_on_iii(theirs)
    print(f"\ncurve III peak T67: own reduction {peak_ours / 1e3:.1f}, estimator's {peak_theirs / 1e3:.1f} kN*m")
    assert peak_ours < 15e3 < 2 * peak_ours < peak_theirs


@pytest.mark.slow
@pytest.mark.parametrize("name", DRIVES)
def test_damping_limit_two_ways(name: str) -> None:
    """<= -0.12 s/m linearised and nonlinear, within the agreement, less noise than modal state."""
    out = damping_limit_json(name, "virtual_absorber")
    assert_limits_agree(out, -0.12)
    assert out["noise_torque_rms_nm"] < load_tuning(name).noise_torque_rms_nm
