"""``traction run`` of a locomotive under group axle control (seed Sec. 2.1.1, Fig. 2.8): the Bo'Bo'Bo' with its
axle-hung drives (bobobo_group_control) and, as the counter-example, with branched cardan drives
(bobobo_group_control_cardan), both with one PI per inverter on the mean of its two machines.

The seed's claim - the axle-hung drive's ruggedness keeps its torsional vibrations damped under group
control, where a cardan drive's would not be - is checked on the bags against the linear analysis of
:mod:`traction_controller.group_control`, computed here independently of the runs. As parameterised it does
not hold: the axle-hung Bo'Bo'Bo' vibrates on every axle whose rail is steeper than its group limit, in the
sum mode at the frequency the analysis predicts, while the cardan counter-example's trailing axles hold.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests._support.runs import bag_series, shared_run
from traction_plant.vehicle import load_vehicle

pytestmark = pytest.mark.ros

AXLES = 6
WINDOW = slice(1200, 2500)  # the slip held at 0.75 m/s, the slip-stick grown


def _axle_hung() -> tuple[Path, dict[str, Any]]:
    return shared_run("bobobo_group_control", "--single-process")


def _cardan() -> tuple[Path, dict[str, Any]]:
    return shared_run("bobobo_group_control_cardan", "--single-process")


def _t67(bag: Path, axle: int) -> np.ndarray:
    got = bag_series(bag, f"/axle{axle}/plant/state", ("wheelset_shaft_torque_nm",))["wheelset_shaft_torque_nm"]
    return np.asarray(got)


def _dominant_hz(x: np.ndarray) -> float:
    """The strongest line above 20 Hz of ``x`` over the window (Hann, 1 kHz): 0.77 Hz resolution."""
    w = x[WINDOW] - np.mean(x[WINDOW])
    spectrum = np.abs(np.fft.rfft(w * np.hanning(w.size)))
    freqs = np.fft.rfftfreq(w.size, 1e-3)
    band = freqs > 20.0
    return float(freqs[band][np.argmax(spectrum[band])])


def _sum_mode_hz(drivetrain: str) -> tuple[float, float]:
    """The group's limit and the frequency of the sum-mode pole that leaves the unit circle beyond it, on the
    Bo'Bo'Bo''s wheel load, under the standard PI (traction_controller.group_control.group_limits)."""
    from traction_controller.group_control import MachinePair, group_limits
    from traction_controller.speed import PIParameters
    from traction_plant.params_io import load_drivetrain

    vehicle = load_vehicle("bobobo_japanese")
    params = load_drivetrain(drivetrain)
    machines = MachinePair(vehicle.machine_slope_nms_per_rad(params))
    limits = group_limits(
        params, PIParameters().linear(), machines, train=vehicle.train(10 * vehicle.locomotive_mass_kg)
    )
    assert limits.sum_mode_hz is not None
    return limits.group_s_per_m, limits.sum_mode_hz


def test_a_group_controlled_run_records_each_inverter_and_each_axle_without_loss() -> None:
    bag, s = _axle_hung()
    assert s["status"] == "ok" and s["exit_code"] == 0 and not s["messages_lost"], s["error"]
    assert (s["vehicle"], s["axles"], s["control"]) == ("bobobo_japanese", AXLES, "group")
    steps = list(range(2501))
    for g in (1, 2, 3):
        for topic in ("drive/feedback", "drive/torque_command"):
            assert bag_series(bag, f"/group{g}/{topic}", ("step",))["step"] == steps, (g, topic)
    for axle in range(1, AXLES + 1):
        assert bag_series(bag, f"/axle{axle}/plant/state", ("step",))["step"] == steps
    pairs = load_vehicle("bobobo_japanese").groups
    assert [row["group"] for row in s["per_axle"]] == [
        next(g for g, m in enumerate(pairs, 1) if a in m) for a in range(1, 7)
    ]
    assert not any("estimator" in t for t in s["messages_recorded_per_topic"])  # no estimator under group control


def test_the_axle_hung_drive_is_not_kept_damped_under_group_control() -> None:
    """The claim, tested: every axle whose rail is steeper than the axle-hung group limit (-0.021 s/m: axles 1-4
    on -0.12 .. -0.06 s/m) goes into slip-stick, at the sum mode's frequency of the linear analysis (116.7 Hz,
    within the spectrum's resolution), and in the load-matched group (axles 1 and 3) the sum mode outweighs the
    difference mode five times over (the machines' slope holds the difference mode: its limit is -0.093 s/m)."""
    bag, s = _axle_hung()
    limit, mode_hz = _sum_mode_hz("axle_hung")
    assert limit > -0.06  # the rail of axle 4 is steeper
    rows = s["per_axle"]
    assert all(rows[i]["vibration_events"] >= 1 for i in range(4)), rows
    t67 = {a: _t67(bag, a) for a in range(1, AXLES + 1)}
    for axle in range(1, 5):
        assert _dominant_hz(t67[axle]) == pytest.approx(mode_hz, abs=1.0), axle
    # the pair 1 + 3 shares its bogies' load shift; 2 + 5 does not, and its different loads and rails couple
    # the two modes (which the decomposition leaves out): there the sum mode still leads, by less
    for (first, second), ratio in zip(load_vehicle("bobobo_japanese").groups[:2], (5.0, 2.0), strict=True):
        total, diff = (t67[first] + t67[second]) / 2, (t67[first] - t67[second]) / 2
        assert np.std(total[WINDOW]) > ratio * np.std(diff[WINDOW]), (first, second)


def test_the_cardan_counter_example_vibrates_at_its_own_mode_and_its_trailing_axles_hold() -> None:
    """The same group control on branched drives: the leading axles go into slip-stick at the cardan's sum-mode
    frequency (65.4 Hz), the trailing axles, on rails less steep than its group limit (-0.066 s/m), hold; so
    the axle-hung locomotive has more axles in slip-stick than the cardan one, the reverse of the claim."""
    bag, s = _cardan()
    assert s["status"] == "ok" and not s["messages_lost"] and s["vehicle"] == "bobobo_group_branched", s["error"]
    limit, mode_hz = _sum_mode_hz("branched")
    assert -0.08 < limit < -0.06
    rows = s["per_axle"]
    assert rows[0]["vibration_events"] >= 1 and all(rows[i]["vibration_events"] == 0 for i in (3, 4, 5)), rows
    assert _dominant_hz(_t67(bag, 1)) == pytest.approx(mode_hz, abs=1.0)
    _, hung = _axle_hung()
    count = lambda summary: sum(r["vibration_events"] >= 1 for r in summary["per_axle"])  # noqa: E731
    assert count(hung) > count(s)


def test_the_onboard_group_graph_is_bit_identical_to_the_embedded_one() -> None:
    """Lockstep across shapes under group control: each inverter's control unit in its own process
    (vehicle_group_onboard, the default) gives every axle's state the embedded run's numbers."""
    bag_e, _ = _axle_hung()
    bag_o, s = shared_run("bobobo_group_control")
    assert s["status"] == "ok" and not s["messages_lost"] and s["mode"] == "graph vehicle_group_onboard", s["error"]
    fields = ("step", "wheelset_shaft_torque_nm", "indirect_wheel_slip_m_s", "electromagnetic_torque_nm")
    for axle in range(1, AXLES + 1):
        topic = f"/axle{axle}/plant/state"
        assert bag_series(bag_o, topic, fields) == bag_series(bag_e, topic, fields), axle
    command = ("step", "torque_reference_nm")
    for g in (1, 2, 3):
        topic = f"/group{g}/drive/torque_command"
        assert bag_series(bag_o, topic, command) == bag_series(bag_e, topic, command), g
