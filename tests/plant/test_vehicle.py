"""The locomotive core: one train for N axles, the axle-load shift, the rail along the train, the vehicle files.

Each is checked against something computed another way: the load shift against the free-body equilibrium
solved as a linear system, the coupled train against the one-axle model of ``n_a`` equal axles and against
the momentum balance of the forces the adhesion law gives, the rail's curves against their own gradients.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from traction_contract.errors import ParameterError, SimulationError
from traction_plant.adhesion import REFERENCE_SLIP_M_S, AdhesionCondition, AdhesionCurve
from traction_plant.components import AdhesionProfile, SensorParameters, TrainParameters
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import BatchSimulator, PlantConfig, Simulator
from traction_plant.vehicle import (
    VEHICLE_DIR,
    AxleControl,
    RailConditions,
    VehicleParameters,
    VehicleSimulator,
    axle_load_shift_n,
    load_vehicle,
    starting_motor_torque_nm,
)

VEHICLES = ("bobo_eurosprinter", "bobobo_japanese")
IDEAL = SensorParameters(encoder_counts_per_rev=0, speed_noise_std_rad_s=0.0)


def _equilibrium_shift_n(v: VehicleParameters, forces_n: np.ndarray) -> np.ndarray:
    """The load changes from the free bodies, solved as one linear system (least norm where the body is
    statically indeterminate): unknowns the pivot loads dQ_b and the axle loads dN_j."""
    nb, na = v.n_bogies, v.axles_per_bogie
    x = v.pivot_positions_m()
    xi = v.axle_offsets_m()
    f_total, f_bogie = forces_n.sum(), forces_n.reshape(nb, na).sum(axis=1)
    rows, rhs = [], []
    n_unknown = nb + v.n_axles
    # body: vertical balance and moment about the pivots' height (upward pivot reactions -dQ_b on the body)
    rows.append(np.r_[np.ones(nb), np.zeros(v.n_axles)])
    rhs.append(0.0)
    rows.append(np.r_[x, np.zeros(v.n_axles)])
    rhs.append(-f_total * (v.coupler_height_m - v.pivot_height_m))
    for b in range(nb):
        vertical = np.zeros(n_unknown)
        vertical[b] = -1.0
        vertical[nb + b * na : nb + (b + 1) * na] = 1.0  # the wheels carry the pivot's extra load
        rows.append(vertical)
        rhs.append(0.0)
        if na > 1:
            moment = np.zeros(n_unknown)
            moment[nb + b * na : nb + (b + 1) * na] = xi  # about the pivot: wheel reactions' lever arms
            rows.append(moment)
            rhs.append(-f_bogie[b] * v.pivot_height_m)
    a, y = np.array(rows), np.array(rhs)
    # the determinate part exactly; the indeterminate body load: least norm in dQ (equal secondary springs)
    nullspace = np.linalg.svd(a)[2][np.linalg.matrix_rank(a) :]
    particular = np.linalg.lstsq(a, y, rcond=None)[0]
    if nullspace.size:
        weights = np.r_[np.ones(nb), np.zeros(v.n_axles)]
        k = nullspace @ np.diag(weights)
        particular = particular - nullspace.T @ np.linalg.lstsq(k @ nullspace.T, k @ particular, rcond=None)[0]
    return particular[nb:]


@pytest.mark.parametrize("name", VEHICLES)
def test_the_load_shift_is_the_free_bodies_equilibrium(name: str) -> None:
    v = load_vehicle(name)
    rng = np.random.default_rng(3)
    for forces in (np.full(v.n_axles, 75e3), rng.uniform(0.0, 90e3, v.n_axles)):
        shift = axle_load_shift_n(v, forces)
        assert shift.sum() == pytest.approx(0.0, abs=1e-6)
        np.testing.assert_allclose(shift, _equilibrium_shift_n(v, forces), rtol=1e-9, atol=1e-6)
    # traction unloads the leading axle most, and the leading axle of every bogie against its trailing one
    shift = axle_load_shift_n(v, np.full(v.n_axles, 50e3))
    assert int(np.argmin(shift)) == 0
    pairs = shift.reshape(v.n_bogies, v.axles_per_bogie)
    assert np.all(pairs[:, 0] < pairs[:, 1])


def test_the_bobo_load_shift_is_the_textbook_formula() -> None:
    """Bo'Bo': dN = -+F (h_c - h_p) / (2 L) -+ F_b h_p / a (module docstring), by hand."""
    v = load_vehicle("bobo_eurosprinter")
    f = 300e3
    body = f * (v.coupler_height_m - v.pivot_height_m) / (2 * v.pivot_spacing_m)
    bogie = f / 2 * v.pivot_height_m / v.bogie_wheelbase_m
    want = [-body - bogie, -body + bogie, body - bogie, body + bogie]
    np.testing.assert_allclose(axle_load_shift_n(v, np.full(4, f / 4)), want, rtol=1e-12)


def test_the_japanese_groups_pair_the_axles_whose_load_shifts_are_most_alike() -> None:
    """Fig. 2.8: the drives with equivalent conditions under the load shift share an inverter. Of all the
    pairings of six axles, the file's is the one whose worst pair differs least."""
    v = load_vehicle("bobobo_japanese")
    assert v.control is AxleControl.GROUP
    shift = axle_load_shift_n(v, np.full(v.n_axles, 1.0))

    def pairings(axles: list[int]) -> list[list[tuple[int, int]]]:
        if not axles:
            return [[]]
        first, out = axles[0], []
        for other in axles[1:]:
            rest = [a for a in axles[1:] if a != other]
            out += [[(first, other), *p] for p in pairings(rest)]
        return out

    def worst(p: list[tuple[int, int]]) -> float:
        return max(abs(shift[i - 1] - shift[j - 1]) for i, j in p)

    every = pairings(list(range(1, 7)))
    assert len(every) == 15
    best = min(every, key=worst)
    assert sorted(tuple(sorted(g)) for g in v.groups) == sorted(best)


def test_the_vehicle_files_lie_inside_tab_2_1() -> None:
    euro, japan = load_vehicle("bobo_eurosprinter"), load_vehicle("bobobo_japanese")
    assert 20.0 <= euro.axle_load_t <= 22.5 and 280 <= euro.starting_tractive_effort_kn <= 420
    assert 4 <= euro.n_axles <= 6 and euro.control is AxleControl.INDIVIDUAL
    assert japan.axle_load_t == 16.8 and 330 <= japan.starting_tractive_effort_kn <= 460
    assert 6 <= japan.n_axles <= 8 and set(japan.drivetrains) == {"axle_hung"}
    assert euro.locomotive_mass_kg == pytest.approx(86_000.0)  # the class 1016 the drive files assume


def test_each_drives_torque_limit_gives_the_starting_tractive_effort() -> None:
    """n motors at T_max through the gear pull F_st at the new wheels' radius (the Bo'Bo' by hand: 300 kN,
    four axles, i_g 4, 0.575 m)."""
    from traction_plant.drivetrain import DriveTrain

    for name in ("bobo_eurosprinter", "bobobo_japanese"):
        v = load_vehicle(name)
        dt = load_drivetrain(v.drivetrains[0])
        t_max = starting_motor_torque_nm(v, dt)
        gear = DriveTrain(dt).gear_ratio()
        assert v.n_axles * t_max * gear / dt.wheel_radius_new_m == pytest.approx(v.starting_tractive_effort_kn * 1e3)
    assert starting_motor_torque_nm(load_vehicle("bobo_eurosprinter"), load_drivetrain("branched")) == pytest.approx(
        300e3 * 0.575 / (4 * 4.0)
    )


def test_the_rail_gets_cleaner_behind_the_leading_axle() -> None:
    lead = AdhesionCurve.for_condition(AdhesionCondition.CURVE_III)
    curves = RailConditions(0.025).curves(lead, 6)
    got = [float(c.gradient(REFERENCE_SLIP_M_S)) for c in curves]
    dry = AdhesionCurve.for_condition(AdhesionCondition.DRY)
    assert curves[0] is lead
    np.testing.assert_allclose(got[:4], [-0.12, -0.095, -0.07, -0.045], atol=1e-9)
    assert curves[5] == dry  # -0.12 + 5 * 0.025 = +0.005 is past the dry rail's gradient
    assert RailConditions(0.0).curves(lead, 3) == [lead, lead, lead]
    with pytest.raises(ParameterError, match=r"gradient_improvement_s_m_per_axle must be in \[0, 0.1\], got -0.01"):
        RailConditions(-0.01)


def test_a_set_rail_under_an_axle_replaces_the_rule_for_that_axle_only() -> None:
    """rail.axle_conditions: axle 3 on curve II, axle 4 on a -0.05 s/m branch (its slope at 0.75 m/s taken
    here by a central difference of mu), axle 2 by the improvement rule; the simulator's wheels carry them."""
    rail = RailConditions(0.02, RailConditions.parse_axle_conditions("3=II, 4=gradient:-0.05"))
    sim = VehicleSimulator(
        load_vehicle("bobo_eurosprinter"), _config("branched", AdhesionCondition.CURVE_III, 2e6), rail
    )
    two = AdhesionCurve.for_condition(AdhesionCondition.CURVE_II)
    for wheel in (0, 1):
        assert AdhesionCurve(*sim.batch.adhesion.curve(wheel, 2)) == two
        c4 = AdhesionCurve(*sim.batch.adhesion.curve(wheel, 3))
        h = 1e-6
        slope = (float(c4.mu(0.75 + h)) - float(c4.mu(0.75 - h))) / (2 * h)
        assert slope == pytest.approx(-0.05, abs=1e-6)
        assert float(AdhesionCurve(*sim.batch.adhesion.curve(wheel, 1)).gradient(REFERENCE_SLIP_M_S)) == pytest.approx(
            -0.10, abs=1e-9
        )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("7=II", "rail.axle_conditions names axle 7; bobo_eurosprinter has axles 1-4"),
        ("1=II", "axle 1 must be an axle number 2 or later"),
        ("3=II, 3=I", "axle 3 is given twice"),
        ("3=mud", "axle 3: unknown adhesion condition 'mud'"),
        ("3:II", "'3:II' is not AXLE=CONDITION"),
    ],
)
def test_a_set_rail_the_vehicle_cannot_take_is_refused_naming_the_axle(text: str, message: str) -> None:
    with pytest.raises(ParameterError, match=re.escape(message)):
        rail = RailConditions(0.02, RailConditions.parse_axle_conditions(text))
        VehicleSimulator(load_vehicle("bobo_eurosprinter"), _config("branched", AdhesionCondition.CURVE_III, 2e6), rail)


def _config(drivetrain: str, condition: AdhesionCondition, train_mass_kg: float) -> PlantConfig:
    return PlantConfig(
        load_drivetrain(drivetrain),
        sensor=IDEAL,
        adhesion=AdhesionProfile.constant(condition),
        train=TrainParameters(train_mass_kg=train_mass_kg),
    )


def test_equal_axles_on_one_rail_are_the_one_axle_model_of_n_equal_axles() -> None:
    """Eq. 2.16 assumes n_a axles transmitting the same force: four equal axles of the vehicle, without load
    shift and on one rail, are the one-axle model with n_a = 4."""
    v = load_vehicle("bobo_eurosprinter")
    cfg = _config("branched", AdhesionCondition.CURVE_II, 1.5e6)
    vehicle = VehicleSimulator(v, cfg, RailConditions(0.0), load_shift=False)
    one = BatchSimulator(vehicle.cfg, 1)
    assert vehicle.cfg.train.n_axles == 4
    for k in range(1500):
        torque = 8000.0 * min(1.0, k / 500)
        vehicle.advance(np.full(4, torque))
        one.advance(np.array([torque]))
    np.testing.assert_allclose(vehicle.z, np.repeat(one.z, 4, axis=0), rtol=1e-11, atol=1e-9)


def test_each_axles_outputs_are_the_one_axle_simulators_with_its_own_sensor() -> None:
    """Four equal axles on one rail, without load shift, with a quantising, noisy encoder and torque estimate:
    axle 1's outputs are the one-axle Simulator's of the same seed (n_a = 4; its sensors draw what one drive
    draws), every axle's ground truth equals axle 1's, and the other axles' sensors draw their own noise."""
    v = load_vehicle("bobo_eurosprinter")
    sensor = SensorParameters(encoder_counts_per_rev=1024, speed_noise_std_rad_s=0.05, torque_noise_std_nm=40.0)
    cfg = PlantConfig(
        load_drivetrain("branched"),
        sensor=sensor,
        adhesion=AdhesionProfile.constant(AdhesionCondition.CURVE_II),
        train=TrainParameters(train_mass_kg=1.5e6),
        seed=3,
    )
    vehicle = VehicleSimulator(v, cfg, RailConditions(0.0), load_shift=False)
    one = Simulator(vehicle.cfg)
    for k in range(800):
        a, b = vehicle.outputs(1), one.outputs()  # every step, as a node publishes (each draws a torque estimate)
        if k % 50 == 0 or k == 799:
            for name in ("inertia_speeds_rad_s", "shaft_torques_nm"):
                np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-9, atol=1e-6)
            for name in (
                "measured_motor_speed_rad_s",
                "estimated_torque_nm",
                "direct_wheel_slip_m_s",
                "indirect_adhesion_coefficient",
                "wheelset_shaft_torque_nm",
                "train_speed_m_s",
                "train_acceleration_m_s2",
                "distance_m",
                "direct_adhesion_gradient_s_m",
            ):
                assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-9, abs=1e-7), (k, name)
            assert (a.step, a.adhesion_condition) == (b.step, b.adhesion_condition)
            four = vehicle.outputs(4)
            np.testing.assert_allclose(four.shaft_torques_nm, a.shaft_torques_nm, rtol=1e-9, atol=1e-6)
            if k > 0:
                assert four.measured_motor_speed_rad_s != a.measured_motor_speed_rad_s
                assert four.estimated_torque_nm != a.estimated_torque_nm
        torque = 8000.0 * min(1.0, k / 300)
        vehicle.advance(np.full(4, torque))
        one.advance(torque)
    np.testing.assert_array_equal(vehicle.current_tractive_forces_n, vehicle.tractive_forces_n())
    with pytest.raises(SimulationError, match=r"axle must be 1\.\.4, got 5"):
        vehicle.outputs(5)


def test_the_train_speed_follows_the_sum_of_the_axles_forces() -> None:
    """Momentum: m_t dv = (sum_i F_i - F_res) dt, with F_i from each axle's state through its own adhesion
    law and load (recomputed outside the integrator), on unequal axles: different torques, rails, loads."""
    v = load_vehicle("bobo_eurosprinter")
    cfg = _config("branched", AdhesionCondition.CURVE_III, 400e3)
    sim = VehicleSimulator(v, cfg, RailConditions(0.03))
    torques = np.array([6000.0, 7000.0, 8000.0, 9000.0])
    dt, m = sim.cfg.dt_s, sim.cfg.train.train_mass_kg
    v0, impulse = sim.train_speed_m_s, 0.0
    prev = sim.tractive_forces_n().sum() - sim.cfg.train.resistance(sim.train_speed_m_s)
    for k in range(2000):
        sim.advance(torques * min(1.0, k / 300))
        now = sim.tractive_forces_n().sum() - sim.cfg.train.resistance(sim.train_speed_m_s)
        impulse += 0.5 * dt * (prev + now)
        prev = now
    assert sim.train_speed_m_s > v0
    assert sim.train_speed_m_s - v0 == pytest.approx(impulse / m, rel=2e-3)
    speeds = sim.z[:, sim.model.i_v]
    assert np.all(speeds == speeds[0])  # one train speed


def test_the_axle_loads_follow_the_formula_and_the_leading_axle_slips_first() -> None:
    """A torque ramp on one rail (curve I on every axle): every period's axle loads are the static load plus
    the formula's shift at the previous period's forces, and the leading axle, the most unloaded, passes
    its adhesion maximum first."""
    v = load_vehicle("bobo_eurosprinter")
    cfg = _config("branched", AdhesionCondition.CURVE_I, 1.5e6)
    sim = VehicleSimulator(v, cfg, RailConditions(0.0))
    peak_slip_m_s = AdhesionCurve.for_condition(AdhesionCondition.CURVE_I).peak()[0]
    past_peak: list[int | None] = [None] * v.n_axles
    for k in range(3000):
        before = sim.tractive_forces_n()
        sim.advance(np.full(v.n_axles, 4.0 * k))
        want = v.static_axle_load_n + axle_load_shift_n(v, before)
        np.testing.assert_allclose(sim.axle_loads_n, want, rtol=1e-12)
        slips = (sim.model.sel @ sim.z.T).min(axis=0)  # the smaller of each axle's two wheel slips
        for i in range(v.n_axles):
            if past_peak[i] is None and slips[i] > peak_slip_m_s:
                past_peak[i] = k
    print(f"\nsteps at which each axle passed its adhesion maximum: {past_peak}")
    assert past_peak[0] is not None, past_peak
    assert all(s is None or s > past_peak[0] for s in past_peak[1:]), past_peak
    # and the others in the order of their loads, the lightest first (loads 1 < 3 < 2 < 4 under traction)
    passed = [i for i in np.argsort(sim.axle_loads_n) if past_peak[i] is not None]
    assert passed == sorted(passed, key=lambda i: past_peak[i]) and len(passed) >= 3, past_peak
    assert sim.axle_loads_n[0] < v.static_axle_load_n < sim.axle_loads_n[-1]


def _write(tmp_path: Path, **change: object) -> Path:
    data = yaml.safe_load((VEHICLE_DIR / "bobo_eurosprinter.yaml").read_text())
    data.update(change)
    path = tmp_path / "v.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"n_axles": 6}, r"drivetrains lists 6 drives for n_axles = 6|groups: axle\(s\) \[5, 6\] in no group"),
        ({"drivetrains": ["branched"] * 3}, r"drivetrains lists 3 drives for n_axles = 4"),
        ({"groups": [[1], [2], [2], [4]]}, r"groups names axle 2 twice \(groups 2 and 3\)"),
        ({"groups": [[1], [2], [3]]}, r"groups: axle\(s\) \[4\] in no group"),
        ({"groups": [[1], [2], [3], [9]]}, r"groups\[4\] names axle 9, not one of 1-4"),
        ({"coupler_height_m": -1.0}, r"coupler_height_m must be a positive number, got -1.0"),
        ({"bogie_wheelbase_m": 0.0}, r"bogie_wheelbase_m must be a positive number, got 0.0"),
        ({"control": "telepathic"}, r"control must be one of individual, group, got 'telepathic'"),
        ({"drivetrains": "maglev"}, r"drivetrains names 'maglev'"),
        ({"wheels": 8}, r"unknown field\(s\) wheels"),
        ({"groups": [[1, 2], [3, 4]]}, r"individual control drives 1 axle\(s\) per inverter"),
    ],
)
def test_a_bad_vehicle_file_is_refused_naming_the_file_and_the_field(
    tmp_path: Path, change: dict[str, object], message: str
) -> None:
    path = _write(tmp_path, **change)
    with pytest.raises(ParameterError, match=message) as err:
        load_vehicle(path)
    assert str(path) in str(err.value)


def test_an_unknown_vehicle_names_the_known_ones() -> None:
    known = "bobo_eurosprinter, bobobo_group_branched, bobobo_japanese"
    with pytest.raises(ParameterError, match=rf"no vehicle file 'bo_bo_x'.*{known}"):
        load_vehicle("bo_bo_x")


def test_an_axle_that_would_lift_off_stops_the_simulation_named() -> None:
    v = load_vehicle("bobo_eurosprinter")
    tall = VehicleParameters(**{**v.__dict__, "coupler_height_m": 40.0})
    sim = VehicleSimulator(tall, _config("branched", AdhesionCondition.DRY, 1.5e6), RailConditions(0.0))
    with pytest.raises(SimulationError, match=r"axle 1 lifts off: normal force -\d+ N"):
        for k in range(3000):
            sim.advance(np.full(4, 10.0 * k))
