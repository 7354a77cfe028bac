"""One model, two steppers: the shared pieces checked against what they stand for."""

from __future__ import annotations

import math

import numpy as np
import pytest

from traction_plant.adhesion import AdhesionCondition, AdhesionCurve
from traction_plant.components import AdhesionProfile, SensorParameters
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import BatchSimulator, Encoder, PlantConfig, Simulator, mu_scalar

NAMED = [c for c in AdhesionCondition if c is not AdhesionCondition.CUSTOM]


@pytest.mark.parametrize("condition", NAMED, ids=[c.name for c in NAMED])
def test_the_scalar_adhesion_law_is_the_curves(condition: AdhesionCondition) -> None:
    curve = AdhesionCurve.for_condition(condition)
    params = (curve.mu_rise, curve.rise_s_per_m, curve.mu_fall, curve.fall_scale_m_s)
    for dv in (-2.0, -0.3, 0.0, 0.01, 0.75, 5.0):
        mu, grad = mu_scalar(params, dv)
        assert mu == pytest.approx(float(curve.mu(dv)), abs=1e-15)
        assert grad == pytest.approx(float(curve.gradient(dv)), rel=1e-12, abs=1e-15)


def test_the_encoder_differences_quantised_angles() -> None:
    q = 2 * math.pi / 1024
    sensor = SensorParameters(encoder_counts_per_rev=1024, speed_noise_std_rad_s=0.0)
    enc = Encoder(sensor, 1e-3, 0.5 * q, 7.0, np.random.default_rng(0))
    assert enc.measured_rad_s == 7.0  # before the first period: the true speed
    assert enc.measure(3.2 * q) == pytest.approx(3 * q / 1e-3)  # counts 0 -> 3
    assert enc.measure(3.9 * q) == 0.0  # still count 3
    ideal = SensorParameters(encoder_counts_per_rev=0, speed_noise_std_rad_s=0.0)
    exact = Encoder(ideal, 1e-3, 1.0, 0.0, np.random.default_rng(0))
    assert exact.measure(1.25) == pytest.approx(250.0)


def test_the_encoder_noise_has_its_standard_deviation() -> None:
    noisy = SensorParameters(encoder_counts_per_rev=0, speed_noise_std_rad_s=0.4)
    enc = Encoder(noisy, 1e-3, 0.0, 0.0, np.random.default_rng(1))
    speeds = np.array([enc.measure(0.0) for _ in range(20_000)])
    assert abs(speeds.mean()) < 0.02 and speeds.std() == pytest.approx(0.4, rel=0.03)


def test_the_scalar_stepper_follows_the_batch_one_on_a_profile_with_fluctuation() -> None:
    """Same model, operators and adhesion state: the two steppers agree (their floating-point order differs)."""
    c2 = AdhesionCurve.for_condition(AdhesionCondition.CURVE_II)
    prof = AdhesionProfile.constant(AdhesionCondition.CURVE_II)
    cfg = PlantConfig(
        load_drivetrain("branched"),
        adhesion=AdhesionProfile(segments=prof.segments, fluctuation_std=0.03),
        sensor=SensorParameters(encoder_counts_per_rev=0, speed_noise_std_rad_s=0.0),
        seed=4,
    )
    single, batch = Simulator(cfg), BatchSimulator(cfg, 1)
    for k in range(1500):
        t = 3000.0 + 1500.0 * math.sin(0.02 * k)
        single.advance(t)
        batch.advance(np.array([t]))
    np.testing.assert_allclose(single.state, batch.z[0], rtol=1e-9, atol=1e-9)
    assert single.adhesion.fluct.tolist() == batch.adhesion.fluct.tolist()  # one generator, same draws
    assert single.distance_m == pytest.approx(float(batch.distance_m[0]), rel=1e-12)
    assert c2.mu_rise == single.adhesion.curve(1)[0]
