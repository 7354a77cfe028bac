"""Adhesion characteristic (Fig. 3.2) and the mechanical absorber option (Fig. 6.10)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from traction_contract.errors import ParameterError
from traction_plant.adhesion import SEED_GRADIENTS_S_M, AdhesionCondition, AdhesionCurve
from traction_plant.components import AdhesionProfile, SegmentTrigger, TrainParameters
from traction_plant.drivetrain import DriveTrain, with_mechanical_absorber
from traction_plant.params_io import load_drivetrain


@pytest.mark.parametrize("cond", list(SEED_GRADIENTS_S_M))
def test_falling_branch_gradients_of_fig_3_2(cond: AdhesionCondition) -> None:
    curve = AdhesionCurve.for_condition(cond)
    g = SEED_GRADIENTS_S_M[cond]
    slips = np.linspace(0.6, 0.9, 31)
    grads = curve.gradient(slips)
    assert np.all(np.abs(grads / g - 1) <= 0.10)
    # the gradient is the derivative of mu (checked by central differences)
    eps = 1e-6
    num = (curve.mu(slips + eps) - curve.mu(slips - eps)) / (2 * eps)
    np.testing.assert_allclose(grads, num, rtol=1e-6)


@pytest.mark.parametrize("cond", list(AdhesionCondition)[:4])
def test_shape_zero_peak_level_off(cond: AdhesionCondition) -> None:
    curve = AdhesionCurve.for_condition(cond)
    assert float(curve.mu(0.0)) == 0.0
    slip_max, mu_max = curve.peak()
    assert 0.0 < slip_max < 0.5
    assert float(curve.gradient(slip_max)) == pytest.approx(0.0, abs=1e-9)
    if cond is not AdhesionCondition.DRY:
        assert 0.25 <= mu_max <= 0.31
    # levels off: far slips change mu only little and stay positive, below the peak
    assert 0 < float(curve.mu(10.0)) < mu_max
    assert abs(float(curve.gradient(10.0))) < 0.01
    # odd in slip (braking)
    assert float(curve.mu(-0.7)) == pytest.approx(-float(curve.mu(0.7)))


def test_curves_order_and_bad_values() -> None:
    mus = [float(AdhesionCurve.for_condition(c).mu(0.75)) for c in SEED_GRADIENTS_S_M]
    assert mus[0] > mus[1] > mus[2]
    with pytest.raises(ParameterError, match=r"gradient must be in \(-0\.5, 0\) s/m, got 0\.1"):
        AdhesionCurve.from_falling_gradient(0.1)
    with pytest.raises(ParameterError, match="mu_fall"):
        AdhesionCurve(mu_rise=0.3, mu_fall=0.4)


def test_profile_switches_by_time_and_distance() -> None:
    prof = AdhesionProfile.sequence([(0.0, AdhesionCondition.CURVE_I), (3.0, AdhesionCondition.CURVE_III)])
    assert prof.segment_index(2.999, 0.0) == 0 and prof.segment_index(3.0, 0.0) == 1
    wet = AdhesionProfile.sequence(
        [
            (0.0, AdhesionCondition.DRY),
            (100.0, AdhesionCondition.CURVE_II),
            (150.0, AdhesionCondition.DRY),
        ],
        trigger=SegmentTrigger.DISTANCE,
    )
    assert [wet.segment_index(0.0, d) for d in (50, 120, 200)] == [0, 1, 2]
    with pytest.raises(ParameterError, match="sorted"):
        AdhesionProfile.sequence(
            [
                (0.0, AdhesionCondition.DRY),
                (5.0, AdhesionCondition.DRY),
                (1.0, AdhesionCondition.DRY),
            ]
        )


def test_wheel_load_eq_2_14() -> None:
    tr = TrainParameters(locomotive_mass_kg=86_000, n_axles=4)
    assert tr.wheel_load_n == pytest.approx(86_000 * 9.81 / 8)


def _mode2_crossing(p: object) -> float:
    dt = DriveTrain(p)  # type: ignore[arg-type]
    n_w = TrainParameters().wheel_load_n
    for g in np.linspace(0, -0.3, 301):
        d = dt.params.wheel_radius_m**2 * n_w * g
        ev = scipy.linalg.eigvals(dt.state_space((d, d))[0])
        if np.any(ev[ev.imag > 1.0].real > 0):  # oscillatory modes only (rigid mode: Eq. 3.1)
            return float(g)
    return -np.inf


def test_mechanical_absorber_is_tuned_and_raises_the_damping_limit() -> None:
    base = load_drivetrain("branched")
    absorbed = with_mechanical_absorber(base, inertia_ratio=0.1)
    assert absorbed.n_inertias == 11
    assert absorbed.inertias_kgm2[-1] == pytest.approx(0.1 * base.inertias_kgm2[6])
    assert absorbed.shafts[-1].name == "7-11"
    # the absorber splits the 2nd mode around its old frequency
    f_base = DriveTrain(base).modal_analysis().frequencies_hz[2]  # 65.3 Hz
    f_abs = DriveTrain(absorbed).modal_analysis().frequencies_hz
    assert np.sum((f_abs > 0.7 * f_base) & (f_abs < 1.3 * f_base)) == 2
    assert _mode2_crossing(absorbed) < _mode2_crossing(base) - 0.02
    with pytest.raises(ParameterError, match="inertia_ratio"):
        with_mechanical_absorber(base, inertia_ratio=5.0)


@pytest.mark.parametrize("gradient", [-0.03, -0.04, -0.1, -0.13, -0.14])
def test_every_campaign_gradient_is_exact_at_the_reference_slip(gradient: float) -> None:
    """The whole range of Fig. 3.10b (worst measured: -0.13 s/m) is representable."""
    curve = AdhesionCurve.from_falling_gradient(gradient)
    assert float(curve.gradient(0.75)) == pytest.approx(gradient, rel=1e-9)
    assert curve.level_off() > 0


def test_too_steep_gradient_is_refused() -> None:
    with pytest.raises(ParameterError, match=r"-0\.3 s/m is too steep"):
        AdhesionCurve.from_falling_gradient(-0.3)


def test_a_segment_can_be_given_by_its_falling_gradient() -> None:
    """``adhesion.conditions: [I, "gradient:-0.15"]``: the curve has exactly that slope at 0.75 m/s."""
    from traction_plant.config import plant_config_from_parameters

    cfg, _ = plant_config_from_parameters({"adhesion.conditions": ["I", "gradient:-0.15"], "adhesion.starts": [0, 3]})
    seg = cfg.adhesion.segments[1]
    assert seg.condition is AdhesionCondition.CUSTOM
    assert float(seg.indirect.gradient(0.75)) == pytest.approx(-0.15, rel=1e-9)
    for bad, words in (("gradient:-0.3", "too steep"), ("gradient:soft", "could not convert")):
        with pytest.raises(ParameterError, match=rf"adhesion.conditions\[1\] = '{bad}'.*{words}"):
            plant_config_from_parameters({"adhesion.conditions": ["I", bad], "adhesion.starts": [0, 3]})
