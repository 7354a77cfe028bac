"""The drive's command policy without ROS (traction_plant.lockstep): step matching and the watchdog ramp."""

from __future__ import annotations

import math

import numpy as np
import pytest

from traction_contract.errors import ParameterError
from traction_plant.lockstep import CommandLatency, Decision, Lockstep, Watchdog, ramp_steps, ramp_toward_zero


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
    # the trip that recovered is still counted: one trip, two periods ramped; a second lapse is a second trip
    assert (wd.trips, wd.late_periods) == (1, 2)
    assert wd.tick(0.0241)[1] and (wd.trips, wd.late_periods) == (2, 3)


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


def test_command_latency_percentiles_match_numpy_to_the_bin() -> None:
    rng = np.random.default_rng(3)
    latencies = rng.lognormal(np.log(4e-4), 0.6, 5000)  # 0.4 ms typical, a long tail
    latencies[::997] = 0.25  # a few beyond the histogram's 100 ms range: the overflow bin, max kept exactly
    cl = CommandLatency(ring=64)
    for k, lat in enumerate(latencies):
        cl.sent(k, 10.0 + 1e-3 * k)
        assert cl.answered(k, 10.0 + 1e-3 * k + lat) == pytest.approx(lat)
    for q in (50, 90, 99):
        exact = float(np.percentile(latencies, q, method="inverted_cdf"))
        assert exact <= cl.percentile_s(q) <= exact + cl.resolution_s + 1e-12
    assert cl.percentile_s(100) == pytest.approx(0.25) and cl.max_s == pytest.approx(0.25)
    assert cl.within(2e-3) == int(np.count_nonzero(np.floor(latencies / 1e-5) < 200))
    s = cl.summary()
    assert s["steps_sent"] == s["steps_answered"] == 5000 and s["limit_ms"] == 2.0
    assert s["within_limit_percent"] == pytest.approx(100 * cl.within(2e-3) / 5000)


def test_command_latency_counts_the_first_command_of_a_step_it_sent() -> None:
    cl = CommandLatency(ring=4)
    assert math.isnan(cl.percentile_s(50)) and math.isnan(cl.summary()["within_limit_percent"])
    for k in range(6):
        cl.sent(k, float(k))
    assert cl.answered(5, 5.5) == pytest.approx(0.5)
    assert cl.answered(5, 5.9) is None  # a repeat of a step answered
    assert cl.answered(1, 6.0) is None  # fell out of the ring (a ring of 4): unanswered
    assert cl.answered(9, 6.0) is None  # a step never sent
    assert (cl.steps_sent, cl.steps_answered) == (6, 1)
    assert cl.summary()["within_limit_percent"] == 0.0  # 500 ms is not within 2 ms
    with pytest.raises(ParameterError, match=r"resolution_s 0\.0"):
        CommandLatency(resolution_s=0.0)
