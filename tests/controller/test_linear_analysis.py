"""Linearised closed loops of the full plant: checked against the drive-train, Monte Carlo and the nonlinear plant."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.signal

from traction_controller.limits import event_growth_rate_1_s, nonlinear_damping_limit
from traction_controller.linear_analysis import (
    DiscreteController,
    closed_loop,
    damping_limit,
    linear_plant,
    noise_torque_rms,
    pi_controller,
    spectral_radius,
)
from traction_controller.speed import PIParameters, PISpeedController
from traction_plant.adhesion import AdhesionCurve
from traction_plant.components import AdhesionProfile, AdhesionSegment, SensorParameters
from traction_plant.drivetrain import DriveTrain
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import PlantConfig, Simulator

BRANCHED = load_drivetrain("branched")


def _pi() -> object:
    c = PISpeedController(PIParameters())
    return lambda w_ref, w, te: c.step(w_ref - w)


def test_open_loop_plant_has_the_drive_train_modes() -> None:
    """At g = 0 the discrete plant contains exp(lambda T) of the damped drive-train (ZOH exactness).

    The two slip-stick modes also lie within 1 % of Tab. 3.1's undamped frequencies.
    """
    plant = linear_plant(BRANCHED, 0.0)
    z = np.linalg.eigvals(plant.phi)
    a, _b = DriveTrain(BRANCHED).state_space()
    lam = np.linalg.eigvals(a)
    for zl in np.exp(lam[np.abs(lam) > 1.0] * 1e-3):
        assert np.min(np.abs(z - zl)) < 1e-8
    f = np.abs(np.angle(z)) / (2 * np.pi * 1e-3)
    for f_mode in DriveTrain(BRANCHED).modal_analysis().frequencies_hz[1:3]:
        assert np.min(np.abs(f - f_mode)) / f_mode < 0.01, f_mode
    assert np.max(np.abs(z)) <= 1.0 + 1e-12


@pytest.mark.slow
def test_standard_pi_damping_limit_two_ways() -> None:
    """Issue item 7: linearised closed loop (a) and nonlinear events (b) agree within 0.01 s/m (Tab. 6.5)."""
    lin = damping_limit(BRANCHED, pi_controller(2000.0, 0.05))
    nonlin = nonlinear_damping_limit(BRANCHED, _pi)  # type: ignore[arg-type]
    print(f"\nstandard PI, branched: linear {lin:+.4f} s/m, nonlinear {nonlin:+.4f} s/m")
    assert abs(lin - nonlin) <= 0.01
    assert -0.06 <= lin <= -0.035  # the seed's standard scheme: about -0.035 to -0.045 s/m
    # below the limit the linear loop is unstable and a started event grows; above, both decay
    assert spectral_radius(linear_plant(BRANCHED, lin + 0.01), pi_controller(2000.0, 0.05)) < 1.0
    assert spectral_radius(linear_plant(BRANCHED, lin - 0.01), pi_controller(2000.0, 0.05)) > 1.0
    assert event_growth_rate_1_s(BRANCHED, lin + 0.015, _pi) < 0  # type: ignore[arg-type]
    assert event_growth_rate_1_s(BRANCHED, lin - 0.015, _pi) > 0  # type: ignore[arg-type]


def test_noise_rms_equals_a_monte_carlo_run_of_the_same_loop() -> None:
    """The Lyapunov RMS against 200 000 steps of the linear loop driven by simulated quantisation noise."""
    ctrl = pi_controller(2000.0, 0.05)
    rms = noise_torque_rms(BRANCHED, ctrl, gradient_s_m=-0.02)
    plant = linear_plant(BRANCHED, -0.02)
    a = closed_loop(plant, ctrl)
    n = plant.phi.shape[0]
    q = SensorParameters().angle_quantum_rad
    rng = np.random.default_rng(1)
    steps = 200_000
    eps = rng.uniform(-q / 2, q / 2, steps)
    w = rng.standard_normal(steps) * SensorParameters().speed_noise_std_rad_s
    noise = np.concatenate([[0.0], np.diff(eps)]) / 1e-3 + w
    x = np.zeros(a.shape[0])
    te = np.empty(steps)
    gy = np.concatenate([plant.gamma * ctrl.d[0], ctrl.b[:, 0]])
    for k in range(steps):
        te[k] = plant.c_te @ x[:n]
        x = a @ x + gy * noise[k]
    assert float(np.std(te[1000:])) == pytest.approx(rms, rel=0.03)


def test_noise_rms_does_not_depend_on_the_controller_realisation() -> None:
    """The same PI in coordinates scaled by 1e15 / 1e-15 (a badly scaled tf2ss realisation): same RMS.

    Without balancing, the Lyapunov solver returned 0 N*m for such a loop (found with a stiff absorber
    impedance); the residual check now refuses what it cannot solve.
    """
    ctrl = pi_controller(2000.0, 0.05)
    t = np.diag([1e15, 1e-15])
    ti = np.linalg.inv(t)
    scaled = DiscreteController(ti @ ctrl.a @ t, ti @ ctrl.b, ctrl.c @ t, ctrl.d)
    ref = noise_torque_rms(BRANCHED, ctrl)
    assert noise_torque_rms(BRANCHED, scaled) == pytest.approx(ref, rel=1e-6)


def test_noise_rms_matches_the_nonlinear_plant() -> None:
    """T_e from a noisy-encoder run minus an ideal-sensor run of the nonlinear plant, same stable point."""
    curve = AdhesionCurve.from_falling_gradient(-0.02)
    profile = AdhesionProfile(segments=(AdhesionSegment(0.0, curve, curve),))
    te = {}
    for label, sensor in (
        ("ideal", SensorParameters(encoder_counts_per_rev=0, speed_noise_std_rad_s=0.0)),
        ("real", SensorParameters()),
    ):
        sim = Simulator(dataclasses.replace(PlantConfig(BRANCHED, adhesion=profile), sensor=sensor))
        ctl = PISpeedController(PIParameters())
        out = np.empty(4000)
        for k in range(4000):
            o = sim.outputs()
            w_ref = (o.train_speed_m_s + 0.75 * min(1.0, k / 300)) / BRANCHED.wheel_radius_m * 4.0
            sim.advance(ctl.step(w_ref - o.measured_motor_speed_rad_s))
            out[k] = o.electromagnetic_torque_nm
        te[label] = out
    diff = (te["real"] - te["ideal"])[1500:]
    b, a = scipy.signal.butter(2, 2.0, btype="high", fs=1000.0)  # the slow drift of two runs is not noise
    measured = float(np.std(scipy.signal.filtfilt(b, a, diff)))
    predicted = noise_torque_rms(BRANCHED, pi_controller(2000.0, 0.05), gradient_s_m=-0.02)
    print(f"\nT_e noise RMS: linear {predicted:.0f} N*m, nonlinear plant {measured:.0f} N*m")
    assert measured == pytest.approx(predicted, rel=0.2)


@pytest.mark.slow
def test_curved_tooth_calibration_two_ways() -> None:
    """The stiff drive's coupling damping (tools/fit_drivetrains.py) puts the standard limit at -0.04 s/m (Tab. 6.5).

    Why the calibration exists: with steel damping (zeta 0.0055) on the motor-side coupling 2-3, the standard
    PI drives the 194 Hz mode that coupling carries unstable already at dmu/dDv = 0 (the phase lag of actuator,
    dead time and sampling turns the PI's damping negative there); the nonlinear plant agrees.
    """
    stiff = load_drivetrain("unbranched_curved_tooth")
    ctrl = pi_controller(2000.0, 0.05)
    lin = damping_limit(stiff, ctrl)
    nonlin = nonlinear_damping_limit(stiff, _pi)  # type: ignore[arg-type]
    print(f"\nstandard PI, curved-tooth: linear {lin:+.4f} s/m, nonlinear {nonlin:+.4f} s/m")
    assert lin == pytest.approx(-0.040, abs=0.002)
    assert abs(lin - nonlin) <= 0.01
    # the same drive with steel damping on the motor-side coupling
    modal = DriveTrain(stiff).modal_analysis()
    k = stiff.shaft_index("2-3")
    mode = 1 + int(np.argmax(modal.energy_shares[k, 1:]))
    steel = 2 * 0.0055 * stiff.shafts[k].stiffness_nm_per_rad / (2 * np.pi * modal.frequencies_hz[mode])
    shafts = tuple(dataclasses.replace(s, damping_nms_per_rad=steel) if s.name == "2-3" else s for s in stiff.shafts)
    bare = dataclasses.replace(stiff, shafts=shafts)
    z = np.linalg.eigvals(closed_loop(linear_plant(bare, 0.0), ctrl))
    worst = z[np.argmax(np.abs(z))]
    assert abs(worst) > 1.0
    assert abs(np.angle(worst)) / (2 * np.pi * 1e-3) == pytest.approx(194.0, rel=0.03)
    curve = AdhesionCurve.from_falling_gradient(-0.02)
    sim = Simulator(PlantConfig(bare, adhesion=AdhesionProfile(segments=(AdhesionSegment(0.0, curve, curve),))))
    ctl = PISpeedController(PIParameters())
    te = np.empty(2000)
    for i in range(2000):
        o = sim.outputs()
        sim.advance(ctl.step((o.train_speed_m_s + 0.3) / bare.wheel_radius_m * 4.0 - o.measured_motor_speed_rad_s))
        te[i] = o.electromagnetic_torque_nm
    assert np.ptp(te[-500:]) > 10_000.0


def test_the_wheel_torque_columns_are_the_zero_order_hold_integral() -> None:
    """``wheel_inputs``: the ZOH columns of a torque at the two wheels equal ``int_0^T e^(A s) ds b_w``
    (quadrature on the continuous drive-train, independent of the block exponential), and they leave the plant
    the limits were made with bit for bit."""
    import scipy.integrate
    import scipy.linalg

    gradient, dt = -0.03, 1e-3
    plain = linear_plant(BRANCHED, gradient, dt)
    with_w = linear_plant(BRANCHED, gradient, dt, wheel_inputs=True)
    assert plain.gamma_wheels is None and with_w.gamma_wheels is not None
    np.testing.assert_array_equal(plain.phi, with_w.phi)
    np.testing.assert_array_equal(plain.gamma, with_w.gamma)
    from traction_controller.linear_analysis import adhesion_damping_nms_per_rad
    from traction_plant.components import TrainParameters

    d_ad = adhesion_damping_nms_per_rad(gradient, BRANCHED.wheel_radius_m, TrainParameters())
    a_m, b_m = DriveTrain(BRANCHED).state_space((d_ad, d_ad))
    nm = a_m.shape[0]
    for col, wheel in enumerate((BRANCHED.direct_wheel, BRANCHED.indirect_wheel)):
        b_w = b_m[:, wheel - 1]
        want, _err = scipy.integrate.quad_vec(lambda s, b_w=b_w: scipy.linalg.expm(a_m * s) @ b_w, 0.0, dt)
        np.testing.assert_allclose(with_w.gamma_wheels[:nm, col], want, rtol=1e-7, atol=1e-14)
        # the encoder's angle state integrates the motor speed the wheel torque moves (nonzero, second order)
        assert with_w.gamma_wheels[nm + 3, col] != 0.0
    assert np.all(with_w.gamma_wheels[nm : nm + 3] == 0.0)  # the actuator does not see a wheel torque
