"""The controller's session core without ROS (traction_controller.session): the speed join, NaN handling,
the bumpless scheme switch and the wear adaptation, deterministic."""

from __future__ import annotations

import itertools
import math
from typing import Any

import pytest

from traction_contract.errors import ParameterError
from traction_controller.core import State
from traction_controller.session import PARAMETERS, ControllerSession, FaultResetError
from traction_runtime.authority import Endpoint


def _values(**over: Any) -> dict[str, Any]:
    return {**{k: v for k, (v, _d) in PARAMETERS.items()}, **over}


def test_a_feedback_waits_for_its_speed_sample_and_is_answered_once() -> None:
    s = ControllerSession(_values())
    assert s.on_feedback(0, 0.0, 40.0, 0.0, tag="h0") == []  # its speed has not come yet
    (a,) = s.on_speed(0, 5.0)
    assert (a.step, a.tag) == (0, "h0") and s.ground_speed_m_s == 5.0
    s.on_speed(1, 5.0)  # speed first this time
    (b,) = s.on_feedback(1, 0.001, 40.0, 0.0, tag="h1")
    assert b.step == 1 and b.tag == "h1" and s.answered == 2


def test_a_feedback_whose_speed_never_comes_is_answered_with_the_next_one() -> None:
    s = ControllerSession(_values())
    s.on_speed(0, 5.0)
    assert s.on_feedback(1, 0.001, 40.0, 0.0, tag="h1") == []
    out = s.on_feedback(2, 0.002, 40.0, 0.0, tag="h2")
    assert [a.step for a in out] == [1] and out[0].tag == "h1"  # answered with the latest speed, own header
    assert s.on_feedback(3, 0.003, 40.0, 0.0, speed_publisher=False)[-1].step == 3  # no speed publisher at all


def test_the_join_makes_the_answer_independent_of_arrival_order() -> None:
    """Lockstep determinism: speed-then-feedback and feedback-then-speed give bit-identical commands."""
    a, b = ControllerSession(_values()), ControllerSession(_values())
    ta, tb = [], []
    for k in range(300):
        v, w, te = 5.0 + 1e-3 * k, 40.0 + 0.01 * k + (0.3 if k % 5 == 0 else 0.0), 2000.0 + k
        a.on_speed(k, v)
        ta += [x.torque_nm for x in a.on_feedback(k, k * 1e-3, w, te)]
        got = b.on_feedback(k, k * 1e-3, w, te)
        tb += [x.torque_nm for x in got + b.on_speed(k, v)]
    assert ta == tb and len(ta) == 300


@pytest.mark.parametrize(
    ("field", "speed", "ground"), [("motor_speed_rad_s", math.nan, 5.0), ("omega1_ref_rad_s", 40.0, math.inf)]
)
def test_non_finite_input_latches_fault_naming_the_field(field: str, speed: float, ground: float) -> None:
    s = ControllerSession(_values())
    for k in range(50):
        s.on_speed(k, 5.0)
        s.on_feedback(k, k * 1e-3, 40.0, 3000.0)
    s.on_speed(50, ground)
    (a,) = s.on_feedback(50, 0.05, speed, 3000.0)
    assert a.state_changed and s.core.state is State.FAULT and field in s.core.cause
    torques = []
    for k in range(51, 800):
        s.on_speed(k, 5.0)
        torques += [x.torque_nm for x in s.on_feedback(k, k * 1e-3, 40.0, 3000.0)]
    # ramped to zero at 20 kN*m/s (10 kN*m in 0.5 s), and latched there whatever the input
    assert abs(torques[0]) - abs(torques[1]) == pytest.approx(20.0)
    assert torques[-1] == 0.0 and all(abs(b) <= abs(a) for a, b in itertools.pairwise(torques))
    assert s.core.state is State.FAULT


def test_bumpless_switch_to_modal_state_continues_from_the_last_torque() -> None:
    s = ControllerSession(_values())
    last = 0.0
    for k in range(400):
        s.on_speed(k, 5.0)
        last = s.on_feedback(k, k * 1e-3, 40.0 + 0.002 * k, 3000.0)[-1].torque_nm
    text = s.reconfigure({"scheme": "modal_state"})
    assert "scheme = 'modal_state'" in text and s.reconfigurations == [text]
    s.on_speed(400, 5.0)
    nxt = s.on_feedback(400, 0.4, 40.0 + 0.002 * 400, 3000.0)[-1].torque_nm
    assert nxt == pytest.approx(last, abs=0.05 * abs(last) + 50.0)  # no jump at the switch
    assert s.core.kappa == 0.0  # the sliding factor starts the active controller 50 ms later (Fig. 6.7)


def test_bad_runtime_changes_are_refused_and_change_nothing() -> None:
    s = ControllerSession(_values())
    core = s.core
    with pytest.raises(ParameterError, match="dt_s cannot change at run time"):
        s.reconfigure({"dt_s": 2e-3})
    with pytest.raises(ParameterError, match="'bogus' is unknown"):
        s.reconfigure({"scheme": "bogus"})
    assert s.core is core and s.reconfigurations == []


def test_wear_estimate_is_validated_before_it_is_used() -> None:
    s = ControllerSession(_values(scheme="standard_pi"))
    assert "design stage kept" in s.on_wear(2, 0.95, 1.5)
    assert s.model_revisions == [2] and s.wear is not None
    with pytest.raises(ParameterError):
        s.on_wear(3, 0.5, 1.0)  # a wheel radius ratio outside the wear range
    assert s.model_revisions == [2]


def test_bad_parameters_name_the_field() -> None:
    with pytest.raises(ParameterError, match=r"parameter gear_ratio must be a number in \[0\.1, 100\], got 0\.0"):
        ControllerSession(_values(gear_ratio=0.0))
    with pytest.raises(ParameterError, match="anti_windup"):
        ControllerSession(_values(anti_windup="sometimes"))
    with pytest.raises(ParameterError, match=r"parameter kp_nms_per_rad must be a number in .*, got nan"):
        ControllerSession(_values(kp_nms_per_rad=math.nan))
    with pytest.raises(ParameterError, match=r"parameter feedback_timeout_s must be a number in \[0, 60\], got '1s'"):
        ControllerSession(_values(feedback_timeout_s="1s"))
    # the slip reference names the list that is wrong
    with pytest.raises(ParameterError, match=r"slip_reference\.slips_m_s must be finite and in \[-5, 5\] m/s"):
        ControllerSession(_values(**{"slip_reference.slips_m_s": [0.0, math.nan]}))
    with pytest.raises(ParameterError, match=r"slip_reference\.times_s must be finite and ascending"):
        ControllerSession(_values(**{"slip_reference.times_s": [0.4, 0.0]}))


def test_lost_feedback_latches_fault_after_the_timeout() -> None:
    s = ControllerSession(_values(feedback_timeout_s=0.5))
    assert s.check_feedback_timeout(100.0) is None  # not armed before the first sample
    torques = [0.0]
    for k in range(600):  # the slip reference demands torque
        s.feedback_seen(100.0 + k * 1e-3)
        (a,) = s.on_feedback(k, k * 1e-3, 40.0, torques[-1], speed_publisher=False)
        torques.append(a.torque_nm)
    assert abs(torques[-1]) > 1000.0
    for i in range(1, 11):  # the status timer's checks, every 0.1 s (a check late after a stall holds its verdict)
        assert s.check_feedback_timeout(100.0 + 0.1 * i) is None
    assert s.check_feedback_timeout(100.599 + 0.5) is None and s.status().state != int(State.FAULT)
    cause = s.check_feedback_timeout(100.599 + 0.61)
    assert cause is not None and cause.startswith("feedback timeout: no drive/feedback for 0.61 s after step 599")
    assert s.status().state == int(State.FAULT)
    assert s.check_feedback_timeout(102.0) is None  # reported once
    # the drive comes back: FAULT holds and the command ramps to zero
    after = [s.on_feedback(k, k * 1e-3, 40.0, 0.0, speed_publisher=False)[0].torque_nm for k in range(600, 1600)]
    assert all(abs(b) <= abs(a) for a, b in zip([torques[-1], *after], after, strict=False))
    assert after[-1] == 0.0
    off = ControllerSession(_values(feedback_timeout_s=0.0))
    off.feedback_seen(0.0)
    assert off.check_feedback_timeout(1e6) is None


def test_a_feedback_older_than_max_feedback_age_goes_unanswered_and_is_counted() -> None:
    """Wall-clock stamps: a backlog (the samples a late-matched reader is repaired) is skipped, its end logged
    once with the count and the oldest age; fresh samples, a clock ahead of ours and 0 (off) are answered."""
    now = 1_798_000_000.0  # the drive's and this machine's wall clock, s
    s = ControllerSession(_values(max_feedback_age_s=0.05))
    assert s.skip_stale(now - 0.001, now) == (False, None)
    assert s.skip_stale(now + 0.2, now) == (False, None)  # the drive's clock runs ahead: never stale
    backlog = [s.skip_stale(now - age, now) for age in (0.8, 0.4, 0.051)]
    assert backlog == [(True, None)] * 3
    skip, line = s.skip_stale(now - 0.049, now)
    assert not skip and line is not None
    assert "after 3 drive/feedback sample(s) older than max_feedback_age_s 0.05 s" in line and "0.800 s old" in line
    assert s.skip_stale(now - 0.01, now) == (False, None)  # the run's end is logged once
    assert s.skip_stale(now - 0.2, now) == (True, None)  # a second run names its own oldest, not the first's
    skip, line = s.skip_stale(now, now)
    assert not skip and line is not None and "after 1 drive/feedback sample(s)" in line and "0.200 s old" in line
    assert s.summary()["stale_feedback_skipped"] == 4
    assert s.summary()["stale_feedback_oldest_s"] == pytest.approx(0.8, abs=1e-6)  # float s at 1.8e9 s: 0.2 us
    assert ControllerSession(_values()).skip_stale(now - 5.0, now) == (False, None)  # 0 (the default): off


def test_feedback_stamped_on_another_time_base_is_never_taken_for_stale() -> None:
    """The project's plant stamps its simulation time (0 at its first step), in real time too: an hour or more
    off the wall clock is another time base, said once, and the check stays off for the session."""
    s = ControllerSession(_values(max_feedback_age_s=0.05))
    skip, line = s.skip_stale(0.001, 1_798_000_000.0)
    assert not skip and line is not None and "max_feedback_age_s not checked" in line
    assert s.skip_stale(0.002, 1_798_000_010.0) == (False, None)
    assert s.summary()["stale_feedback_skipped"] == 0


def test_answering_without_drive_info_or_vehicle_speed_is_reported_not_silent() -> None:
    from traction_runtime.findings import Level

    s = ControllerSession(_values())
    assert s.findings()[0].level is Level.OK  # nothing answered yet
    s.on_feedback(0, 0.0, 40.0, 0.0, speed_publisher=False)
    (f,) = s.findings()
    assert f.level is Level.WARN
    assert "no drive/info: gear ratio 4 and wheel radius 0.575 m from the parameters" in f.message
    assert "no vehicle/speed: the ground speed is estimated from the motor speed" in f.message
    s.on_info(4.2, 0.6)
    s.on_speed(1, 5.0)
    s.on_feedback(1, 0.001, 40.0, 0.0)
    assert s.findings()[0].level is Level.OK


def test_the_passive_scheme_has_its_own_code_on_the_wire() -> None:
    assert ControllerSession(_values(scheme="passive")).status().scheme == 4  # ControllerStatus.SCHEME_PASSIVE
    assert ControllerSession(_values(scheme="standard_pi")).status().scheme == 0


def test_a_latest_speed_join_answers_at_once_for_a_slower_speed_topic() -> None:
    """A 100 Hz vehicle/speed made every feedback wait for the next one (0.49 -> 1.53 ms)."""
    s = ControllerSession(_values(speed_join="latest"))
    s.on_speed(0, 5.0)
    answered = [len(s.on_feedback(k, k * 1e-3, 40.0, 0.0)) for k in range(1, 10)]  # no speed for steps 1..9
    assert answered == [1] * 9 and s.ground_speed_m_s == 5.0
    waits = ControllerSession(_values())  # same_step: held until its speed or the next feedback
    waits.on_speed(0, 5.0)
    assert [len(waits.on_feedback(k, k * 1e-3, 40.0, 0.0)) for k in range(1, 4)] == [0, 1, 1]
    with pytest.raises(ParameterError, match="parameter speed_join must be 'same_step' or 'latest', got 'soon'"):
        ControllerSession(_values(speed_join="soon"))


def test_a_wear_estimate_within_the_estimators_error_is_adopted_and_says_so() -> None:
    """Fig8_1 estimated c_r' 0.943 for a new drive and the controller refused it
    ("must be in [1.0, 4.0]") while the summary listed 0.9432 as if adopted."""
    from traction_runtime.findings import Level

    s = ControllerSession(_values())
    note = s.on_wear(2, 1.0, 0.943)
    assert note.startswith("estimate r_w' 1.0000, c_r' 0.943 taken as r_w' 1.000, c_r' 1.00")
    assert s.wear_log[-1]["adopted"] and s.wear_log[-1]["c_r_adopted"] == 1.0
    s.on_info(4.0, 0.575)
    s.on_speed(0, 5.0)
    s.on_feedback(0, 0.0, 40.0, 0.0)
    assert s.findings()[0].values["wear"] == "revision 2: r_w' 1.000, c_r' 1.00 adopted"
    with pytest.raises(ParameterError):
        s.on_wear(3, 1.0, 0.85)  # beyond the estimator's error: refused, and said
    (f,) = s.findings()
    assert str(f.values["wear"]).startswith("revision 3 refused: ") and f.level is Level.WARN
    assert f.message.startswith("wear estimate refused: ")
    assert [w["adopted"] for w in s.summary()["wear"]] == [True, False] and s.summary()["reduced_model_revisions"] == [
        2
    ]


def test_every_state_has_the_severity_its_transition_is_logged_at() -> None:
    from traction_controller.session import STATE_LEVEL
    from traction_runtime.findings import Level

    assert set(STATE_LEVEL) == set(State)
    assert STATE_LEVEL[State.GO] is Level.OK and STATE_LEVEL[State.FAULT] is Level.ERROR


def test_a_drive_info_of_another_period_or_drivetrain_is_a_fault_naming_both() -> None:
    """A republished drive/info with control_period_s 0.002 (against dt_s 0.001), another drivetrain name and
    r_w' 0.95 gave no log, no diagnostic and no state change."""
    from traction_runtime.findings import Level

    s = ControllerSession(_values())
    assert s.on_info(4.0, 0.575, "branched", 1e-3) is None  # the drive the controller is designed for
    s.on_speed(0, 5.0)
    s.on_feedback(0, 0.0, 40.0, 0.0)
    line = s.on_info(4.0, 0.575, "branched", 2e-3)
    assert line == "drive/info: control_period_s 0.002 s, but the controller's dt_s is 0.001 s"
    assert s.core.state is State.FAULT and s.core.cause == line
    assert s.findings()[0].level is Level.ERROR and line in s.findings()[0].message
    torques = []
    for k in range(1, 1000):  # FAULT ramps the command to zero
        s.on_speed(k, 5.0)
        torques.append(abs(s.on_feedback(k, k * 1e-3, 40.0, 0.0)[-1].torque_nm))
    assert torques[-1] == 0.0 and all(b <= a for a, b in itertools.pairwise(torques))
    other = ControllerSession(_values())
    line = other.on_info(4.0, 0.575, "my_locomotive", 1e-3)
    assert line == "drive/info: drivetrain 'my_locomotive', but the controller is designed for 'branched' (drivetrain)"
    assert other.core.state is State.FAULT


def test_a_wear_change_in_drive_info_is_taken_and_said() -> None:
    s = ControllerSession(_values())
    assert s.on_info(4.0, 0.575, "branched", 1e-3) is None
    s.on_speed(0, 5.0)
    s.on_feedback(0, 0.0, 40.0, 0.0)
    line = s.on_info(4.0, 0.95 * 0.575, "branched", 1e-3)
    assert line == (
        f"drive/info changed at step {s.step}: wheel radius 0.5750 -> {0.95 * 0.575:.4f} m, gear ratio 4 -> 4 "
        "(the slip reference uses them from now on)"
    )
    assert s.wheel_radius_m == pytest.approx(0.54625) and s.core.state is not State.FAULT
    assert s.on_info(4.0, 0.95 * 0.575, "", 0.0) is None  # unchanged, and an unstated series or period is no fault
    assert s.on_info(4.0, 0.95 * 0.575, "branched+absorber", 1e-3) is None  # a variant of the series (Fig. 6.20)
    assert s.findings()[0].level.name != "ERROR"


def _faulted_by_timeout(**over: Any) -> tuple[ControllerSession, list[float]]:
    """A session that answered 600 steps, then lost its feedback for 0.61 s (FAULT), with its torques."""
    s = ControllerSession(_values(feedback_timeout_s=0.5, **over))
    torques = [0.0]
    for k in range(600):
        s.feedback_seen(100.0 + k * 1e-3)
        (a,) = s.on_feedback(k, k * 1e-3, 40.0, torques[-1], speed_publisher=False)
        torques.append(a.torque_nm)
    assert s.check_feedback_timeout(100.599 + 0.61) is not None
    return s, torques


DRIVE = [Endpoint("/axle1/drive", "aa")]


def test_reset_fault_is_refused_until_the_cause_has_cleared_and_keeps_the_fault() -> None:
    fresh = ControllerSession(_values())
    with pytest.raises(FaultResetError, match="not in FAULT \\(state GO\\)"):
        fresh.reset_fault(0.0, DRIVE)
    s, _ = _faulted_by_timeout()
    with pytest.raises(FaultResetError, match=r"drive/feedback is not flowing \(last sample 0.61 s ago\); FAULT kept"):
        s.reset_fault(100.599 + 0.61, DRIVE)
    s.feedback_seen(200.0)  # the drive is back ...
    with pytest.raises(FaultResetError, match="has 2 publishers"):  # ... beside another one
        s.reset_fault(200.0, [*DRIVE, Endpoint("/intruder", "bb")])
    with pytest.raises(FaultResetError, match="has no publisher"):
        s.reset_fault(200.0, [])
    assert s.on_info(4.0, 0.575, "branched", 0.002) is not None  # a wrong period on drive/info, still stated
    with pytest.raises(FaultResetError, match=r"control_period_s 0\.002 s, but the controller's dt_s is 0\.001 s"):
        s.reset_fault(200.0, DRIVE)
    assert s.status().state == int(State.FAULT) and s.core.cause.startswith("feedback timeout")


def test_reset_fault_returns_to_go_from_the_torque_commanded_now_bumplessly() -> None:
    from traction_controller.speed import PISpeedController

    s, torques = _faulted_by_timeout()
    ramp = [s.on_feedback(k, k * 1e-3, 40.0, 0.0, speed_publisher=False)[0].torque_nm for k in range(600, 650)]
    held = ramp[-1]
    assert 0.0 < abs(held) < abs(torques[-1])  # mid-ramp: the torque the drive is getting now
    s.feedback_seen(200.0)
    cause = s.reset_fault(200.0, DRIVE)
    assert cause.startswith(f"fault reset at step 649, from {held:.0f} N*m (was: feedback timeout")
    assert s.status().state == int(State.GO)
    last = s.summary()["transitions"][-1]
    assert (last["from"], last["to"], last["step"]) == ("FAULT", "GO", 649)
    assert s.summary()["fault_resets"][0]["step"] == 649
    # the first command after the reset is the PI's, its integrator preset to the held torque (computed apart)
    ref = s.slip_ref.motor_speed_reference(0.65, 40.0 * 0.575 / 4.0, 0.575, 4.0)
    pi = PISpeedController(s.core.pi.params)
    pi.reset(held)
    (first,) = s.on_feedback(650, 0.65, 40.0, held, speed_publisher=False)
    assert first.torque_nm == pytest.approx(pi.step(ref - 40.0), rel=1e-12)
    after = [first.torque_nm]
    for k in range(651, 1251):  # commands come back: the demand is met again
        after.append(s.on_feedback(k, k * 1e-3, 40.0, after[-1], speed_publisher=False)[0].torque_nm)
    assert abs(after[-1]) > 1000.0 and s.status().state == int(State.GO)
    # a second drive now is a new fault: the reset re-armed the feedback authority on the drive it saw
    assert s.check_feedback([Endpoint("/axle1/drive_restarted", "cc")]) is not None


def test_reset_fault_of_the_modal_state_scheme_slides_the_active_controller_in_again() -> None:
    s, _ = _faulted_by_timeout(scheme="modal_state")
    s.feedback_seen(200.0)
    s.reset_fault(200.0, DRIVE)
    assert s.core.params.kappa_start_s == pytest.approx(0.599 + 0.05)  # the PI for 50 ms, then kappa
    kappas = []
    for k in range(600, 1000):
        s.on_feedback(k, k * 1e-3, 40.0, 1000.0, speed_publisher=False)
        kappas.append(s.core.kappa)
    assert kappas[0] == 0.0 and kappas[-1] == 1.0 and all(b >= a for a, b in itertools.pairwise(kappas))


@pytest.mark.parametrize("scheme", ["standard_pi", "modal_state", "virtual_absorber"])
def test_the_drivers_traction_demand_caps_every_schemes_command(scheme: str) -> None:
    """traction_demand.*: a drive far below its speed reference gets exactly the demanded share of
    torque_limit_nm at each step (the ramp, then the hold), whatever the scheme; the default is the full limit."""
    demand = {"traction_demand.times_s": [0.0, 0.2], "traction_demand.fractions": [0.0, 0.6]}
    s = ControllerSession(_values(scheme=scheme, **demand))
    full = ControllerSession(_values(scheme=scheme))
    got: list[float] = []
    plain: list[float] = []
    for k in range(400):
        t = k * 1e-3
        for session, out in ((s, got), (full, plain)):
            session.on_speed(k, 5.0)
            out += [a.torque_nm for a in session.on_feedback(k, t, 0.0, 0.0)]  # the motor stands: T* saturates
    want = [10_000.0 * min(0.6, 3.0 * k * 1e-3) for k in range(400)]
    assert got == pytest.approx(want, abs=1e-6)
    assert plain[50:] == pytest.approx([10_000.0] * 350)  # fraction 1: the limit itself
    with pytest.raises(ParameterError, match=r"traction_demand\.fractions must be finite and in \[0, 1\]"):
        ControllerSession(_values(**{"traction_demand.fractions": [1.5]}))
