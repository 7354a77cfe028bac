"""Reduced three-inertia model (Eq. 4.1-4.35): checked against scipy and analytic cases, and the seed's MAC result."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from traction_contract.errors import IdentificationError, ModelError, ParameterError
from traction_estimator.reduced_model import (
    FullModelReference,
    ReductionMethod,
    SpeedSensor,
    ThreeInertiaModel,
    frequency_response_model,
    frequency_response_reduction,
    full_model_reference,
    modal_algorithm,
    modal_approximation,
    modal_assurance_criterion,
)
from traction_plant.drivetrain import DriveTrain
from traction_plant.params_io import load_drivetrain

MODEL = ThreeInertiaModel(280.0, 3.2e6, 140.0, 1.06e7, 130.0)

# seed Eq. 4.28-4.29
SEED_MAC_FREQUENCY_RESPONSE = np.array([[0.982, 0.076], [0.041, 0.842]])
SEED_MAC_MODAL_APPROXIMATION = np.array([[0.999, 0.002], [0.010, 0.996]])


@pytest.fixture(scope="module")
def branched_ref() -> FullModelReference:
    return full_model_reference(DriveTrain(load_drivetrain("branched")))


def test_frequencies_equal_state_space_eigenvalues() -> None:
    a, _b, _c = MODEL.state_space()
    ev = np.sort(np.abs(np.linalg.eigvals(a).imag))
    w2, w3 = MODEL.natural_frequencies_rad_s()
    # eigenvalues of Eq. 5.3: 0 and +-j omega2, +-j omega3
    np.testing.assert_allclose(ev[[1, 3]], [w2, w3], rtol=1e-9)
    np.testing.assert_allclose(ev[[2, 4]], [w2, w3], rtol=1e-9)


@pytest.mark.parametrize(
    ("sensor", "row"), [(SpeedSensor.MOTOR, 0), (SpeedSensor.DIRECT_WHEEL, 2), (SpeedSensor.INDIRECT_WHEEL, 4)]
)
def test_transfer_functions_equal_state_space(sensor: SpeedSensor, row: int) -> None:
    """Eq. 4.23, 4.38, 4.40 against scipy.signal.ss2tf of Eq. 5.1-5.5."""
    a, b, _c = MODEL.state_space()
    c = np.zeros((1, 5))
    c[0, row] = 1.0
    num_ss, den_ss = scipy.signal.ss2tf(a, b.reshape(5, 1), c, np.zeros((1, 1)))
    num, den = MODEL.transfer_function(sensor)
    w = np.logspace(1, 4, 300)
    h_ss = np.polyval(num_ss[0], 1j * w) / np.polyval(den_ss, 1j * w)
    h = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    np.testing.assert_allclose(h, h_ss, rtol=1e-6, atol=1e-9 * float(np.max(np.abs(h_ss))))


def test_motor_zeros_are_held_motor_frequencies() -> None:
    """The anti-resonances of omega_r/T_e equal the eigenfrequencies with the motor held."""
    k = MODEL.stiffness_matrix()[1:, 1:]
    m = MODEL.inertia_matrix()[1:, 1:]
    held = np.sqrt(scipy.linalg.eigh(k, m, eigvals_only=True))
    np.testing.assert_allclose(MODEL.zeros_rad_s(), np.sort(held), rtol=1e-10)
    assert MODEL.zeros_rad_s(SpeedSensor.DIRECT_WHEEL)[0] == pytest.approx(np.sqrt(MODEL.c2_nm_per_rad / 130.0))


def test_frequency_response_fit_recovers_a_known_model() -> None:
    """Analytic case: poles, zeros and J_t of a three-inertia model give it back (Eq. 4.3-4.15)."""
    w2, w3 = MODEL.natural_frequencies_rad_s()
    z2, z3 = MODEL.zeros_rad_s()
    fit = frequency_response_model(w2, w3, z2, z3, MODEL.total_inertia_kgm2)
    got = [fit.j1_kgm2, fit.c1_nm_per_rad, fit.j2_kgm2, fit.c2_nm_per_rad, fit.j3_kgm2]
    want = [MODEL.j1_kgm2, MODEL.c1_nm_per_rad, MODEL.j2_kgm2, MODEL.c2_nm_per_rad, MODEL.j3_kgm2]
    np.testing.assert_allclose(got, want, rtol=1e-8)
    with pytest.raises(ModelError, match="interlace"):
        frequency_response_model(w2, w3, w2 * 1.1, z3, 550.0)


def test_modal_algorithm_recovers_a_known_model_from_its_shapes() -> None:
    """Eq. 4.30-4.35 with the model's own mode shapes and J_t."""
    w2, w3 = MODEL.natural_frequencies_rad_s()
    shapes = MODEL.mode_shapes()
    assert shapes[2, 1] == pytest.approx(1.0) and shapes[1, 2] == pytest.approx(-1.0)
    got = modal_algorithm(w2, w3, shapes[:, 1:], total_inertia_kgm2=MODEL.total_inertia_kgm2)
    np.testing.assert_allclose(
        [got.j1_kgm2, got.c1_nm_per_rad, got.j2_kgm2, got.c2_nm_per_rad, got.j3_kgm2],
        [MODEL.j1_kgm2, MODEL.c1_nm_per_rad, MODEL.j2_kgm2, MODEL.c2_nm_per_rad, MODEL.j3_kgm2],
        rtol=1e-9,
    )
    with pytest.raises(ParameterError, match="exactly one"):
        modal_algorithm(w2, w3, shapes[:, 1:])


def test_mac_properties() -> None:
    phi = MODEL.mode_shapes()[:, 1:]
    np.testing.assert_allclose(np.diag(modal_assurance_criterion(phi, phi)), 1.0)
    np.testing.assert_allclose(modal_assurance_criterion(phi, -3.0 * phi), modal_assurance_criterion(phi, phi))
    # J-orthogonal modes are not Euclidean-orthogonal, but the MAC stays in [0, 1]
    mac = modal_assurance_criterion(phi, phi)
    assert np.all((mac >= 0) & (mac <= 1 + 1e-12))
    with pytest.raises(ParameterError, match="equally long"):
        modal_assurance_criterion(phi, np.ones((4, 2)))


def test_full_model_reference_against_eig(branched_ref: FullModelReference) -> None:
    """Frequencies, zeros and shapes of the full model, cross-checked with scipy.linalg.eig of its state space."""
    ref = branched_ref
    dt = DriveTrain(load_drivetrain("branched"))
    a, b = dt.state_space()
    a_free = a.copy()
    a_free[: dt.n, : dt.n] = 0.0  # undamped
    w = np.sort(np.abs(np.linalg.eigvals(a_free).imag))
    w = np.unique(np.round(w[w > 1.0], 6))
    assert ref.omega2_rad_s == pytest.approx(w[0], rel=1e-8)
    assert ref.omega3_rad_s == pytest.approx(w[1], rel=1e-8)
    # zeros of omega_r / T_e of the undamped full model: the finite generalised eigenvalues of the Rosenbrock
    # pencil [[A, B], [C, 0]] - s [[I, 0], [0, 0]] (scipy.linalg.eig; the transfer-function route through
    # ss2zpk is badly conditioned here and warns)
    ns = a.shape[0]
    c = np.zeros((1, ns))
    c[0, 0] = 1.0
    pencil = np.block([[a_free, b[:, [0]]], [c, np.zeros((1, 1))]])
    mass = np.zeros((ns + 1, ns + 1))
    mass[:ns, :ns] = np.eye(ns)
    z = scipy.linalg.eig(pencil, mass, right=False)
    z = z[np.isfinite(z)]
    zi = np.sort(np.abs(z.imag[np.abs(z.imag) > 1.0]))
    assert ref.zero2_rad_s == pytest.approx(zi[0], rel=1e-6)
    assert ref.zero3_rad_s == pytest.approx(zi[2], rel=1e-6)
    assert ref.total_inertia_kgm2 == pytest.approx(
        float(np.sum(dt.j_kgm2 * dt.rigid_mode**2)) * dt.gear_ratio() ** 2, rel=1e-12
    )


def test_branched_reduction_reproduces_the_seed_result(
    branched_ref: FullModelReference, capsys: pytest.CaptureFixture[str]
) -> None:
    """Sec. 4.3 on the branched drive: Fig. 4.3 inertia orders and the MAC matrices of Eq. 4.28-4.29."""
    ref = branched_ref
    fr, mac_f = frequency_response_reduction(ref)
    ma = modal_approximation(ref)
    mac_a = ma.mac
    for model in (fr, ma.model):
        np.testing.assert_allclose(model.natural_frequencies_rad_s(), [ref.omega2_rad_s, ref.omega3_rad_s], rtol=1e-9)
        assert model.total_inertia_kgm2 == pytest.approx(ref.total_inertia_kgm2, rel=1e-12)
    # modal approximation: J1 > J2 > J3, MAC diagonal >= 0.99, off-diagonal <= 0.02
    assert ma.model.j1_kgm2 > ma.model.j2_kgm2 > ma.model.j3_kgm2
    assert np.min(np.diag(mac_a)) >= 0.99
    assert np.max(mac_a - np.diag(np.diag(mac_a))) <= 0.02
    # frequency response: wrong inertia order (J1 > J3 > J2) and a clearly worse MAC(3,3)
    assert fr.j1_kgm2 > fr.j3_kgm2 > fr.j2_kgm2
    assert mac_f[1, 1] < 0.9 < mac_a[1, 1]
    assert mac_f[1, 1] < mac_a[1, 1] - 0.1
    # the matched zero omega2 - delta2 and a pole-zero distance between delta3r and delta3 (Fig. 4.6-4.7)
    assert ma.model.zeros_rad_s()[0] == pytest.approx(ref.zero2_rad_s, rel=1e-9)
    assert 0.0 < ma.delta3_ratio < 1.0
    assert ma.model.method is ReductionMethod.MODAL_APPROXIMATION and fr.method is ReductionMethod.FREQUENCY_RESPONSE
    with capsys.disabled():
        print(f"\nMAC frequency response   {np.round(mac_f, 3).tolist()} (seed {SEED_MAC_FREQUENCY_RESPONSE.tolist()})")
        print(f"MAC modal approximation  {np.round(mac_a, 4).tolist()} (seed {SEED_MAC_MODAL_APPROXIMATION.tolist()})")
        print(f"phi33 {ma.phi33:.4f}, delta3a/delta3 {ma.delta3_ratio:.3f}")


def test_mac_close_to_seed(branched_ref: FullModelReference) -> None:
    """The MAC entries are within 0.05 of the seed's (different fitted plant, same qualitative result)."""
    _fr, mac_f = frequency_response_reduction(branched_ref)
    ma = modal_approximation(branched_ref)
    np.testing.assert_allclose(mac_f, SEED_MAC_FREQUENCY_RESPONSE, atol=0.05)
    np.testing.assert_allclose(ma.mac, SEED_MAC_MODAL_APPROXIMATION, atol=0.01)


def test_modal_approximation_reports_impossible_trade_off(branched_ref: FullModelReference) -> None:
    with pytest.raises(IdentificationError, match="MAC diagonal"):
        modal_approximation(branched_ref, min_mac_diagonal=0.99999)


def test_model_validation_names_the_field() -> None:
    with pytest.raises(ParameterError, match="j2_kgm2"):
        ThreeInertiaModel(1.0, 1.0, float("nan"), 1.0, 1.0)
    with pytest.raises(ParameterError, match="c1_nm_per_rad"):
        ThreeInertiaModel(1.0, -1.0, 1.0, 1.0, 1.0)
