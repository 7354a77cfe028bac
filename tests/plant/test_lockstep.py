"""The drive's command policy without ROS (traction_plant.lockstep): step matching and the watchdog ramp."""

from __future__ import annotations

import math

import pytest

from traction_plant.lockstep import Decision, Lockstep, Watchdog, ramp_steps, ramp_toward_zero


def test_the_current_step_is_applied_and_recorded() -> None:
    ls = Lockstep()
    assert ls.decide(0, 0, 1200.0) == (Decision.APPLY, "")
    assert (ls.applied_step, ls.applied_nm) == (0, 1200.0)


def test_an_equal_repeat_or_an_older_step_is_a_counted_duplicate() -> None:
    ls = Lockstep()
    ls.decide(5, 5, 10.0)
    d, why = ls.decide(6, 5, 10.0)  # the same command again (e.g. a retransmission)
    assert d is Decision.DUPLICATE and "step 5 (at 6)" in why and not d.is_fault
    assert ls.decide(6, 2, -3.0)[0] is Decision.DUPLICATE  # any older step
    assert ls.duplicates == 2


def test_a_different_torque_for_the_applied_step_is_a_conflict() -> None:
    ls = Lockstep()
    ls.decide(5, 5, 10.0)
    d, why = ls.decide(6, 5, -500.0)
    assert d is Decision.CONFLICT and d.is_fault
    assert why == "two different drive/torque_command for step 5: 10.0 N*m applied, then -500.0 N*m"
    assert ls.applied_nm == 10.0  # nothing applied


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_and_future_commands_are_faults_naming_the_value(bad: float) -> None:
    ls = Lockstep()
    d, why = ls.decide(3, 3, bad)
    assert d is Decision.NON_FINITE and repr(bad) in why and "torque_reference_nm" in why
    d, why = ls.decide(3, 4, 1.0)
    assert d is Decision.FUTURE and why == "lockstep: drive/torque_command for step 4 while at step 3"
    assert ls.applied_step == -1


def test_the_ramp_falls_at_the_rate_and_stops_at_zero() -> None:
    # analytic: 5000 N*m at 50 kN*m/s and 1 ms is 100 periods of 50 N*m, both signs
    assert ramp_steps(5000.0, 50_000.0, 1e-3) == 100
    assert ramp_steps(-5000.0, 50_000.0, 1e-3) == 100
    assert ramp_toward_zero(30.0, 50_000.0, 1e-3) == 0.0
    assert ramp_toward_zero(-1000.0, 50_000.0, 1e-3) == pytest.approx(-950.0)
    assert ramp_steps(0.0, 1.0, 1.0) == 0


def test_watchdog_applies_fresh_commands_and_ramps_late_ones() -> None:
    wd = Watchdog(timeout_s=0.01, ramp_nm_per_s=50_000.0, dt_s=1e-3)
    assert wd.tick(0.0) == (0.0, False)  # no command yet: stays at zero
    wd.command(2000.0, 0.0)
    assert wd.tick(0.001) == (2000.0, False)
    assert wd.tick(0.009) == (2000.0, False)
    torque, tripped = wd.tick(0.0111)  # 11.1 ms old: late
    assert tripped and torque == pytest.approx(1950.0)
    torque, tripped = wd.tick(0.0121)
    assert not tripped and torque == pytest.approx(1900.0)  # still ramping, tripped once
    wd.command(500.0, 0.013)  # a fresh command takes over again
    assert wd.tick(0.014) == (500.0, False) and not wd.tripped


def test_watchdog_ramps_in_a_fault_even_with_fresh_commands() -> None:
    wd = Watchdog(timeout_s=0.01, ramp_nm_per_s=50_000.0, dt_s=1e-3)
    wd.command(1000.0, 0.0)
    wd.tick(0.0)
    torques = [wd.tick(0.0, fault=True)[0] for _ in range(25)]
    assert torques[0] == pytest.approx(950.0) and torques[19] == 0.0 and torques[-1] == 0.0


def test_watchdog_stale_steps_and_validation() -> None:
    wd = Watchdog(timeout_s=0.01, ramp_nm_per_s=1.0, dt_s=1e-3)
    assert not wd.is_stale(100, 95) and wd.is_stale(100, 80)
    with pytest.raises(ValueError, match=r"Watchdog\.timeout_s must be finite and > 0, got -1\.0"):
        Watchdog(timeout_s=-1.0, ramp_nm_per_s=1.0, dt_s=1e-3)
    with pytest.raises(ValueError, match="dt_s"):
        Watchdog(timeout_s=1.0, ramp_nm_per_s=1.0, dt_s=math.nan)
