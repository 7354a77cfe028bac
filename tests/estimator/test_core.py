"""The estimator node's core: bad feedback never corrupts the observer, identification swaps models bumplessly."""

from __future__ import annotations

import numpy as np
import pytest

from tests._support.closed_loop import ramp_hold, run_pi
from traction_contract.errors import IdentificationError
from traction_estimator.core import EstimateStatus, VirtualSensorCore
from traction_estimator.estimation import load_design_stage
from traction_estimator.observers import FullOrderObserver
from traction_estimator.reduced_model import ReductionMethod
from traction_plant.adhesion import AdhesionCondition
from traction_plant.components import AdhesionProfile
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import PlantConfig


@pytest.fixture(scope="module")
def slip_stick_run() -> dict[str, np.ndarray]:
    """Natural-identification conditions on the half-worn branched plant (Kp lowered, fluctuating contact)."""
    segs = AdhesionProfile.constant(AdhesionCondition.CURVE_I).segments
    profile = AdhesionProfile(segs, fluctuation_std=0.1, fluctuation_time_constant_s=0.002)
    params = load_drivetrain("branched", 0.949, 1.625)
    return run_pi(PlantConfig(params, adhesion=profile, seed=1), 17.0, ramp_hold(0.75), kp=700.0)


def _feed(core: VirtualSensorCore, run: dict[str, np.ndarray], start: int, stop: int) -> np.ndarray:
    out = np.empty((stop - start, 6))
    for k in range(start, stop):
        core.step(k, float(run["w1_meas"][k]), float(run["te_est"][k]))
        out[k - start] = core.observer.state
    return out


def test_core_equals_the_bare_observer(slip_stick_run: dict[str, np.ndarray]) -> None:
    stage = load_design_stage("branched")
    core = VirtualSensorCore(stage)
    got = _feed(core, slip_stick_run, 0, 3000)
    ref = FullOrderObserver(stage.observer_model(stage.omega2_new_rad_s, stage.omega3_new_rad_s), 1e-3)
    want = ref.run(slip_stick_run["w1_meas"][:3000], slip_stick_run["te_est"][:3000])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)
    assert core.counters.accepted == 3000 and core.counters.resets == 1  # the start
    assert core.status is EstimateStatus.OK


def test_bad_feedback_is_counted_and_never_corrupts_the_state(slip_stick_run: dict[str, np.ndarray]) -> None:
    run = slip_stick_run
    stage = load_design_stage("branched")
    core = VirtualSensorCore(stage)
    _feed(core, run, 0, 1000)
    # a NaN speed: predicted, flagged, counted; the next sample continues without a reset
    assert core.step(1000, float("nan"), float(run["te_est"][1000])) is EstimateStatus.INPUT_REJECTED
    assert np.all(np.isfinite(core.observer.state))
    assert core.step(1001, float(run["w1_meas"][1001]), float(run["te_est"][1001])) is EstimateStatus.OK
    # an infinite torque the same way
    assert core.step(1002, float(run["w1_meas"][1002]), float("inf")) is EstimateStatus.INPUT_REJECTED
    # out of order / duplicate: rejected, state untouched
    before = core.observer.state
    assert core.step(1001, 1e6, 1e6) is EstimateStatus.INPUT_REJECTED
    np.testing.assert_array_equal(core.observer.state, before)
    # a gap: reset to the measured speed, converging for a while, then OK again
    assert core.step(1010, float(run["w1_meas"][1010]), float(run["te_est"][1010])) is EstimateStatus.CONVERGING
    assert core.observer.state[0] == pytest.approx(run["w1_meas"][1010] / 4.0, rel=0.05)
    statuses = [core.step(k, float(run["w1_meas"][k]), float(run["te_est"][k])) for k in range(1011, 2000)]
    assert statuses[-1] is EstimateStatus.OK
    c = core.counters.as_dict()
    assert (c["non_finite"], c["out_of_order"], c["step_gaps"], c["resets"]) == (2, 1, 1, 2)
    assert np.all(np.isfinite(core.observer.state))


def test_identification_failure_keeps_the_model(slip_stick_run: dict[str, np.ndarray]) -> None:
    core = VirtualSensorCore(load_design_stage("branched"))
    _feed(core, slip_stick_run, 0, 500)
    old = core.record
    with pytest.raises(IdentificationError, match="buffered"):
        core.identify()
    assert core.record is old and core.log.attempts == 1 and "buffered" in core.log.last_error


def test_identification_swaps_the_model_bumplessly(slip_stick_run: dict[str, np.ndarray]) -> None:
    run = slip_stick_run
    core = VirtualSensorCore(load_design_stage("branched"), window_s=16.0)
    _feed(core, run, 0, 17000)
    before = core.observer.state
    rec = core.identify()
    assert rec.revision == 2 and rec.model.method is ReductionMethod.NATURAL_IDENTIFICATION
    np.testing.assert_array_equal(core.observer.state, before)  # same physical state
    # the estimate of the half-worn drive: r_w' and c_r' moved toward the plant's 0.949 / 1.625
    assert rec.estimate.rw_ratio == pytest.approx(0.949, rel=0.01)
    assert rec.estimate.cr_ratio == pytest.approx(1.625, rel=0.10)
    assert core.log.successes == 1 and core.log.last_error == ""


def test_identification_averages_the_windows_of_earlier_events_and_removes_the_calibrated_bias(
    slip_stick_run: dict[str, np.ndarray],
) -> None:
    """With ``events`` 2 the second identification averages its window's spectrum with the
    first's (the same as ``natural_identification`` of both windows), and with a calibration the model is the
    one of the corrected frequencies; the log carries both."""
    from traction_estimator.identification import natural_identification
    from traction_estimator.identification_calibration import load_identification_calibration

    run, stage, cal = slip_stick_run, load_design_stage("branched"), load_identification_calibration("branched")
    core = VirtualSensorCore(stage, window_s=8.0, events=2, calibration=cal)
    _feed(core, run, 0, 9000)
    first_window = core.speed_history()
    first = core.identify()
    one = natural_identification(first_window, 1e-3)
    assert first.identification is not None and first.identification.records == 1
    assert first.omega2_rad_s == cal.correct(one.omega2_rad_s, one.omega3_rad_s, stage)[0]
    _feed(core, run, 9000, 17000)
    second_window = core.speed_history()
    second = core.identify()
    both = natural_identification([first_window, second_window], 1e-3)
    assert second.identification == both and both.records == 2
    w2, w3 = cal.correct(both.omega2_rad_s, both.omega3_rad_s, stage)
    assert (second.omega2_rad_s, second.omega3_rad_s) == (w2, w3)
    assert second.estimate == stage.estimate(w2, w3)
    assert core.log.history[-1]["omega2_corrected_rad_s"] == w2 and core.log.history[-1]["records"] == 2
    with pytest.raises(ValueError, match="events must be an int in"):
        VirtualSensorCore(stage, events=0)
    with pytest.raises(ValueError, match="does not hold for the design stage 'unbranched_rubber'"):
        VirtualSensorCore(load_design_stage("unbranched_rubber"), calibration=cal)
