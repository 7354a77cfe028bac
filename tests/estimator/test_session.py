"""The estimator's session without ROS (traction_estimator.session): parameters, samples, identification on cue,
health and summary, deterministic."""

from __future__ import annotations

import math
from typing import Any

import pytest

from traction_contract.errors import ParameterError
from traction_estimator.core import EstimateStatus
from traction_estimator.session import PARAMETERS, EstimatorSession
from traction_runtime.findings import Level


def _values(**over: Any) -> dict[str, Any]:
    return {**{k: v for k, (v, _d) in PARAMETERS.items()}, **over}


@pytest.mark.parametrize(
    ("over", "text"),
    [
        ({"observer.zeta": 2.0}, "parameter observer.zeta must be in [0.001, 0.999], got 2.0"),
        ({"dt_s": "fast"}, "parameter dt_s must be a number, got 'fast'"),
        ({"dt_s": math.nan}, "parameter dt_s must be in [1e-05, 0.01], got nan"),
        ({"identification.band_hz": [8.0]}, "parameter identification.band_hz must be [f_min, f_max], got [8.0]"),
        ({"initial_omega2_rad_s": 140.0}, "give both initial_omega2_rad_s and initial_omega3_rad_s, or neither"),
        ({"identification.interval_s": True}, "parameter identification.interval_s must be in [0, 100000], got True"),
        ({"identification.events": 2.0}, "parameter identification.events must be an int in [1, 64], got 2.0"),
        ({"identification.events": 0}, "parameter identification.events must be an int in [1, 64], got 0"),
        ({"identification.calibration": 3}, "parameter identification.calibration must be a string, got 3"),
    ],
)
def test_a_bad_parameter_is_refused_naming_it_and_its_value(over: dict[str, Any], text: str) -> None:
    with pytest.raises(ParameterError) as info:
        EstimatorSession(_values(**over))
    assert str(info.value) == text


def test_a_missing_parameter_is_named() -> None:
    values = _values()
    del values["observer.zeta"]
    with pytest.raises(ParameterError, match=r"estimator parameters missing: observer\.zeta"):
        EstimatorSession(values)


def _converged(s: EstimatorSession) -> tuple[int, bool]:
    """Feed steady samples until the observer reports OK; returns the next step and whether the first OK sample
    made an identification due (never one while converging)."""
    k = 0
    while True:
        status, due = s.on_feedback(k, 40.0, 1000.0)
        if status is EstimateStatus.OK:
            return k + 1, due
        assert not due and k < 10_000, "due while converging, or never converged"
        k += 1


def test_every_sample_is_counted_and_a_non_finite_one_is_rejected() -> None:
    s = EstimatorSession(_values())
    assert s.on_feedback(0, 40.0, 0.0) == (EstimateStatus.CONVERGING, False)  # after the reset at the first one
    status, due = s.on_feedback(1, math.nan, 0.0)
    assert status is EstimateStatus.INPUT_REJECTED and not due
    assert s.published == 2 and s.core.counters.non_finite == 1 and s.summary()["non_finite"] == 1
    (f,) = s.findings()
    assert (f.name, f.level, f.message) == ("estimator", Level.WARN, "1 bad feedback samples")
    assert f.values["published"] == 2 and f.hardware_id == s.core.stage.name


def test_automatic_identification_is_due_every_interval_while_vibrating() -> None:
    s = EstimatorSession(_values(**{"identification.interval_s": 0.01, "identification.vibration_threshold_nm": 0.0}))
    k0, first_due = _converged(s)
    assert first_due  # the first OK sample, more than 10 ms after step 0
    due_steps = [k for k in range(k0, k0 + 35) if s.on_feedback(k, 40.0 + 0.1 * math.sin(k), 1000.0)[1]]
    assert due_steps == [k0 + 9, k0 + 19, k0 + 29]  # 10 ms at 1 ms steps, counted from the last one
    quiet = EstimatorSession(_values(**{"identification.interval_s": 0.01}))  # 20 kN*m threshold: never
    k0, first_due = _converged(quiet)
    assert not first_due
    assert not any(quiet.on_feedback(k, 40.0, 1000.0)[1] for k in range(k0, k0 + 40))
    off = EstimatorSession(_values(**{"identification.vibration_threshold_nm": 0.0}))  # interval 0: on request
    k0, first_due = _converged(off)
    assert not first_due
    assert not any(off.on_feedback(k, 40.0, 1000.0)[1] for k in range(k0, k0 + 40))


def test_a_failed_identification_keeps_the_model_and_says_why() -> None:
    s = EstimatorSession(_values())
    for k in range(50):
        s.on_feedback(k, 40.0, 0.0)  # far too short and flat for a spectrum
    before = s.core.record
    outcome = s.identify("requested")
    assert not outcome.ok and outcome.record is None and s.core.record is before
    assert outcome.message == (
        f"requested identification failed, model revision {before.revision} kept: "
        "only 0.05 s of continuous feedback buffered; need 8.00 s"
    )
    (f,) = s.findings()
    assert f.level is Level.WARN and f.message.startswith("last identification failed: ")
    summary = s.summary()
    assert summary["identification_attempts"] == 1 and summary["identification_successes"] == 0
    assert summary["samples_published"] == 50 and summary["model_revision"] == before.revision


def test_an_unknown_or_foreign_calibration_is_refused_naming_the_parameter() -> None:
    """``identification.calibration`` names a calibration of the design stage's drive."""
    with pytest.raises(ParameterError, match=r"^parameter identification.calibration 'nosuch': .*nosuch"):
        EstimatorSession(_values(**{"identification.calibration": "nosuch"}))
    with pytest.raises(ParameterError, match="does not hold for the design stage 'unbranched_rubber'"):
        EstimatorSession(_values(drivetrain="unbranched_rubber", **{"identification.calibration": "branched"}))
    session = EstimatorSession(_values(**{"identification.calibration": "branched", "identification.events": 8}))
    assert session.core.calibration is not None and session.core.calibration.run.records == 8
    assert session.notices == []  # the calibration's own run: 8 events of 16 s
    # another run than the calibration's: the node says so at start-up (its log), and still corrects
    other = EstimatorSession(_values(**{"identification.calibration": "branched", "identification.window_s": 8.0}))
    assert len(other.notices) == 1 and "holds for identifications of 8 events of 16 s" in other.notices[0]
    assert "this node averages 1 of 8 s" in other.notices[0]
    assert EstimatorSession(_values()).notices == []
