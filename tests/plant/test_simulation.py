"""Plant simulation: integrator accuracy, energy balance, and the seed's slip-stick physics."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from tests._support.closed_loop import (
    KP_NMS_PER_RAD,
    TN_S,
    amplitude,
    dominant_frequency_hz,
    ramp_hold,
    run_pi,
)
from tests._support.plant import plant_config
from traction_contract.errors import ParameterError, SimulationError
from traction_plant.adhesion import AdhesionCondition, AdhesionCurve
from traction_plant.components import (
    ActuatorParameters,
    AdhesionProfile,
    SensorParameters,
    TrainParameters,
)
from traction_plant.drivetrain import DriveTrain
from traction_plant.simulation import BatchSimulator, PlantConfig, ReferenceSimulator, Simulator

IDEAL_SENSOR = SensorParameters(encoder_counts_per_rev=0, speed_noise_std_rad_s=0.0)


def _operating_point_mode2_hz(cfg: PlantConfig, gradient_s_m: float) -> tuple[float, float]:
    """Frequency and real part of the 2nd oscillatory mode at the operating point (Eq. 3.2)."""
    p = cfg.drivetrain
    d_ad = p.wheel_radius_m**2 * cfg.train.wheel_load_n * gradient_s_m
    a, _ = DriveTrain(p).state_space((d_ad, d_ad))
    ev = scipy.linalg.eigvals(a)
    osc = sorted((e for e in ev if e.imag > 1.0), key=lambda e: e.imag)
    return osc[1].imag / (2 * np.pi), osc[1].real


def _envelope(x: np.ndarray) -> np.ndarray:
    b, a = scipy.signal.butter(2, [30, 120], btype="band", fs=1000.0)
    return np.abs(scipy.signal.hilbert(scipy.signal.filtfilt(b, a, x)))


def test_integrator_matches_solve_ivp_on_a_slip_stick_event() -> None:
    """2 s start-up into slip-stick on curve (III), same discrete PI, DOP853 at rtol 1e-9."""
    cfg = plant_config(sensor=IDEAL_SENSOR)
    rec = run_pi(cfg, 2.0, ramp_hold(0.75))
    ref = ReferenceSimulator(cfg, rtol=1e-9, atol=1e-9)
    rw, gear, integ = cfg.drivetrain.wheel_radius_m, 4.0, 0.0
    t67 = np.zeros(2000)
    for k in range(2000):
        t67[k] = ref.wheelset_shaft_torque_nm()
        v = ref.z[ref.model.i_v]
        err = (v + 0.75 * min(1.0, k * cfg.dt_s / 0.4)) / rw * gear - ref.measured_motor_speed_rad_s
        integ += KP_NMS_PER_RAD / TN_S * err * cfg.dt_s
        cmd = KP_NMS_PER_RAD * err + integ
        if abs(cmd) > cfg.actuator.torque_limit_nm:
            integ -= KP_NMS_PER_RAD / TN_S * err * cfg.dt_s
            cmd = float(np.clip(cmd, -1e4, 1e4))
        ref.advance(cmd)
    amp = amplitude(t67[1000:])
    assert amp > 30e3, "the run must contain a real slip-stick event"
    assert np.max(np.abs(t67 - rec["t67"])) < 0.01 * amp


@pytest.mark.parametrize("backlash", [False, True])
def test_energy_balance_closes(backlash: bool) -> None:
    """Motor work = kinetic + elastic energy + dissipated + work on the rail (within 0.5 %)."""
    cfg = plant_config(sensor=IDEAL_SENSOR)
    cfg = _with_backlash(cfg) if backlash else cfg
    sim = BatchSimulator(cfg, 1, track_energy=True)
    sim.set_brake_torques(np.array([50.0, 20.0]))  # brakes dissipate too
    e0 = sim.stored_energy()[0]
    integ = 0.0
    for k in range(1500):
        z = sim.z[0]
        w_ref = (z[sim.model.i_v] + 0.75 * min(1.0, k / 400)) / cfg.drivetrain.wheel_radius_m * 4.0
        err = w_ref - z[0]
        integ += KP_NMS_PER_RAD / TN_S * err * cfg.dt_s
        sim.advance(np.array([np.clip(KP_NMS_PER_RAD * err + integ, -1e4, 1e4)]))
    e = sim.energy
    stored = sim.stored_energy()[0] - e0
    balance = e["motor"][0] - (stored + e["dissipated"][0] + e["rail"][0])
    assert e["motor"][0] > 1e5
    assert abs(balance) < 0.005 * e["motor"][0]
    # this axle's rail work splits into its share of the train work and slip losses
    assert 0 < e["train"][0] / cfg.train.n_axles < e["rail"][0]


def _with_backlash(cfg: PlantConfig, width_rad: float = 2e-3) -> PlantConfig:
    p = cfg.drivetrain
    shafts = tuple(dataclasses.replace(s, backlash_rad=width_rad) if s.name in ("2-3", "3-8") else s for s in p.shafts)
    return dataclasses.replace(cfg, drivetrain=dataclasses.replace(p, shafts=shafts))


@pytest.mark.parametrize("backlash", [False, True])
def test_batch_and_single_simulators_agree(backlash: bool) -> None:
    """Two implementations of the same equations (scalar floats vs stacked arrays)."""
    cfg = plant_config(sensor=IDEAL_SENSOR)
    cfg = _with_backlash(cfg) if backlash else cfg
    single = Simulator(cfg)
    batch = BatchSimulator(cfg, 3)
    single.set_brake_torques(np.array([2000.0, 1000.0]))
    batch.set_brake_torques(np.array([2000.0, 1000.0]))
    for step in range(300):
        # smooth commands keep the gears in contact: rattling through the dead band is an
        # impact oscillator, chaotic enough that two roundings of one equation drift apart
        cmd = 5000.0 + 2000.0 * math.sin(step / 9.0)
        single.advance(cmd)
        batch.advance(np.full(3, cmd))
    # with backlash the gears start centred in the dead band and rattle once: rounding
    # differences at the impacts stay bounded (about 1e-6) but are no longer 1e-12
    tol = 1e-5 if backlash else 1e-10
    np.testing.assert_allclose(batch.z, np.tile(single.state, (3, 1)), rtol=tol, atol=tol)


def test_both_simulators_check_brake_torques_alike() -> None:
    """One drive takes any array of one torque per brake; a batch one per brake, or one per brake and drive;
    both refuse the wrong count (naming the brakes and the shape) and a non-finite torque, keeping theirs."""
    cfg = plant_config(sensor=IDEAL_SENSOR)
    single, batch = Simulator(cfg), BatchSimulator(cfg, 3)
    single.set_brake_torques(np.array([[2000.0], [1000.0]]))
    np.testing.assert_array_equal(single.brake_torques_nm, [2000.0, 1000.0])
    batch.set_brake_torques(np.array([2000.0, 1000.0]))
    np.testing.assert_array_equal(batch.brake_torques_nm, [[2000.0] * 3, [1000.0] * 3])
    per_drive = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    batch.set_brake_torques(per_drive)
    np.testing.assert_array_equal(batch.brake_torques_nm, per_drive)
    for sim in (single, batch):
        held = sim.brake_torques_nm.copy()
        with pytest.raises(SimulationError, match=r"need 2 brake torques \(brakes .*\), got shape \(3,\)"):
            sim.set_brake_torques(np.array([1.0, 2.0, 3.0]))
        with pytest.raises(SimulationError, match="brake torques must be finite"):
            sim.set_brake_torques(np.array([1.0, math.nan]))
        np.testing.assert_array_equal(sim.brake_torques_nm, held)


def test_backlash_torque_reversal_matches_solve_ivp() -> None:
    """A slow torque reversal through a 2 mrad gear dead band, against DOP853."""
    cfg = _with_backlash(plant_config(AdhesionCondition.DRY, sensor=IDEAL_SENSOR), width_rad=2e-3)
    sim, ref = Simulator(cfg), ReferenceSimulator(cfg, rtol=1e-8, atol=1e-8)
    md = sim.model
    k = cfg.drivetrain.shaft_index("2-3")
    ours, theirs = [], []
    for step in range(400):
        cmd = 3000.0 * math.cos(math.pi * step / 400)
        sim.advance(cmd)
        ref.advance(cmd)
        ours.append(sim.state[md.n + k])
        theirs.append(ref.z[md.n + k])
    theta = np.array(theirs)
    assert theta.min() < -1e-3 < 1e-3 < theta.max()  # the gear crossed the whole dead band
    assert np.max(np.abs(np.array(ours) - theta)) < 0.15 * np.ptp(theta)
    np.testing.assert_allclose(sim.state[: md.n], ref.z[: md.n], atol=0.05)


def test_backlash_dead_band_transmits_no_torque() -> None:
    """Eq. 2.8-2.9: inside the dead band the gear shaft carries only its damping torque."""
    cfg = _with_backlash(plant_config(sensor=IDEAL_SENSOR), width_rad=0.02)
    sim = Simulator(cfg)
    k = cfg.drivetrain.shaft_index("2-3")
    c = cfg.drivetrain.shafts[k].stiffness_nm_per_rad
    sim.advance(0.0)
    out = sim.outputs()
    theta = sim.state[sim.model.n + k]
    assert abs(theta) < 0.01
    damping_part = out.shaft_torques_nm[k]
    assert abs(damping_part) < 1e-3 * c * 0.01


@pytest.fixture(scope="module")
def fig3_5_runs() -> dict[float, dict[str, np.ndarray]]:
    cfg = plant_config()
    return {dv: run_pi(cfg, 3.0, ramp_hold(dv)) for dv in (0.6, 0.75, 0.9)}


def test_fig3_5_slip_stick_at_the_second_mode(
    fig3_5_runs: dict[float, dict[str, np.ndarray]],
) -> None:
    cfg = plant_config()
    for dv, rec in fig3_5_runs.items():
        tail = slice(2000, 3000)
        grad = float(np.median(rec["grad_i"][tail]))
        f_mode, _ = _operating_point_mode2_hz(cfg, grad)
        f_peak = dominant_frequency_hz(rec["t67"][tail], cfg.dt_s)
        assert f_peak == pytest.approx(f_mode, rel=0.03), dv
        # mostly in the wheelset shaft: its oscillation dwarfs the hollow shaft's
        assert amplitude(rec["t67"][tail]) > 3 * amplitude(
            rec["t45"][tail] - np.convolve(rec["t45"][tail], np.ones(50) / 50, mode="same")
        )


def test_fig3_5_saturated_amplitude_grows_with_slip(
    fig3_5_runs: dict[float, dict[str, np.ndarray]],
) -> None:
    amps = [amplitude(fig3_5_runs[dv]["t67"][2000:]) for dv in (0.6, 0.75, 0.9)]
    assert amps[0] < amps[1] < amps[2]
    assert amps[0] > 30e3 and amps[2] < 200e3  # the seed's +-50..120 kN*m frame


def test_fig3_6_faster_rise_and_higher_amplitude_on_curve_iii() -> None:
    rise = {}
    for cond in (AdhesionCondition.CURVE_I, AdhesionCondition.CURVE_III):
        rec = run_pi(plant_config(cond), 3.0, ramp_hold(0.75))
        env = _envelope(rec["t67"])
        sat = float(np.median(env[2500:]))
        # growth rate between 10 % and 60 % of saturation after the start-up transient
        t = rec["t"]
        sel = (t > 0.6) & (env > 0.1 * sat) & (env < 0.6 * sat)
        rise[cond] = np.polyfit(t[sel], np.log(env[sel]), 1)[0] if sel.sum() > 20 else math.inf
    assert rise[AdhesionCondition.CURVE_III] > rise[AdhesionCondition.CURVE_I] > 0
    seq = AdhesionProfile.sequence([(0.0, AdhesionCondition.CURVE_I), (3.0, AdhesionCondition.CURVE_III)])
    rec = run_pi(dataclasses.replace(plant_config(), adhesion=seq), 6.0, ramp_hold(0.75))
    env = _envelope(rec["t67"])
    assert np.median(env[5000:6000]) > 1.1 * np.median(env[2000:3000])


def test_second_mode_poles_move_right_and_cross_as_gradient_falls() -> None:
    cfg = plant_config()
    reals = [_operating_point_mode2_hz(cfg, g)[1] for g in np.linspace(0.0, -0.15, 16)]
    assert np.all(np.diff(reals) > 0)
    assert reals[0] < 0 < reals[-1]


def test_wheel_rail_damping_eq_3_2_follows_from_the_model() -> None:
    """d_ad = dz/domega = r_w^2 N dmu/d(dv), by finite differences of the simulated torque."""
    cfg = plant_config()
    sim = BatchSimulator(cfg, 1)
    md = sim.model
    z = sim.z.copy()
    z[0, md.ii] = (z[0, md.i_v] + 0.75) / md.rw
    u = np.zeros((1, md.n_nl))
    eps = 1e-6
    _, f0 = sim._nonlinear(z, u)
    z[0, md.ii] += eps
    _, f1 = sim._nonlinear(z, u)
    d_num = md.rw * (f1[0] - f0[0]) / eps  # z = F r_w (Eq. 2.17)
    grad = float(AdhesionCurve.for_condition(AdhesionCondition.CURVE_III).gradient(0.75))  # the curve's own law
    assert d_num == pytest.approx(md.rw**2 * cfg.train.wheel_load_n * grad, rel=1e-4)


def test_actuator_is_a_second_order_lag_with_dead_time() -> None:
    act = ActuatorParameters(bandwidth_hz=200, damping=0.7, dead_time_s=0.5e-3)
    cfg = dataclasses.replace(plant_config(sensor=IDEAL_SENSOR), actuator=act, initial_speed_m_s=0.0)
    sim = Simulator(cfg)
    te = []
    for _ in range(20):
        sim.advance(1000.0)
        te.append(sim.outputs().electromagnetic_torque_nm)
    tau = act.time_constant_s
    lag = scipy.signal.lti([1.0], [tau**2, 2 * act.damping * tau, 1.0])
    t = np.arange(0, 41) * 0.5e-3  # lsim starts at T[0] = 0 (the end of the dead time)
    _, y = scipy.signal.step(lag, T=t)
    # sample k + 1 ms after the step is t = (k + 1) ms - t_d after the dead time
    np.testing.assert_allclose(te, 1000.0 * y[1::2][:20], rtol=0, atol=1e-3)


def test_encoder_quantises_the_speed() -> None:
    sensor = SensorParameters(encoder_counts_per_rev=4096, speed_noise_std_rad_s=0.0)
    sim = Simulator(plant_config(sensor=sensor))
    q = sensor.angle_quantum_rad / 1e-3
    for _ in range(50):
        sim.advance(3000.0)
        meas = sim.outputs().measured_motor_speed_rad_s
        assert meas / q == pytest.approx(round(meas / q), abs=1e-6)


def test_bad_inputs_get_clear_errors() -> None:
    sim = Simulator(plant_config())
    with pytest.raises(SimulationError, match="torque reference must be finite, got nan"):
        sim.advance(float("nan"))
    with pytest.raises(ParameterError, match=r"PlantConfig\.dt_s .* got 0\.5"):
        dataclasses.replace(plant_config(), dt_s=0.5)
    with pytest.raises(ParameterError, match=r"TrainParameters\.n_axles .* got 0"):
        TrainParameters(n_axles=0)
    with pytest.raises(ParameterError, match=r"ActuatorParameters\.bandwidth_hz .* got -1"):
        ActuatorParameters(bandwidth_hz=-1)
    with pytest.raises(ParameterError, match="unknown adhesion condition 'soapy'"):
        AdhesionCondition.parse("soapy")


def test_every_plant_parameter_is_described_and_in_the_shipped_file() -> None:
    import yaml

    from traction_plant.config import PLANT_PARAMETER_DEFAULTS, PLANT_PARAMETER_DESCRIPTIONS

    assert set(PLANT_PARAMETER_DESCRIPTIONS) == set(PLANT_PARAMETER_DEFAULTS)
    shipped = Path(__file__).resolve().parents[2] / "src/traction_plant/config/plant.yaml"
    tree = yaml.safe_load(shipped.read_text())["/**"]["ros__parameters"]
    from tests._support.contract import flatten

    values = flatten(tree)
    assert set(values) == set(PLANT_PARAMETER_DEFAULTS)
    from traction_plant.config import plant_config_from_parameters

    plant_config_from_parameters(values)  # the shipped file is valid


def test_noise_sources_are_seeded_and_wheels_can_differ() -> None:
    """Adhesion fluctuation and encoder noise repeat for a seed; the wheels can see other curves."""
    from traction_plant.config import plant_config_from_parameters

    def run(seed: int) -> tuple[np.ndarray, np.ndarray, float, float]:
        cfg, _ = plant_config_from_parameters(
            {
                "seed": seed,
                "adhesion.fluctuation_std": 0.05,
                "adhesion.direct_gradient_offset_s_m": 0.03,
            }
        )
        sim = Simulator(cfg)
        mu, meas = [], []
        for k in range(800):
            sim.advance(6000.0 if k > 50 else 0.0)
            out = sim.outputs()
            mu.append(out.indirect_adhesion_coefficient)
            meas.append(out.measured_motor_speed_rad_s)
        grad = (out.direct_adhesion_gradient_s_m, out.indirect_adhesion_gradient_s_m)
        return np.array(mu), np.array(meas), *grad

    a, b, c = run(1), run(1), run(2)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert np.max(np.abs(a[0] - c[0])) > 1e-3 and np.max(np.abs(a[1] - c[1])) > 1e-3
    # relative fluctuation of the adhesion force is about the configured 5 %
    cfg, _ = plant_config_from_parameters({"seed": 1})
    quiet = Simulator(cfg)
    mu_q = []
    for k in range(800):
        quiet.advance(6000.0 if k > 50 else 0.0)
        mu_q.append(quiet.outputs().indirect_adhesion_coefficient)
    rel = (a[0][400:] - np.array(mu_q)[400:]) / np.array(mu_q)[400:]
    assert 0.02 < np.std(rel) < 0.1
    # direct wheel on a gentler falling branch than the indirect one (same slip region)
    assert a[2] != pytest.approx(a[3])
