"""Group axle control (seed Sec. 2.1.1): the sum/difference decomposition against the full two-axle loop,
the rigid creep against its closed form, and what the machines' slope can and cannot damp."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import linear_sum_assignment

from traction_bringup.cli import main as traction_main
from traction_contract.errors import ParameterError
from traction_controller.group_control import (
    MachinePair,
    difference_event_growth_rate_1_s,
    difference_limit,
    difference_mode,
    group_limits,
    modal_damping_ratios,
    mode_eigenvalues,
    required_damping_factor,
    two_axle_closed_loop,
    with_damping_factor,
)
from traction_controller.linear_analysis import adhesion_damping_nms_per_rad, damping_limit, linear_plant, pi_controller
from traction_controller.schemes import lookup
from traction_controller.speed import PIParameters
from traction_controller.tuning import design_model_for
from traction_plant.drivetrain import DriveTrain, DriveTrainParameters
from traction_plant.params_io import load_drivetrain
from traction_plant.vehicle import load_vehicle

JAPANESE = load_vehicle("bobobo_japanese")
TRAIN = JAPANESE.train(10 * JAPANESE.locomotive_mass_kg)
PI = pi_controller(2000.0, 0.05)


@pytest.mark.parametrize("name", ["axle_hung", "branched"])
@pytest.mark.parametrize("k_s", [0.0, 2000.0])
def test_modes_are_the_two_axle_loop(name: str, k_s: float) -> None:
    """The union of the sum and difference modes' eigenvalues is the full two-axle loop's, one to one."""
    params = load_drivetrain(name)
    plant = linear_plant(params, -0.05, train=TRAIN)
    machines = MachinePair(k_s)
    full = scipy.linalg.eigvals(two_axle_closed_loop(plant, PI, params, machines))
    sum_mode, diff_mode = mode_eigenvalues(plant, PI, params, machines)
    parts = np.concatenate([sum_mode, diff_mode])
    assert parts.size == full.size
    cost = np.abs(parts[:, None] - full[None, :])
    rows, cols = linear_sum_assignment(cost)
    assert float(cost[rows, cols].max()) < 1e-7


def test_torque_sources_let_the_wheelsets_creep_apart() -> None:
    """With ``k_s = 0`` the difference mode's real pole is the rigid creep ``-2 d_ad v_w^2 / sum J v^2``."""
    params = load_drivetrain("axle_hung")
    g = -0.08
    dt = DriveTrain(params)
    v = dt.rigid_mode
    d_ad = adhesion_damping_nms_per_rad(g, params.wheel_radius_m, TRAIN)
    v_w = v[params.direct_wheel - 1]
    assert v[params.indirect_wheel - 1] == pytest.approx(v_w)
    creep_1_s = -2 * d_ad * v_w**2 / float(np.sum(dt.j_kgm2 * v**2))  # the contact adds -d_ad omega
    assert creep_1_s > 0
    lam = scipy.linalg.eigvals(difference_mode(linear_plant(params, g, train=TRAIN), params, MachinePair(0.0)))
    real = lam[(abs(lam.imag) < 1e-12) & (abs(lam) > 1.0)]
    assert real.size == 1
    assert math.log(float(real[0].real)) / 1e-3 == pytest.approx(creep_1_s, rel=0.02)
    limit, hz = difference_limit(params, MachinePair(0.0), train=TRAIN)
    assert limit == 0.0 and hz == pytest.approx(0.0, abs=1e-9)


def test_machines_slope_damps_the_axle_hung_not_the_cardan_wheelset_mode() -> None:
    """The machines' slope acts at the motor: it moves the axle-hung's limit (its motor swings in its
    first mode) and hardly the branched cardan drive's, whose 65 Hz wheelset mode the rubber isolates."""
    limits = {}
    for name in ("axle_hung", "branched"):
        params = load_drivetrain(name)
        limits[name] = [difference_limit(params, MachinePair(k), train=TRAIN)[0] for k in (1000.0, 2000.0, 4000.0)]
    hung, cardan = limits["axle_hung"], limits["branched"]
    assert hung[0] > hung[1] > hung[2]  # more slope, more negative limit
    assert hung[0] - hung[2] > 0.05  # 0.069 s/m
    assert abs(cardan[0] - cardan[2]) < 0.2 * (hung[0] - hung[2])  # 0.013 s/m
    _, hz = difference_limit(load_drivetrain("branched"), MachinePair(2000.0), train=TRAIN)
    assert hz == pytest.approx(65.4, abs=1.0)  # the seed's second mode (Tab. 3.1)


def test_group_limit_is_the_weaker_mode_and_the_sum_mode_the_one_axle_limit() -> None:
    params = load_drivetrain("axle_hung")
    machines = MachinePair(2000.0)
    limits = group_limits(params, PI, machines, train=TRAIN)
    assert limits.sum_s_per_m == damping_limit(params, PI, train=TRAIN)
    assert limits.group_s_per_m == max(limits.sum_s_per_m, limits.difference_s_per_m)
    # just inside the group limit both modes are stable, just beyond it one is not
    for g, inside in ((limits.group_s_per_m + 2e-3, True), (limits.group_s_per_m - 2e-3, False)):
        plant = linear_plant(params, g, train=TRAIN)
        radius = max(abs(scipy.linalg.eigvals(two_axle_closed_loop(plant, PI, params, machines))))
        assert bool(radius < 1.0) is inside


def test_damping_factor_scales_modal_damping_and_moves_the_limit() -> None:
    params = load_drivetrain("axle_hung")
    base, doubled = modal_damping_ratios(params), modal_damping_ratios(with_damping_factor(params, 2.0))
    np.testing.assert_allclose(doubled[:, 0], base[:, 0], rtol=1e-3)  # light damping: frequencies kept
    np.testing.assert_allclose(doubled[:, 1], 2 * base[:, 1], rtol=0.02)
    machines = MachinePair(2000.0)

    def limit(p: DriveTrainParameters) -> float:
        return difference_limit(p, machines, train=TRAIN)[0]

    factor = required_damping_factor(params, limit, -0.12)
    assert factor is not None and factor > 1.0
    assert limit(with_damping_factor(params, factor)) <= -0.12
    assert limit(with_damping_factor(params, factor / 1.03)) > -0.12
    assert required_damping_factor(params, limit, -0.01) == 1.0


def test_bad_input_names_the_field() -> None:
    with pytest.raises(ParameterError, match="torque_slip_slope_nms_per_rad"):
        MachinePair(-1.0)
    with pytest.raises(ParameterError, match="pole_pairs"):
        MachinePair.from_rating(9000.0, 1.5, 0)
    with pytest.raises(ParameterError, match="rated_slip_frequency_hz"):
        MachinePair.from_rating(9000.0, 0.0, 2)
    with pytest.raises(ParameterError, match="target_s_m"):
        required_damping_factor(load_drivetrain("axle_hung"), lambda p: -0.1, 0.05)
    assert MachinePair.from_rating(9000.0, 1.5, 2).torque_slip_slope_nms_per_rad == pytest.approx(
        9000.0 * 2 / (2 * math.pi * 1.5)
    )


def test_command_prints_both_modes(capsys: pytest.CaptureFixture[str]) -> None:
    assert traction_main(["group-control", "--drivetrain", "branched", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["vehicle"] == "bobobo_japanese" and out["drivetrain"] == "branched"
    assert out["group_limit_s_per_m"] == max(out["sum_mode_limit_s_per_m"], out["difference_mode_limit_s_per_m"])
    assert out["difference_mode_limit_torque_sources_s_per_m"] == 0.0
    assert out["target_s_per_m"] == -0.12
    assert traction_main(["group-control", "--target", "IV"]) == 2
    assert "IV" in capsys.readouterr().err


README = Path(__file__).resolve().parents[2] / "src" / "traction_controller" / "README.md"
HEADER = (
    "| drive | sum mode (standard PI) | difference mode | difference mode, k_s = 0 "
    "| damping factor: difference / group |"
)
DRIVES = {"axle-hung": "axle_hung", "branched": "branched"}


def _limit_and_hz(cell: str) -> tuple[float, float | None]:
    m = re.fullmatch(r"\s*([−-][0-9.]+|0) s/m(?: \(([0-9.]+) Hz\))?\s*", cell)
    assert m, cell
    return float(m.group(1).replace("−", "-")), None if m.group(2) is None else float(m.group(2))


def test_readme_table_is_what_the_command_prints(capsys: pytest.CaptureFixture[str]) -> None:
    """The controller README's group-control table, row by row, against ``traction group-control --json``."""
    lines = README.read_text().splitlines()
    start = lines.index(HEADER) + 2
    rows = [line for line in lines[start:] if line.startswith("|")][: len(DRIVES)]
    assert [r.split("|")[1].strip() for r in rows] == list(DRIVES)
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert traction_main(["group-control", "--drivetrain", DRIVES[cells[0]], "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert _limit_and_hz(cells[1]) == (out["sum_mode_limit_s_per_m"], out["sum_mode_unstable_hz"])
        assert _limit_and_hz(cells[2]) == (out["difference_mode_limit_s_per_m"], out["difference_mode_unstable_hz"])
        assert _limit_and_hz(cells[3])[0] == out["difference_mode_limit_torque_sources_s_per_m"]
        factors = [float(x) for x in cells[4].split("/")]
        assert factors == [out["damping_factor_difference_mode"], out["damping_factor_group"]]


def _factory(drivetrain: DriveTrainParameters, scheme: str) -> Callable[[], Callable[[float, float, float], float]]:
    entry = lookup(scheme)
    pi = PIParameters()
    model = design_model_for(drivetrain)
    tunings = entry.tune(drivetrain, model, pi)
    return lambda: entry.build(tunings, model, pi).step


def test_nonlinear_difference_event_grows_where_the_linearised_mode_says() -> None:
    """Two nonlinear plants, one controller on their mean: a difference-mode event decays inside the
    difference limit and grows beyond it, at the linearised rate (a second integrator), whatever the
    controller (the mode never reaches it)."""
    params = load_drivetrain("branched")
    machines = MachinePair(2000.0)
    limit, _ = difference_limit(params, machines, train=TRAIN)
    assert -0.075 < limit < -0.06
    absorber = _factory(params, "virtual_absorber")  # holds the sum mode far beyond (-0.16 s/m)
    rates = {g: difference_event_growth_rate_1_s(params, g, machines, absorber, train=TRAIN) for g in (-0.06, -0.075)}
    assert rates[-0.06][0] < -0.2 and rates[-0.075][0] > 0.2
    for nonlinear, linear in rates.values():
        assert nonlinear == pytest.approx(linear, abs=0.02)
    standard = difference_event_growth_rate_1_s(params, -0.06, machines, _factory(params, "standard"), train=TRAIN)
    assert standard[0] == pytest.approx(rates[-0.06][0], abs=0.01)
    # the axle-hung drive's wheelset mode on two torque sources, where the standard PI still holds the sum
    hung = load_drivetrain("axle_hung")
    nonlinear, linear = difference_event_growth_rate_1_s(
        hung, -0.0175, MachinePair(0.0), _factory(hung, "standard"), train=TRAIN
    )
    assert linear > 0.05
    assert nonlinear == pytest.approx(linear, abs=0.02)
