"""``traction run`` of a locomotive: the Bo'Bo' on wet rail in the embedded and the onboard vehicle graph.

One run of each shape is shared by the checks that read it. The bag is read with rosbags (an independent
reader): every axle's topics and the vehicle's are there, nothing is lost, and lockstep makes the two shapes
bit-identical. The scenario's acceptance (Sec. 2.1: the leading axle, on the worst rail and the most
unloaded, goes into slip-stick first) is checked on the bag, and the refusals name the field.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from tests._support.runs import EXE, bag_series, shared_run
from traction_bringup.scenario import load_scenario, scenario_dir
from traction_contract.errors import ScenarioError
from traction_plant.vehicle import axle_load_shift_n, load_vehicle

pytestmark = pytest.mark.ros

SCENARIO = "bobo_wet_rail_standard"
AXLES = 4


def _embedded() -> tuple[Path, dict[str, Any]]:
    return shared_run(SCENARIO, "--single-process")


def _onboard() -> tuple[Path, dict[str, Any]]:
    return shared_run(SCENARIO)


def _loads_and_forces(bag: Path) -> tuple[np.ndarray, np.ndarray]:
    """Every step's axle loads and tractive forces ``(steps, axles)`` from vehicle/traction, read with rosbags."""
    from rosbags.highlevel import AnyReader

    loads, forces = [], []
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/vehicle/traction"]
        for conn, _t, raw in reader.messages(connections=conns):
            m: Any = reader.deserialize(raw, conn.msgtype)
            loads.append(np.asarray(m.axle_loads_n))
            forces.append(np.asarray(m.axle_tractive_forces_n))
    return np.asarray(loads), np.asarray(forces)


def test_a_vehicle_run_records_every_axle_and_the_vehicle_without_loss() -> None:
    bag, s = _embedded()
    assert s["status"] == "ok" and s["exit_code"] == 0 and not s["messages_lost"], s["error"]
    assert (s["vehicle"], s["axles"], s["mode"]) == ("bobo_eurosprinter", AXLES, "single-process")
    steps = round(load_scenario(SCENARIO).duration_s / 1e-3) + 1
    for axle in range(1, AXLES + 1):
        for topic in ("drive/feedback", "drive/torque_command", "plant/state", "estimator/virtual_sensors"):
            got = bag_series(bag, f"/axle{axle}/{topic}", ("step",))["step"]
            assert got == list(range(steps)), (axle, topic)
    traction = bag_series(bag, "/vehicle/traction", ("step", "tractive_effort_applied_n"))
    assert traction["step"] == list(range(steps))
    assert s["messages_recorded_per_topic"]["/clock"] == steps  # one clock for the vehicle
    assert [row["axle"] for row in s["per_axle"]] == list(range(1, AXLES + 1))
    te = s["tractive_effort"]
    assert 0 < te["mean_applied_kn"] < te["mean_available_kn"] and 0 < te["used_of_available"] < 1
    # the impulse is the applied effort read back by an independent reader, summed over the run
    assert te["impulse_kns"] == pytest.approx(sum(traction["tractive_effort_applied_n"]) * 1e-3 / 1e3, rel=1e-9)


def test_the_axle_loads_in_the_bag_follow_the_load_shift_formula() -> None:
    """Every step's axle loads are the static load plus the formula's shift at the previous step's forces
    (traction_plant.vehicle.axle_load_shift_n, recomputed here from the bag's forces)."""
    bag, _ = _embedded()
    v = load_vehicle("bobo_eurosprinter")
    loads, forces = _loads_and_forces(bag)
    for k in range(1, len(loads), 97):
        want = v.static_axle_load_n + axle_load_shift_n(v, forces[k - 1])
        np.testing.assert_allclose(loads[k], want, rtol=1e-12)
    assert int(np.argmin(loads[-1])) == 0  # under traction the leading axle is the most unloaded


def test_the_leading_axle_has_the_steepest_contact_and_the_strongest_slip_stick() -> None:
    """bobo_wet_rail_standard on its bag. The contact's negative damping is r_w^2 N_i dmu/dDv (Eq. 2.14 with the
    axle's own load), so the leading axle - curve III and the most unloaded - has the steepest effective
    gradient N_i/N_0 dmu/dDv at the held 0.75 m/s slip (recomputed here from plant/state and vehicle/traction),
    the strongest slip-stick, and the cleanest rail (axle 4) holds. The onset order of axles 1 and 2 is not
    asserted: the load shift (axle 2 carries about 14 % more than axle 1) cancels most of the rail's 0.02 s/m
    improvement (effective -0.109 against -0.103 s/m), and which of two so nearly equal growths crosses the
    monitor's threshold first is decided by each axle's encoder noise."""
    bag, s = _embedded()
    static_n = load_vehicle("bobo_eurosprinter").static_axle_load_n
    loads, _ = _loads_and_forces(bag)
    held = slice(700, 1100)  # the slip held at 0.75 m/s, before the slip-stick grows
    effective = []
    for axle in range(1, AXLES + 1):
        g = bag_series(bag, f"/axle{axle}/plant/state", ("indirect_adhesion_gradient_s_m",))
        grad = np.asarray(g["indirect_adhesion_gradient_s_m"])[held]
        effective.append(float(np.mean(grad * loads[held, axle - 1] / static_n)))
    assert int(np.argmin(effective)) == 0, effective
    rows = s["per_axle"]
    peaks = [row["max_t67_amplitude_nm"] for row in rows]
    assert rows[0]["vibration_events"] >= 1 and peaks[0] == max(peaks), peaks
    assert rows[-1]["vibration_events"] == 0  # the cleanest rail holds
    assert peaks[2] < 0.6 * peaks[0]  # axle 3, effective -0.076 s/m: weaker


def test_the_onboard_vehicle_is_bit_identical_to_the_embedded_one() -> None:
    """Lockstep across shapes: every axle's plant state and the vehicle's traction are the same numbers when
    each axle's control unit is its own process and the diagnostics another."""
    bag_e, _ = _embedded()
    bag_o, s = _onboard()
    assert s["status"] == "ok" and not s["messages_lost"] and s["mode"] == "graph vehicle_onboard", s["error"]
    fields = ("step", "wheelset_shaft_torque_nm", "indirect_wheel_slip_m_s", "electromagnetic_torque_nm")
    for axle in range(1, AXLES + 1):
        topic = f"/axle{axle}/plant/state"
        assert bag_series(bag_o, topic, fields) == bag_series(bag_e, topic, fields), axle
    te = ("step", "tractive_effort_applied_n", "tractive_effort_available_n")
    assert bag_series(bag_o, "/vehicle/traction", te) == bag_series(bag_e, "/vehicle/traction", te)


def test_the_virtual_absorber_holds_every_axle_and_pulls_more_than_passive_readhesion() -> None:
    """bobo_wet_rail_virtual_absorber's acceptance: no axle's T67 envelope exceeds half of the standard PI's
    peak, and the locomotive's tractive impulse over the run (int sum F_i dt, from vehicle/traction) is larger
    than with the PI and passive readhesion (bobo_wet_rail_passive), which stops the vibrations by taking
    torque off."""
    _, standard = _embedded()
    _, absorber = shared_run("bobo_wet_rail_virtual_absorber", "--single-process")
    _, passive = shared_run("bobo_wet_rail_passive", "--single-process")
    for s in (absorber, passive):
        assert s["status"] == "ok" and not s["messages_lost"], s["error"]
    peak = max(row["max_t67_amplitude_nm"] for row in standard["per_axle"])
    for row in absorber["per_axle"]:
        assert row["max_t67_amplitude_nm"] <= 0.5 * peak, (row, peak)
    assert absorber["tractive_effort"]["impulse_kns"] > passive["tractive_effort"]["impulse_kns"]


def test_a_start_on_dry_rail_shifts_the_loads_by_the_formula_and_the_leading_axle_meets_its_limit_first() -> None:
    """bobo_load_shift on its bag: the driver's lever ramps the tractive effort to the starting tractive effort
    (300 kN). The axle loads are the Bo'Bo' closed form of the load shift (written out here, not the plant's
    function) at the previous step's forces, and the adhesion each axle uses, F_i / (N_i mu_max) with mu_max
    the dry curve's peak found here by scipy, is highest on the most unloaded, leading axle at every level: it
    alone comes within 1 % of its limit, and it passes half of it first."""
    from scipy.optimize import minimize_scalar

    from traction_plant.adhesion import AdhesionCondition, AdhesionCurve

    bag, s = shared_run("bobo_load_shift", "--single-process")
    assert s["status"] == "ok" and s["exit_code"] == 0 and not s["messages_lost"], s["error"]
    v = load_vehicle("bobo_eurosprinter")
    loads, forces = _loads_and_forces(bag)
    lever = bag_series(bag, "/vehicle/traction", ("tractive_effort_demanded_n",))["tractive_effort_demanded_n"]
    assert max(lever) == pytest.approx(1e3 * v.starting_tractive_effort_kn, rel=1e-9)
    body = (v.coupler_height_m - v.pivot_height_m) / (2.0 * v.pivot_spacing_m)
    bogie = v.pivot_height_m / v.bogie_wheelbase_m
    for k in range(1, len(loads), 41):
        f = forces[k - 1]
        total, front, rear = f.sum(), f[0] + f[1], f[2] + f[3]
        shift = [-total * body - front * bogie, -total * body + front * bogie]
        shift += [total * body - rear * bogie, total * body + rear * bogie]
        np.testing.assert_allclose(loads[k], v.static_axle_load_n + np.asarray(shift), rtol=1e-12, atol=1e-6)
    curve = AdhesionCurve.for_condition(AdhesionCondition.DRY)
    mu_max = -minimize_scalar(lambda x: -float(curve.mu(x)), bounds=(0.0, 2.0), method="bounded").fun
    used = forces / (loads * mu_max)  # (steps, axles)
    assert used[:, 0].max() > 0.99 and used[:, 1:].max() < 0.95, used.max(axis=0)
    first = [int(np.argmax(used[:, i] > 0.5)) for i in range(AXLES)]  # every axle passes half of its limit
    assert first[0] == min(first), first
    late = used[-1]
    assert list(np.argsort(-late)) == list(np.argsort(loads[-1])), (late, loads[-1])  # the less load, the more used


def test_a_vehicle_bag_resimulates_axle_by_axle_and_is_listed_by_axle_by_inspect() -> None:
    """traction resim of a vehicle's bag: every axle's controller and estimator, each from its own recorded
    parameters, bit for bit; --axle N one of them, an absent one refused by name."""
    bag, _ = _embedded()
    res = subprocess.run([EXE, "resim", str(bag), "--json"], capture_output=True, text=True, timeout=300, check=False)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["verdict"] == "within tolerance" and sorted(out["axles"]) == [f"/axle{i}" for i in range(1, 5)]
    for ns, axle in out["axles"].items():
        assert axle["namespace"] == ns and axle["parameters_from"] == "the bag's provenance" and not axle["assumed"]
        assert axle["torque_command"]["max_abs_nm"] == 0.0 and axle["torque_command"]["steps_compared"] == 3001
        assert axle["virtual_sensors"]["max_abs_nm"] == 0.0 and axle["transitions_recorded"]
    res = subprocess.run(
        [EXE, "resim", str(bag), "--axle", "2", "--set", "kp_nms_per_rad=100", "--json"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert res.returncode == 1 and list(json.loads(res.stdout)["axles"]) == ["/axle2"], res.stderr
    res = subprocess.run(
        [EXE, "resim", str(bag), "--axle", "7"], capture_output=True, text=True, timeout=60, check=False
    )
    assert res.returncode == 2 and "holds no axle '/axle7'" in res.stderr, res.stderr
    res = subprocess.run([EXE, "inspect", str(bag), "--json"], capture_output=True, text=True, timeout=120, check=False)
    assert res.returncode == 0 and '"axles": [1, 2, 3, 4]' in res.stdout


def test_a_vehicle_bag_is_reported_axle_by_axle_with_the_vehicles_totals(tmp_path: Path) -> None:
    """traction report of a vehicle's bag: one panel set per axle (each the one-axle report of that axle alone:
    its controller's transitions begin with one start) and vehicle.png of vehicle/traction, linked from
    report.md with the tractive effort the run summary gives; --axle N draws one axle, an absent one is
    refused by name."""
    from tests._support.plots import assert_drawn_png

    bag, s = _embedded()
    out = tmp_path / "report"
    res = subprocess.run(
        [EXE, "report", str(bag), "--out", str(out)], capture_output=True, text=True, timeout=300, check=False
    )
    assert res.returncode == 0, res.stderr
    report = json.loads(res.stdout.splitlines()[-1])
    assert sorted(report["axles"]) == [f"axle{i}" for i in range(1, AXLES + 1)]
    assert_drawn_png(out / "vehicle.png", min_width_px=600, min_height_px=600)
    for axle, rep in report["axles"].items():
        assert (out / axle / "timeseries.png").is_file() and (out / axle / "report.md").is_file()
        assert [t["cause"] for t in rep["transitions"]].count("start: standard") == 1  # that axle's controller
    md = (out / "report.md").read_text()
    assert f"impulse {s['tractive_effort']['impulse_kns']:.0f} kN·s" in md and "(axle3/report.md)" in md
    res = subprocess.run(
        [EXE, "report", str(bag), "--out", str(tmp_path / "a3"), "--axle", "3"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout.splitlines()[-1])["events"] == report["axles"]["axle3"]["events"]
    res = subprocess.run(
        [EXE, "report", str(bag), "--out", str(tmp_path / "a9"), "--axle", "9"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert res.returncode == 2 and "no plant/state messages in /axle9" in res.stderr
    assert not (tmp_path / "a9").exists()


def _scenario(tmp_path: Path, **change: Any) -> Path:
    data = yaml.safe_load((scenario_dir() / f"{SCENARIO}.yaml").read_text())
    for key, value in change.items():
        if value is None:
            data.pop(key, None)
        elif isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key] = {**data[key], **value}
        else:
            data[key] = value
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"drivetrain": "axle_hung"}, "drivetrain 'axle_hung' is not the vehicle's (bobo_eurosprinter: branched)"),
        ({"vehicle": {"name": "tram"}}, "vehicle: "),
        ({"vehicle": {"gradient_improvement_s_m_per_axle": 0.5}}, "gradient_improvement_s_m_per_axle must be in"),
        ({"vehicle": {"load_shift": "yes"}}, "vehicle.load_shift must be true or false, got 'yes'"),
        ({"vehicle": {"colour": "red"}}, "unknown key(s) vehicle.colour"),
        ({"train": {"n_axles": 6}}, "train.n_axles comes from the vehicle file (bobo_eurosprinter)"),
        (
            {"driver": {"tractive_effort_kn": [[0.0, 0.0], [1.0, 300.0]]}},
            "driver.tractive_effort_kn 300 kN needs 10781 N*m per axle at the motor (4 axles), above "
            "controller.torque_limit_nm 10000",
        ),
        ({"driver": {"tractive_effort_kn": [[0.0, -5.0]]}}, "driver.tractive_effort_kn must be >= 0 kN, got -5.0"),
        ({"driver": {"tractive_effort_kn": [[0.0]]}}, "driver.tractive_effort_kn must be [time_s, kN] pairs"),
        (
            {"vehicle": {"axle_conditions": {7: "II"}}},
            "vehicle: rail.axle_conditions names axle 7; bobo_eurosprinter has axles 1-4",
        ),
        ({"vehicle": {"axle_conditions": {3: "mud"}}}, "vehicle: rail.axle_conditions: axle 3: unknown adhesion"),
        ({"vehicle": {"axle_conditions": ["II"]}}, "vehicle.axle_conditions must map axle numbers to conditions"),
    ],
    ids=[
        "drivetrain",
        "unknown-vehicle",
        "rail",
        "load-shift",
        "unknown-key",
        "n-axles",
        "demand",
        "negative",
        "pairs",
        "axle-7",
        "axle-rail",
        "axle-map",
    ],
)
def test_a_vehicle_scenario_it_cannot_run_is_refused_naming_the_field(
    tmp_path: Path, change: dict[str, Any], message: str
) -> None:
    with pytest.raises(ScenarioError, match=r"s\.yaml") as err:
        load_scenario(_scenario(tmp_path, **change))
    assert message in str(err.value)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--graph", "onboard"], "a scenario with a vehicle needs a vehicle graph"),
        (["--namespace", "/axle1"], "a vehicle runs in lockstep with its axles in /axle1../axle4"),
        (["--realtime"], "a vehicle runs in lockstep with its axles in /axle1../axle4"),
    ],
)
def test_a_vehicle_run_in_a_shape_it_cannot_take_is_refused_before_anything_starts(
    tmp_path: Path, args: list[str], message: str
) -> None:
    out = tmp_path / "v.mcap"
    res = subprocess.run(
        [EXE, "run", SCENARIO, *args, "--out", str(out)], capture_output=True, text=True, timeout=120, check=False
    )
    assert res.returncode == 2 and message in res.stderr, res.stderr
    assert not out.exists()


def test_the_readme_locomotive_block_runs_as_written(tmp_path: Path, ros_env: dict[str, str]) -> None:
    """The README's locomotive section, run as written with BAGS set to a scratch directory: the run's
    per-axle table and tractive effort are printed, and inspect lists every axle's topics."""
    import re

    root = Path(__file__).resolve().parents[2]
    match = re.search(r"<!-- locomotive -->\n```sh\n(.*?)```", (root / "README.md").read_text(), re.S)
    assert match, "README.md lost its locomotive block"
    res = subprocess.run(
        ["bash", "-c", "set -e\n" + match.group(1)],
        cwd=root,
        env={**ros_env, "BAGS": str(tmp_path)},
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert "axle  events  first s  T67 max kN*m" in res.stdout and "tractive effort: mean" in res.stdout
    for axle in range(1, AXLES + 1):
        assert f"/axle{axle}/plant/state" in res.stdout
    assert "/vehicle/traction" in res.stdout
    assert "axles: 1, 2, 3, 4 (bobo_eurosprinter; each axle's topics under /axle<i>/)" in res.stdout
