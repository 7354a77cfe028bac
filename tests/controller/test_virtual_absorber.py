"""Virtual absorber (Sec. 6.4): chain models, Eq. 6.31 on a frequency grid, closed-loop poles, runtime form."""

from __future__ import annotations

import numpy as np
import pytest

from traction_contract.errors import ParameterError
from traction_controller.linear_analysis import damping_limit, noise_torque_rms
from traction_controller.speed import PIParameters
from traction_controller.tuning import design_model_for
from traction_controller.virtual_absorber import (
    AbsorberCase,
    AbsorberTuning,
    ChainModel,
    MechanicalAbsorber,
    VirtualAbsorberController,
    VirtualAbsorberDesign,
    chain_base_impedance,
    response,
    tuned_absorber,
)
from traction_estimator.reduced_model import SpeedSensor, ThreeInertiaModel
from traction_plant.params_io import load_drivetrain

GRID = np.logspace(0, 4, 400)  # 1 .. 10^4 rad/s
# Eq. 6.31's right side, (G_na - G_wa) / (G'_a G_wa), is computed independently as the difference of two
# nearly equal responses: above the modes |G_na - G_wa| / |G_na| falls below 1e-10 and the reference's own
# rounding reaches 1e-5 (3000 rad/s, stiff drive). The check runs to 1500 rad/s: 3.5 times the highest
# mode (430 rad/s), twice the actuator corner (735 rad/s).
GRID_631 = np.logspace(0, np.log10(1500.0), 300)


@pytest.fixture(scope="module")
def curved_model() -> ThreeInertiaModel:
    return design_model_for(load_drivetrain("unbranched_curved_tooth"))


def _two_inertia() -> ChainModel:
    """Fig. 6.14: machine and rim/tyre of a road vehicle (n = 2)."""
    return ChainModel((0.5, 2.0), (4000.0,), (3.0,))


def test_chain_state_space_is_the_reduced_model(curved_model: ThreeInertiaModel) -> None:
    """Undamped: eigenfrequencies and G(s) equal Eq. 4.18 / Eq. 4.23 of the reduced model."""
    chain = ChainModel.from_reduced(curved_model, 0.0)
    a, _b, _c = chain.state_space()
    w = np.sort(np.abs(np.linalg.eigvals(a).imag))
    w2, w3 = curved_model.natural_frequencies_rad_s()
    assert w[-1] == pytest.approx(w3, rel=1e-9) and w[-3] == pytest.approx(w2, rel=1e-9)
    num, den = curved_model.transfer_function(SpeedSensor.MOTOR)
    s = 1j * GRID
    np.testing.assert_allclose(chain.motor_speed_response(s), np.polyval(num, s) / np.polyval(den, s), rtol=1e-8)


@pytest.mark.parametrize("chain", [_two_inertia(), ChainModel((300.0, 150.0, 120.0), (7e6, 1e7), (900.0, 1200.0))])
def test_driving_point_impedance_is_one_over_g(chain: ChainModel) -> None:
    a, b, c, d = chain_base_impedance(chain)
    s = 1j * GRID
    h = np.array([c @ np.linalg.solve(si * np.eye(a.shape[0]) - a, b) + d for si in s])
    z = chain.inertias_kgm2[0] * s + h
    np.testing.assert_allclose(z * chain.motor_speed_response(s), 1.0, rtol=1e-9)


@pytest.mark.parametrize("case", list(AbsorberCase))
@pytest.mark.parametrize("n", [2, 3])
def test_design_equation_6_31_holds_on_a_frequency_grid(
    case: AbsorberCase, n: int, curved_model: ThreeInertiaModel
) -> None:
    if n == 2:
        chain = _two_inertia()
        absorber = MechanicalAbsorber(0.2, 0.2 * 60.0**2, 2 * 0.1 * 0.2 * 60.0)
    else:
        chain = ChainModel.from_reduced(curved_model, 0.05)
        absorber = tuned_absorber(curved_model, 0.1)
    design = VirtualAbsorberDesign(chain, absorber, 1.36e-3, case)
    residual = design.design_identity_residual(GRID_631)
    print(f"\nEq. 6.31, n = {n}, {case.value}: max relative residual {residual:.2e}")
    assert residual < 1e-6
    if case is AbsorberCase.TORQUE:  # F_T(0) = J_a / J_t (module docstring): the integrator of G_na cancelled
        ft = design.f_t()
        assert response(ft, np.array([1e-6j]))[0].real == pytest.approx(
            absorber.inertia_kgm2 / chain.total_inertia_kgm2, rel=1e-4
        )
        assert np.all(ft.poles().real < 0)  # realisable: stable and proper (python-control's poles)
    else:
        assert abs(response(design.f_omega(), np.array([1e-9j]))[0]) < 1e-3


def test_case_i_closed_loop_keeps_the_motor_clamped_modes_twice(curved_model: ThreeInertiaModel) -> None:
    """Closed loop on the design model = absorber system poles + N1 roots twice + the PT1 (module docstring)."""
    chain = ChainModel.from_reduced(curved_model, 0.05)
    absorber = tuned_absorber(curved_model, 0.1)
    tau = 1.36e-3
    fs = VirtualAbsorberDesign(chain, absorber, tau, AbsorberCase.SPEED).f_omega()
    f_a, f_b, f_c, f_d = fs.A, fs.B[:, 0], fs.C[0], float(fs.D[0, 0])
    ap, bp, cp = chain.state_space()
    n_p, n_f = ap.shape[0], f_a.shape[0]
    n = n_p + 1 + n_f  # plant, T_e, filter
    a = np.zeros((n, n))
    a[:n_p, :n_p] = ap
    a[:n_p, n_p] = bp  # T_e drives the motor
    # T_e' = (T* - T_e) / tau, T* = -(c_f x_f + d_f omega1)
    a[n_p, :n_p] = -f_d * cp / tau
    a[n_p, n_p] = -1.0 / tau
    a[n_p, n_p + 1 :] = -f_c / tau
    a[n_p + 1 :, :n_p] = np.outer(f_b, cp)
    a[n_p + 1 :, n_p + 1 :] = f_a
    remaining = list(np.linalg.eigvals(a))
    wa = np.linalg.eigvals(chain.with_absorber(absorber).state_space()[0])
    clamped = np.linalg.eigvals(chain_base_impedance(chain)[0])
    expected = np.concatenate([wa, clamped, clamped, [-1.0 / tau]])
    assert len(remaining) == expected.size
    for p in expected:  # every expected pole is there (matched to relative 1e-5)
        k = int(np.argmin([abs(c - p) for c in remaining]))
        assert abs(remaining[k] - p) <= 1e-5 * max(abs(p), 1.0)
        remaining.pop(k)


def test_runtime_controller_equals_its_linear_form(curved_model: ThreeInertiaModel) -> None:
    ctrl = VirtualAbsorberController(AbsorberTuning(), curved_model)
    lin = ctrl.linear()
    rng = np.random.default_rng(0)
    w = 300.0 + rng.normal(0, 0.5, 400)
    te = 5000.0 + rng.normal(0, 200, 400)
    x = np.zeros(lin.a.shape[0])
    out_lin, out_rt = [], []
    for k in range(400):
        y = np.array([w[k] - w[0], te[k]])  # the linear form has zero reference and zero initial speed
        out_lin.append(float(lin.c @ x + lin.d @ y))
        x = lin.a @ x + lin.b @ y
        out_rt.append(ctrl.step(w[0], w[k], te[k]))
    np.testing.assert_allclose(out_rt, out_lin, rtol=1e-9, atol=1e-6)


def test_retune_is_bumpless(curved_model: ThreeInertiaModel) -> None:
    ctrl = VirtualAbsorberController(AbsorberTuning(), curved_model)
    for k in range(200):
        ctrl.feedback_nm(300.0 + 0.3 * np.sin(0.43 * k), 5000.0)
    last = ctrl._last_feedback
    worn = ThreeInertiaModel(
        curved_model.j1_kgm2,
        curved_model.c1_nm_per_rad,
        curved_model.j2_kgm2 * 0.95,
        curved_model.c2_nm_per_rad,
        curved_model.j3_kgm2 * 0.95,
        curved_model.gear_ratio,
    )
    ctrl.retune(worn)
    assert float(ctrl._cw @ ctrl._xw + ctrl._ct @ ctrl._xt) == pytest.approx(last, rel=1e-9, abs=1e-9)
    assert ctrl.design.absorber.frequency_rad_s != tuned_absorber(curved_model, 0.05, 1.1).frequency_rad_s


def test_bad_absorber_input_is_refused() -> None:
    with pytest.raises(ParameterError, match=r"MechanicalAbsorber.stiffness_nm_per_rad"):
        MechanicalAbsorber(1.0, float("nan"), 1.0)
    with pytest.raises(ParameterError, match=r"ChainModel: 3 inertias need 2"):
        ChainModel((1.0, 2.0, 3.0), (1.0,), (0.0,))
    with pytest.raises(ParameterError, match="mass_ratio"):
        tuned_absorber(ThreeInertiaModel(1, 1, 1, 1, 1), 0.0)


@pytest.mark.slow
def test_damping_limit_and_noise_on_the_stiff_drive(curved_model: ThreeInertiaModel) -> None:
    """The documented finding: Eq. 6.31 leaves the wheelset mode where the standard PI has it; noise stays low."""
    params = load_drivetrain("unbranched_curved_tooth")
    pi = PIParameters()
    std = pi.linear()
    va = VirtualAbsorberController(AbsorberTuning(), curved_model).linear()
    lim_std, lim_va = damping_limit(params, std), damping_limit(params, va)
    noise_std, noise_va = noise_torque_rms(params, std), noise_torque_rms(params, va)
    print(
        f"\ncurved-tooth: standard {lim_std:+.4f} s/m {noise_std:.0f} N*m, "
        f"virtual absorber {lim_va:+.4f} s/m {noise_va:.0f} N*m"
    )
    assert abs(lim_va - lim_std) < 0.005
    assert noise_va < 1.05 * noise_std


def test_case_iii_blend_solves_eq_6_31_and_lowers_the_noise(curved_model: ThreeInertiaModel) -> None:
    """Case III (Eq. 6.49): every blend solves Eq. 6.31; the optimal one has less noise than cases I and II."""
    from traction_controller.design.absorber_noise_split import noise_optimal_blend
    from traction_plant.components import SensorParameters

    chain = ChainModel.from_reduced(curved_model, 0.05)
    design = VirtualAbsorberDesign(chain, tuned_absorber(curved_model, 0.1), 1.36e-3, AbsorberCase.NOISE_OPTIMAL, 0.4)
    assert design.design_identity_residual(GRID_631) < 1e-6
    params = load_drivetrain("unbranched_curved_tooth")
    noisy = SensorParameters(torque_noise_std_nm=500.0)  # a torque estimate with noise: an interior optimum
    r = noise_optimal_blend(params, curved_model, sensor=noisy)
    print(
        f"\ncase III: blend {r.blend:.3f}, noise {r.noise_torque_rms_nm:.2f} vs I {r.case_i_noise_torque_rms_nm:.2f}"
        f" / II {r.case_ii_noise_torque_rms_nm:.2f} N*m; limits {r.linear_limit_s_per_m:+.4f} "
        f"({r.case_i_linear_limit_s_per_m:+.4f} / {r.case_ii_linear_limit_s_per_m:+.4f}) s/m"
    )
    assert 0.0 < r.blend < 1.0
    assert r.noise_torque_rms_nm < min(r.case_i_noise_torque_rms_nm, r.case_ii_noise_torque_rms_nm)
    assert abs(r.linear_limit_s_per_m - r.case_ii_linear_limit_s_per_m) < 0.002  # at equal damping


def test_torque_estimate_noise_channel_equals_a_monte_carlo_run(curved_model: ThreeInertiaModel) -> None:
    """noise_torque_rms with T~e noise only, against 100 000 steps of the same linear loop (case II absorber)."""
    from traction_controller.linear_analysis import closed_loop, linear_plant
    from traction_plant.components import SensorParameters

    params = load_drivetrain("unbranched_curved_tooth")
    ctrl = VirtualAbsorberController(AbsorberTuning(case=AbsorberCase.TORQUE, mass_ratio=0.3), curved_model).linear()
    only_torque = SensorParameters(encoder_counts_per_rev=0, speed_noise_std_rad_s=0.0, torque_noise_std_nm=500.0)
    rms = noise_torque_rms(params, ctrl, sensor=only_torque)
    plant = linear_plant(params, 0.0)
    a = closed_loop(plant, ctrl)
    n = plant.phi.shape[0]
    gy = np.concatenate([plant.gamma * ctrl.d[1], ctrl.b[:, 1]])
    rng = np.random.default_rng(5)
    noise = rng.standard_normal(100_000) * 500.0
    x = np.zeros(a.shape[0])
    te = np.empty(noise.size)
    for k in range(noise.size):
        te[k] = plant.c_te @ x[:n]
        x = a @ x + gy * noise[k]
    assert rms > 0.0
    assert float(np.std(te[1000:])) == pytest.approx(rms, rel=0.05)


def test_removing_the_unobservable_origin_mode_keeps_the_transfer_function() -> None:
    """One state fewer, the same response (python-control evaluates both), and no pole left at s = 0."""
    from traction_controller.virtual_absorber import _remove_unobservable_origin_mode, siso

    # a rigid body (s = 0) the output does not see, beside a damped oscillator it does
    a = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -400.0, -4.0]])
    b, c = np.array([1.0, 0.0, 1.0]), np.array([0.0, 3.0, 0.5])
    full = siso(a, b, c, 0.0)
    reduced = _remove_unobservable_origin_mode(full)
    s = 1j * np.logspace(-1, 3, 40)
    assert reduced.nstates == 2
    np.testing.assert_allclose(response(reduced, s), response(full, s), rtol=1e-12)
    assert np.min(np.abs(reduced.poles())) > 1.0
    with pytest.raises(ParameterError, match="observable"):
        _remove_unobservable_origin_mode(siso(a, b, np.array([1.0, 3.0, 0.5]), 0.0))
