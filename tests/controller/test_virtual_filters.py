"""Virtual filters (Sec. 6.5): the resonant filter, runtime = linear form, blending, tunings, state machine."""

from __future__ import annotations

import cmath
import math
from pathlib import Path

import numpy as np
import pytest

from tests._support.limit_targets import assert_limits_agree, damping_limit_json
from traction_contract.errors import ParameterError
from traction_controller.controller_design import build_core
from traction_controller.core import Scheme, State
from traction_controller.design.virtual_filters import mode_decay_1_s
from traction_controller.linear_analysis import damping_limit, linear_plant, noise_torque_rms, spectral_radius
from traction_controller.observer_absorber import ObserverAbsorberController, load_observer_absorber
from traction_controller.speed import PIParameters
from traction_controller.tuning import design_model_for, load_tuning
from traction_controller.virtual_filters import (
    FILTER_DIR,
    WASHOUT_RAD_S,
    FloatArray,
    ResonantFilter,
    VirtualFilterController,
    VirtualFilterTuning,
    load_virtual_filters,
)
from traction_plant.adhesion import AdhesionCurve
from traction_plant.components import AdhesionProfile, AdhesionSegment
from traction_plant.drivetrain import DriveTrain
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import PlantConfig, Simulator

DRIVES = ("branched", "unbranched_curved_tooth")


def test_resonant_filter_is_a_phase_shifted_damper_at_its_centre() -> None:
    f = ResonantFilter(gain_nms_per_rad=1200.0, phase_rad=-0.5, frequency_rad_s=420.0, damping_ratio=0.06)
    at = f.response(1j * 420.0)
    washout = 420j / (420j + WASHOUT_RAD_S)
    assert f.resonance_damping_nms_per_rad == 1200.0 / (2 * 0.06)
    assert abs(at) == pytest.approx(f.resonance_damping_nms_per_rad * abs(washout), rel=1e-12)
    assert cmath.phase(at) == pytest.approx(0.5 + cmath.phase(washout), abs=1e-12)  # a lead of -theta (+1.4 deg)
    assert f.response(0.0) == 0.0  # the washout: no proportional speed gain of its own at DC
    assert abs(f.response(1j * 4200.0)) < 0.05 * abs(at)  # strictly proper: fades above
    ad, bd, cd, dd = f.discrete(1e-3)  # Tustin agrees with F(s) well below the Nyquist rate
    z = cmath.exp(1j * 20.0 * 1e-3)
    hd = complex(cd @ np.linalg.solve(z * np.eye(ad.shape[0]) - ad, bd) + dd)
    assert hd == pytest.approx(f.response(1j * 20.0), rel=1e-3)
    assert abs(complex(cd @ np.linalg.solve(np.eye(ad.shape[0]) - ad, bd) + dd)) < 1e-9  # z = 1: zero at DC too
    with pytest.raises(ParameterError, match=r"ResonantFilter\.damping_ratio"):
        ResonantFilter(1.0, 0.0, 100.0, 0.0)


def _tuning(blend_s: float = 0.05) -> VirtualFilterTuning:
    t = load_virtual_filters("unbranched_curved_tooth")
    return VirtualFilterTuning(t.drivetrain, t.yellow, t.green, blend_s=blend_s)


@pytest.mark.parametrize("name", DRIVES)
def test_yellow_filter_takes_the_drive_onto_the_falling_branch(name: str) -> None:
    """Start-up on a -0.10 s/m curve: the slip reaches the demanded 0.75 m/s with the yellow filter on.

    Without the washout the filter's DC gain capped T* below the adhesion maximum and the slip stuck at
    0.07 m/s (virtual_filters module docstring).
    """
    params = load_drivetrain(name)
    ctrl = VirtualFilterController(load_virtual_filters(name))
    ctrl.weights = [0.0, 1.0]
    ctrl.apply(green=0.0, yellow=1.0)
    curve = AdhesionCurve.from_falling_gradient(-0.10, at_slip_m_s=0.75)
    sim = Simulator(PlantConfig(params, adhesion=AdhesionProfile(segments=(AdhesionSegment(0.0, curve, curve),))))
    gear, rw = DriveTrain(params).gear_ratio(), params.wheel_radius_m
    slip = []
    for k in range(2500):
        o = sim.outputs()
        ref = (o.train_speed_m_s + 0.75 * min(1.0, k * 1e-3 / 0.3)) / rw * gear
        sim.advance(ctrl.step(ref, o.measured_motor_speed_rad_s, o.estimated_torque_nm))
        slip.append(o.indirect_wheel_slip_m_s)
    settled = float(np.mean(slip[-300:]))
    print(f"\n{name}: yellow filter, slip after 2.2-2.5 s {settled:.3f} m/s (demand 0.75)")
    assert settled == pytest.approx(0.75, abs=0.02)


@pytest.mark.parametrize(("green", "yellow"), [(1.0, 0.0), (0.0, 1.0), (0.4, 0.6)])
def test_runtime_controller_equals_its_linear_form(green: float, yellow: float) -> None:
    ctrl = VirtualFilterController(_tuning(blend_s=0.0))
    ctrl.apply(green, yellow)
    lin = ctrl.linear(green, yellow)
    rng = np.random.default_rng(3)
    w = rng.normal(0.0, 0.4, 300)
    x = np.zeros(lin.a.shape[0])
    for k in range(300):
        y = np.array([w[k], 0.0])
        expected = float(lin.c @ x + lin.d @ y)
        x = lin.a @ x + lin.b @ y
        assert ctrl.step(0.0, w[k], 0.0) == pytest.approx(expected, rel=1e-9, abs=1e-6)


def _absorber_yellow() -> tuple[VirtualFilterController, ObserverAbsorberController]:
    """The scheme's controller: yellow = the virtual absorber on the observer; and that absorber alone."""
    params = load_drivetrain("unbranched_curved_tooth")
    model = design_model_for(params)
    tuning = load_observer_absorber(params.name)
    ctrl = VirtualFilterController(_tuning(blend_s=0.0), absorber=ObserverAbsorberController(tuning, model))
    return ctrl, ObserverAbsorberController(tuning, model)


def _inputs(n: int = 300) -> tuple[FloatArray, FloatArray]:
    rng = np.random.default_rng(5)
    return (
        np.concatenate([[0.0], 0.5 * rng.standard_normal(n)]),
        np.concatenate([[0.0], 300.0 * rng.standard_normal(n)]),
    )


def test_yellow_channel_is_the_virtual_absorber() -> None:
    """Yellow on, green off: step by step the same T* as the virtual absorber scheme (standard PI + absorber)."""
    ctrl, absorber = _absorber_yellow()
    ctrl.apply(green=0.0, yellow=1.0)
    w, te = _inputs()
    for k in range(w.size):
        want = absorber.step(300.0, 300.0 + float(w[k]), 5000.0 + float(te[k]))
        assert ctrl.step(300.0, 300.0 + float(w[k]), 5000.0 + float(te[k])) == pytest.approx(want, rel=1e-12), k


@pytest.mark.parametrize(("green", "yellow"), [(1.0, 0.0), (0.0, 1.0), (0.4, 0.6)])
def test_absorber_yellow_runtime_equals_its_linear_form(green: float, yellow: float) -> None:
    ctrl, _ = _absorber_yellow()
    ctrl.apply(green, yellow)
    lin = ctrl.linear(green, yellow)
    w, te = _inputs()
    x = np.zeros(lin.a.shape[0])
    for k in range(w.size):
        y = np.array([w[k], te[k]])
        expected = float(lin.c @ x + lin.d @ y)
        x = lin.a @ x + lin.b @ y
        assert ctrl.step(0.0, float(w[k]), float(te[k])) == pytest.approx(expected, rel=1e-9, abs=1e-6), k


def test_absorber_yellow_closed_loop_has_the_absorber_limit() -> None:
    """In PROCEED WITH CAUTION the loop is the virtual absorber's: same linear limit, same noise."""
    params = load_drivetrain("unbranched_curved_tooth")
    ctrl, absorber = _absorber_yellow()
    lin = ctrl.linear(green=0.0, yellow=1.0)
    t = load_observer_absorber(params.name)
    assert damping_limit(params, lin, tolerance_s_m=5e-4) == pytest.approx(t.linear_limit_s_per_m, abs=1e-3)
    assert noise_torque_rms(params, lin) == pytest.approx(noise_torque_rms(params, absorber.linear()), rel=1e-9)


def test_blending_ramps_the_weights_and_switching_is_immediate() -> None:
    ctrl = VirtualFilterController(_tuning(blend_s=0.05))
    ctrl.apply(green=0.0, yellow=1.0)
    seen = []
    for _ in range(60):
        ctrl.step(100.0, 100.0, 0.0)
        seen.append(list(ctrl.weights))
    assert seen[24] == pytest.approx([0.5, 0.5], abs=0.021) and seen[-1] == [0.0, 1.0]
    sw = VirtualFilterController(_tuning(blend_s=0.0))
    sw.apply(green=0.0, yellow=1.0)
    sw.step(100.0, 100.0, 0.0)
    assert sw.weights == [0.0, 1.0]


@pytest.mark.parametrize("name", DRIVES)
def test_shipped_tunings_reproduce_their_figures(name: str) -> None:
    """The files are current: limit, noise and green decay recomputed from the stored filters."""
    params = load_drivetrain(name)
    t = load_virtual_filters(name)
    ctrl = VirtualFilterController(t)
    yellow = ctrl.linear(green=0.0, yellow=1.0)
    assert damping_limit(params, yellow) == pytest.approx(t.linear_limit_s_per_m, abs=1e-3)
    assert noise_torque_rms(params, yellow) == pytest.approx(t.noise_torque_rms_nm, rel=1e-3)
    assert t.noise_torque_rms_nm <= t.noise_limit_nm
    margin = damping_limit(params, yellow, margin_1_s=t.margin_1_s)
    assert margin == pytest.approx(t.margin_limit_s_per_m, abs=1e-3)
    if t.margin_1_s > 0:  # the margin holds: every pole decays at >= margin down to that gradient, not beyond
        plant = linear_plant(params, margin + 0.002)
        assert spectral_radius(plant, yellow) < math.exp(-t.margin_1_s * 1e-3)
        assert spectral_radius(linear_plant(params, margin - 0.002), yellow) >= math.exp(-t.margin_1_s * 1e-3)
    assert mode_decay_1_s(params, ctrl.linear(green=1.0, yellow=0.0), 1) == pytest.approx(t.green_decay_1_s, rel=1e-3)
    assert t.green_decay_1_s > 2 * t.standard_green_decay_1_s  # green: virtual protection of mode 2
    print(
        f"\n{name}: yellow {t.linear_limit_s_per_m:+.4f} s/m, {t.noise_torque_rms_nm:.0f} N*m; "
        f"green mode-2 decay {t.green_decay_1_s:.1f} 1/s (PI {t.standard_green_decay_1_s:.1f})"
    )


def test_yellow_filter_beats_the_targets_on_the_stiff_drive() -> None:
    """<= -0.12 s/m on the highly-stiff drive, with less noise than modal state control."""
    t = load_virtual_filters("unbranched_curved_tooth")
    modal = load_tuning("unbranched_curved_tooth")
    assert t.linear_limit_s_per_m <= -0.12
    assert t.noise_torque_rms_nm < modal.noise_torque_rms_nm
    assert t.noise_torque_rms_nm <= 0.05 * PIParameters().torque_limit_nm


def test_bad_tuning_files_are_refused_with_the_field(tmp_path: Path) -> None:
    text = (FILTER_DIR / "branched.yaml").read_text(encoding="utf-8")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("damping_ratio:", "dampingratio:", 1), encoding="utf-8")
    with pytest.raises(ParameterError, match=r"bad\.yaml.*dampingratio"):
        load_virtual_filters(bad)
    with pytest.raises(ParameterError, match=r"no virtual-filter tuning 'tram'.*branched"):
        load_virtual_filters("tram")


def test_state_machine_applies_green_in_go_and_yellow_otherwise() -> None:
    core = build_core(Scheme.VIRTUAL_FILTERS, PIParameters(), "unbranched_curved_tooth")
    assert core.filters is not None
    for k in range(20):
        core.step(k, 300.0, 300.0, 5000.0)
    assert core.state is State.GO and core.filters.targets == [1.0, 0.0]
    core._go(State.PROCEED_WITH_CAUTION, "test: slip-stick arising", 20)
    core.step(20, 300.0, 300.0, 5000.0)
    assert core.filters.targets == [0.0, 1.0]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["branched", "unbranched_curved_tooth"])
@pytest.mark.parametrize("scheme", ["virtual_filters", "virtual_filters_resonant"])
def test_damping_limit_two_ways(name: str, scheme: str) -> None:
    """The yellow filter pair: linearised and nonlinear limits <= -0.12 s/m, below modal state's noise (item 7).

    ``virtual_filters`` (the scheme): yellow = the virtual absorber on the observer, so a large event with the
    plant's encoder meets the target too. ``virtual_filters_resonant``: the resonant speed filter of the tuning
    file, tuned with a 2 1/s decay margin on the curved-tooth drive (``tools/tune_virtual_filters.py``; without
    it the linear limit was -0.141 s/m but the nonlinear -0.09 s/m); it has no large-event target.
    """
    out = damping_limit_json(name, scheme)
    assert_limits_agree(out, -0.12, encoder_target=scheme == "virtual_filters")
    assert out["noise_torque_rms_nm"] < load_tuning(name).noise_torque_rms_nm  # less noise than modal state
