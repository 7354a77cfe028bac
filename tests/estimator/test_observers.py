"""Modal estimators (Ch. 5): placed poles, exactness on the model, the two-transfer-function forms, the plant."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from tests._support.closed_loop import ramp_hold, run_pi
from traction_contract.errors import ParameterError
from traction_estimator.estimation import load_design_stage
from traction_estimator.observers import (
    FULL_STATE,
    FullOrderObserver,
    ObserverPoles,
    ReducedOrderObserver,
    full_order_model,
    rosenbrock_numerator,
    separation_factor,
    single_state_transfer_functions,
    zoh,
)
from traction_estimator.reduced_model import ThreeInertiaModel, full_model_reference
from traction_plant.adhesion import AdhesionCondition
from traction_plant.components import AdhesionProfile
from traction_plant.drivetrain import DriveTrain
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import PlantConfig

MODEL = ThreeInertiaModel(420.0, 4.5e6, 200.0, 1.55e7, 199.0, gear_ratio=4.0)
DT = 1e-3


def _sorted(z: np.ndarray) -> np.ndarray:
    return np.sort_complex(np.asarray(z, dtype=complex))


def test_full_order_error_eigenvalues_equal_the_design() -> None:
    """Eq. 5.13-5.15 in continuous time, and exp(p T) after the ZOH discretisation (relative 1e-6)."""
    obs = FullOrderObserver(MODEL, DT, ObserverPoles(zeta=0.3, rigid_pole_rad_s=50.0, disturbance_pole_rad_s=30.0))
    cont = np.linalg.eigvals(obs.a - np.outer(obs.l_continuous, obs.c))
    np.testing.assert_allclose(_sorted(cont), _sorted(obs.continuous_poles), rtol=1e-6)
    disc = np.linalg.eigvals(obs.error_matrix())
    np.testing.assert_allclose(_sorted(disc), _sorted(np.exp(obs.continuous_poles * DT)), rtol=1e-6)


def test_reduced_order_error_eigenvalues_equal_the_design() -> None:
    """Eq. 5.23-5.25: eig(A_bb - l A_ab) and its discrete counterpart."""
    obs = ReducedOrderObserver(MODEL, DT, ObserverPoles(zeta=0.4))
    cont = np.linalg.eigvals(obs.a_bb - np.outer(obs.l_continuous, obs.a_ab))
    np.testing.assert_allclose(_sorted(cont), _sorted(obs.continuous_poles), rtol=1e-6)
    np.testing.assert_allclose(_sorted(np.linalg.eigvals(obs.f)), _sorted(np.exp(obs.continuous_poles * DT)), rtol=1e-6)


def test_separation_factor_gives_equal_wheel_accelerations() -> None:
    """Eq. 5.7: with a = 2 J3 / (J2 + J3) a disturbance accelerates both wheels equally."""
    a, _b, _c = full_order_model(MODEL)
    assert separation_factor(MODEL) == pytest.approx(2 * 199.0 / 399.0)
    assert a[2, 5] == pytest.approx(a[4, 5], rel=1e-12)
    assert a[2, 5] == pytest.approx(-1.0 / (200.0 + 199.0), rel=1e-12)
    a1, _b, _c = full_order_model(MODEL, separation=1.0)  # the mean-value split of [51]
    assert a1[2, 5] * 200.0 == pytest.approx(a1[4, 5] * 199.0)
    with pytest.raises(ParameterError, match="separation"):
        full_order_model(MODEL, separation=3.0)


def test_observers_are_exact_on_their_own_model() -> None:
    """Simulated reduced model with a step disturbance: both estimates converge to the true states."""
    a, b, _c = full_order_model(MODEL)
    phi, gam = zoh(a, b, DT)
    n = 3000
    x = np.zeros(6)
    x[[0, 2, 4]] = 10.0
    te = 2000.0 * (1 + np.sin(np.arange(n) * DT * 2 * np.pi * 3.0))  # motor side
    states = np.zeros((n, 6))
    for k in range(n):
        states[k] = x
        if k == 1000:
            x[5] = 25_000.0  # adhesion torque step (the integrator state)
        x = phi @ x + gam * te[k] * MODEL.gear_ratio
    speed = states[:, 0] * MODEL.gear_ratio
    full = FullOrderObserver(MODEL, DT).run(speed, te)
    red = ReducedOrderObserver(MODEL, DT).run(speed, te)
    tail = slice(2500, None)
    np.testing.assert_allclose(full[tail], states[tail], rtol=0, atol=1e-6 * 25_000)
    # the reduced-order estimator has no disturbance model: exact only without one
    ok = slice(700, 1000)
    np.testing.assert_allclose(red[ok], states[ok][:, 1:5], rtol=0, atol=1e-3)


@pytest.mark.parametrize("state", FULL_STATE)
def test_direct_and_indirect_transfer_functions_agree(state: str) -> None:
    """Eq. 5.39-5.44 (Rosenbrock, needs l) and Eq. 5.45-5.50 (direct, no l) give the same F_T and F_Omega."""
    poles = ObserverPoles(zeta=0.3)
    d = single_state_transfer_functions(MODEL, poles, state, "direct")
    i = single_state_transfer_functions(MODEL, poles, state, "indirect")
    scale_t = float(np.max(np.abs(i.n_t)))
    scale_o = float(np.max(np.abs(i.n_omega)))
    np.testing.assert_allclose(d.n_t, i.n_t, rtol=0, atol=1e-8 * scale_t)
    np.testing.assert_allclose(d.n_omega, i.n_omega, rtol=0, atol=1e-8 * scale_o)
    # and both equal the state-space transfer functions of the observer (scipy.signal.ss2tf)
    obs = FullOrderObserver(MODEL, DT, poles)
    a_bar = obs.a - np.outer(obs.l_continuous, obs.c)
    r = np.zeros((1, 6))
    r[0, FULL_STATE.index(state)] = 1.0
    w = np.logspace(0, 4, 200)
    for col, f in ((obs.b, 0), (obs.l_continuous, 1)):
        num, den = scipy.signal.ss2tf(a_bar, col.reshape(6, 1), r, np.zeros((1, 1)))
        h_ss = np.polyval(num[0], 1j * w) / np.polyval(den, 1j * w)
        h = d.frequency_response(w)[f]
        np.testing.assert_allclose(h, h_ss, rtol=1e-6, atol=1e-9 * float(np.max(np.abs(h_ss))))


def test_rosenbrock_determinant_analytic_case() -> None:
    """det [[sI - A, -b], [c, 0]] for a double integrator is the numerator of c (sI - A)^-1 b times det."""
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    b = np.array([0.0, 1.0])
    np.testing.assert_allclose(rosenbrock_numerator(a, b, np.array([1.0, 0.0])), [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(rosenbrock_numerator(a, b, np.array([0.0, 1.0])), [0.0, 1.0, 0.0], atol=1e-12)


def test_poles_validation() -> None:
    with pytest.raises(ParameterError, match="zeta"):
        ObserverPoles(zeta=1.2)
    with pytest.raises(ParameterError, match="differ"):
        ObserverPoles(rigid_pole_rad_s=10.0, disturbance_pole_rad_s=10.0)
    with pytest.raises(ParameterError, match="dt_s"):
        FullOrderObserver(MODEL, 0.0)


def _bandpass(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
    b, a = scipy.signal.butter(4, [lo, hi], btype="band", fs=1.0 / DT)
    return scipy.signal.filtfilt(b, a, x)


@pytest.fixture(scope="module")
def fig3_6_run() -> dict[str, np.ndarray]:
    """The Fig. 3.6 scenario on the branched plant: curve (I), then (III) from 4 s, encoder noise on."""
    profile = AdhesionProfile.sequence([(0.0, AdhesionCondition.CURVE_I), (4.0, AdhesionCondition.CURVE_III)])
    cfg = PlantConfig(load_drivetrain("branched"), adhesion=profile)
    return run_pi(cfg, 8.0, ramp_hold(0.75))


def test_virtual_sensors_track_the_plant(fig3_6_run: dict[str, np.ndarray], capsys: pytest.CaptureFixture[str]) -> None:
    """Acceptance (Sec. 5.4.1): T~67 vs T67, its 2nd-mode amplitude, z~1 + z~2, and Tab. 5.1's noise ranking."""
    r = fig3_6_run
    ref = full_model_reference(DriveTrain(load_drivetrain("branched")))
    model = load_design_stage("branched").observer_model(ref.omega2_rad_s, ref.omega3_rad_s)
    full = FullOrderObserver(model, DT).run(r["w1_meas"], r["te_est"])
    clean = FullOrderObserver(model, DT).run(r["w1"], r["te"])
    red = ReducedOrderObserver(model, DT).run(r["w1_meas"], r["te_est"])
    red_clean = ReducedOrderObserver(model, DT).run(r["w1"], r["te"])
    s = slice(500, None)
    corr = float(np.corrcoef(full[s, 3], r["t67"][s])[0, 1])
    amp_true = float(np.std(_bandpass(r["t67"], 50, 80)[s]))
    amp_est = float(np.std(_bandpass(full[:, 3], 50, 80)[s]))
    amp_err = amp_est / amp_true - 1.0
    t = r["t"]
    steady = ((t > 2.0) & (t < 4.0)) | (t > 6.0)
    z_err = float(np.mean(full[steady, 5]) / np.mean(r["z"][steady]) - 1.0)
    noise_full = float(np.sqrt(np.mean((full[s, 3] - clean[s, 3]) ** 2)))
    noise_red = float(np.sqrt(np.mean((red[s, 2] - red_clean[s, 2]) ** 2)))
    with capsys.disabled():
        print(
            f"\nT~67: corr {corr:.3f}, 2nd-mode amplitude error {amp_err:+.1%}, z~ mean error {z_err:+.2%}, "
            f"noise RMS full {noise_full:.0f} N*m, reduced {noise_red:.0f} N*m"
        )
    assert corr >= 0.9
    assert abs(amp_err) <= 0.15
    assert abs(z_err) <= 0.05
    assert noise_red > 1.5 * noise_full  # Tab. 5.1: reduced order amplifies noise more
    # the de-scaled wheel speeds (Eq. 5.38) follow the plant's omega6, omega7 on average and in phase; their
    # vibration amplitude is larger, "equal to the given mode shapes of the modal three-inertia model" (Sec. 5.4.1)
    for col, key in ((2, "w6"), (4, "w7")):
        assert abs(float(np.mean(full[s, col] - r[key][s]))) < 0.01 * float(np.mean(r[key][s]))
        est_v, true_v = _bandpass(full[:, col], 50, 80)[s], _bandpass(r[key], 50, 80)[s]
        assert float(np.corrcoef(est_v, true_v)[0, 1]) > 0.95
        assert float(np.std(est_v)) > float(np.std(true_v))
