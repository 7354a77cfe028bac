"""Drive-train model: the seed's eigenfrequencies, analytic cases, state space vs modes."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from traction_contract.errors import ModelError, ParameterError
from traction_plant.drivetrain import DriveTrain, DriveTrainParameters, Shaft
from traction_plant.params_io import DRIVETRAIN_NAMES, load_drivetrain

TAB_3_1_HZ = [22.78, 65.31, 117.5, 138.4, 204.5, 241.3, 391.6, 1045.0, 1130.0]
TAB_3_1_STRESSED = ["5-6", "6-7", "8-9", "3-4", "4-5", "1-2", "9-10", "2-3", "3-8"]
FIG_A4_HZ = [31.39, 68.22, 193.61, 560.84, 577.97, 1059.61]


def test_branched_new_matches_tab_3_1() -> None:
    p = load_drivetrain("branched")
    assert p.n_inertias == 10
    modal = DriveTrain(p).modal_analysis()
    assert modal.frequencies_hz[0] == pytest.approx(0.0, abs=1e-3)
    np.testing.assert_allclose(modal.frequencies_hz[1:], TAB_3_1_HZ, rtol=0.005)
    assert modal.most_stressed() == [None, *TAB_3_1_STRESSED]


def test_branched_has_19_states_eq_2_10() -> None:
    a, b = DriveTrain(load_drivetrain("branched")).state_space()
    assert a.shape == (19, 19) and b.shape == (19, 10)


def test_branched_worn_and_aged_matches_sec_4_3_4() -> None:
    p = load_drivetrain("branched", wheel_radius_ratio=0.898, rubber_stiffness_ratio=2.25)
    f = DriveTrain(p).modal_analysis().frequencies_hz
    np.testing.assert_allclose(f[1:3], [30.9, 81.6], rtol=0.02)


def test_wheel_inertia_follows_the_documented_wear_law() -> None:
    new = load_drivetrain("branched")
    worn = new.with_wear(wheel_radius_ratio=0.9)
    f = new.wheel_disc_inertia_fraction
    ratio = worn.effective_inertias_kgm2() / new.effective_inertias_kgm2()
    expected = np.ones(10)
    expected[[5, 6]] = (1 - f) + f * 0.9**4
    np.testing.assert_allclose(ratio, expected, rtol=1e-12)
    aged = new.with_wear(rubber_stiffness_ratio=2.0)
    c_ratio = aged.effective_stiffnesses_nm_per_rad() / new.effective_stiffnesses_nm_per_rad()
    np.testing.assert_allclose(c_ratio, [2.0 if s.rubber else 1.0 for s in new.shafts])
    assert {s.name for s in new.shafts if s.rubber} == {"3-4", "5-6"}


def test_curved_tooth_matches_fig_a4_with_j7() -> None:
    p = load_drivetrain("unbranched_curved_tooth")
    assert p.inertias_kgm2[6] == pytest.approx(110.7)
    f = DriveTrain(p).modal_analysis().frequencies_hz
    np.testing.assert_allclose(f[1:], FIG_A4_HZ, rtol=0.005)


@pytest.mark.parametrize("name", DRIVETRAIN_NAMES)
def test_every_drive_is_plausible(name: str) -> None:
    p = load_drivetrain(name)
    dt = DriveTrain(p)
    assert dt.gear_ratio() == pytest.approx(4.0)
    assert p.wheel_radius_new_m == pytest.approx(0.575)
    # referred to one speed, the motor rotor dominates the wheels (Fig. 4.3a)
    j_ref = dt.j_kgm2 * dt.rigid_mode**2
    assert j_ref[p.motor - 1] > j_ref[p.direct_wheel - 1]
    # exactly one rigid-body mode; all others positive
    f = dt.modal_analysis().frequencies_hz
    assert f[0] < 1e-3 < f[1]


@pytest.mark.parametrize("ratio", [1.0, 0.25])
def test_two_inertia_analytic_frequency(ratio: float) -> None:
    """omega^2 = c (1/J2 + u^2/J1); for u = 1 that is c (J1 + J2) / (J1 J2)."""
    j1, j2, c = 12.0, 150.0, 3.0e6
    p = DriveTrainParameters(
        name="two",
        inertias_kgm2=(j1, j2),
        inertia_names=("a", "b"),
        shafts=(Shaft(1, 2, c, ratio=ratio),),
        direct_wheel=2,
        indirect_wheel=2,
        hollow_shaft="1-2",
        wheelset_shaft="1-2",
    )
    f = DriveTrain(p).modal_analysis().frequencies_hz
    omega = np.sqrt(c * (1 / j2 + ratio**2 / j1))
    assert f[1] == pytest.approx(omega / (2 * np.pi), rel=1e-12)
    if ratio == 1.0:
        assert omega == pytest.approx(np.sqrt(c * (j1 + j2) / (j1 * j2)))


@pytest.mark.parametrize("name", DRIVETRAIN_NAMES)
def test_undamped_state_space_eigenvalues_are_the_modal_frequencies(name: str) -> None:
    p = load_drivetrain(name)
    free = tuple(Shaft(s.a, s.b, s.stiffness_nm_per_rad, 0.0, s.ratio, rubber=s.rubber) for s in p.shafts)
    undamped = dataclasses.replace(p, shafts=free)
    dt = DriveTrain(undamped)
    a, _ = dt.state_space()
    ev = scipy.linalg.eigvals(a)
    assert np.max(np.abs(ev.real)) < 1e-6 * np.max(np.abs(ev))
    pos = np.sort(ev.imag[ev.imag > 1e-3]) / (2 * np.pi)
    np.testing.assert_allclose(pos, dt.modal_analysis().frequencies_hz[1:], rtol=1e-8)


def test_seed_state_space_is_similar_to_internal_form() -> None:
    dt = DriveTrain(load_drivetrain("branched"))
    a, _ = dt.state_space()
    am, bi, bz = dt.seed_state_space()
    np.testing.assert_allclose(
        np.sort_complex(scipy.linalg.eigvals(am)),
        np.sort_complex(scipy.linalg.eigvals(a)),
        rtol=1e-6,
        atol=1e-6,
    )
    assert bi.shape == (19,) and bz.shape == (19, 4)  # z1, z2, f1, f2
    # Eq. 2.3: the motor speed derivative is T_e / J1
    assert bi[0] == pytest.approx(1.0 / dt.j_kgm2[0])


def test_modal_energy_shares_sum_to_one() -> None:
    modal = DriveTrain(load_drivetrain("branched")).modal_analysis()
    np.testing.assert_allclose(modal.energy_shares[:, 1:].sum(axis=0), 1.0, rtol=1e-10)
    assert np.all(np.abs(modal.mode_shapes) <= 1.0 + 1e-12)


def test_bad_parameters_name_the_field_and_value(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match=r"shaft 1-2\.stiffness_nm_per_rad .* -5"):
        Shaft(1, 2, -5.0)
    with pytest.raises(ModelError, match="closes a loop"):
        DriveTrainParameters(
            name="loop",
            inertias_kgm2=(1.0, 1.0, 1.0),
            inertia_names=("a", "b", "c"),
            shafts=(Shaft(1, 2, 1.0), Shaft(2, 1, 1.0)),
            direct_wheel=2,
            indirect_wheel=3,
            hollow_shaft="1-2",
            wheelset_shaft="1-2",
        )
    with pytest.raises(ParameterError, match=r"rubber_stiffness_ratio .* got 0\.5"):
        load_drivetrain("branched", rubber_stiffness_ratio=0.5)
    with pytest.raises(ParameterError, match="unknown drive-train 'tram'"):
        load_drivetrain("tram")
    text = (Path(load_drivetrain.__code__.co_filename).parent / "data/drivetrains/axle_hung.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("wheel_radius_new_m:", "wheel_radius_nm: 1\nwheel_radius_new_m:"))
    with pytest.raises(ParameterError, match=r"bad\.yaml: unknown key\(s\) wheel_radius_nm"):
        load_drivetrain(bad)
    bad.write_text(text.replace("j_kgm2: 20.0", "j_kgm2: .nan"))
    with pytest.raises(ParameterError, match=r"inertias_kgm2\[1\] must be finite"):
        load_drivetrain(bad)
    good = tmp_path / "custom.yaml"
    good.write_text(text)
    assert load_drivetrain(good).name == "axle_hung"


def test_modes_command_json() -> None:
    exe = Path(sys.executable).parent / "traction"
    out = subprocess.run(
        [str(exe), "modes", "--drivetrain", "branched", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    data = json.loads(out.stdout)
    assert data["frequencies_hz"][0] == 0.0
    np.testing.assert_allclose(data["frequencies_hz"][1:], TAB_3_1_HZ, rtol=0.005)
    assert data["most_stressed"] == [None, *TAB_3_1_STRESSED]
    bad = subprocess.run([str(exe), "modes", "--drivetrain", "tram"], capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and "unknown drive-train 'tram'" in bad.stderr and "Traceback" not in bad.stderr
