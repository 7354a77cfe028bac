"""The drive interface's run policy without ROS (traction_plant.drive.DriveSession): the lockstep start,
commands, the authority doubt, faults, the ramp to zero and the health, all at times passed in."""

from __future__ import annotations

import math
import re
from typing import Any

import pytest

from traction_contract.errors import LockstepError
from traction_plant.config import PLANT_PARAMETER_DEFAULTS, plant_config_from_parameters
from traction_plant.drive import NO_RUN, DriveSession, Start
from traction_plant.lockstep import Decision, ramp_steps
from traction_plant.simulation import Simulator
from traction_runtime.authority import NAME_WAIT_S, Endpoint
from traction_runtime.findings import Level
from traction_runtime.timebase import step_to_ns

CTRL = Endpoint("/axle1/controller", "aa01")
INTRUDER = Endpoint("/intruder", "bb02")
UNNAMED = Endpoint("/_NODE_NAME_UNKNOWN_", "cc03")
T0 = 100.0  # monotonic time the node came up


def _session(**over: Any) -> DriveSession:
    cfg, settings = plant_config_from_parameters({**PLANT_PARAMETER_DEFAULTS, **over})
    s = DriveSession(cfg, settings, T0)
    s.activate(T0, "/axle1/drive/torque_command")
    return s


def _started(**over: Any) -> DriveSession:
    s = _session(**over)
    t = T0 + s.settings.discovery_settle_s
    assert s.try_start(t, True, lambda: [], "/axle1/plant", 0) is None  # matched: the start delay runs
    line = s.try_start(t + s.settings.start_delay_s + 0.01, True, lambda: [], "/axle1/plant", 0)
    assert line is not None and s.started
    return s


def test_the_start_waits_for_the_readers_the_delay_and_the_discovery_settle_time() -> None:
    s = _session()
    assert s.readers_matched(0, 1, 0, 0, 1) and not s.readers_matched(0, 0, 0, 0, 1)  # a controller is needed
    assert not s.readers_matched(0, 1, 0, 0, 0)  # and a commander
    # matched at once, but the node is younger than discovery_settle_s (3 s): wait
    assert s.readiness(True, T0 + 0.5) is Start.WAITING
    assert s.readiness(True, T0 + 1.0) is Start.WAITING
    assert s.readiness(True, T0 + 3.0) is Start.START
    # losing the readers restarts the start delay
    s = _session()
    assert s.readiness(True, T0 + 3.0) is Start.WAITING
    assert s.readiness(False, T0 + 3.2) is Start.WAITING
    assert s.readiness(True, T0 + 3.25) is Start.WAITING
    assert s.readiness(True, T0 + 3.25 + s.settings.start_delay_s - 0.01) is Start.WAITING
    assert s.readiness(True, T0 + 3.25 + s.settings.start_delay_s + 0.01) is Start.START


def test_no_controller_within_the_start_timeout_raises_naming_it() -> None:
    s = _session()
    with pytest.raises(LockstepError, match=r"no controller on drive/feedback .* within 30 s"):
        s.readiness(False, T0 + 30.1)


def test_another_clock_publisher_refuses_the_start_and_is_named() -> None:
    s = _session()
    t = T0 + 5.0
    s.readiness(True, t)
    clocks = [Endpoint("/axle1/plant", "p1"), Endpoint("/axle2/plant", "p2")]
    with pytest.raises(LockstepError, match=r"another /clock publisher on ROS_DOMAIN_ID 7: /axle2/plant"):
        s.try_start(t + 1.0, True, lambda: clocks, "/axle1/plant", 7)
    assert not s.started


def test_a_start_refused_for_another_time_owner_publishes_no_step() -> None:
    """The plant that lost the race for a domain's /clock published its step 0 - a /clock at t = 0 in the
    middle of the winner's run (9002 /clock for 9001 steps in its bag). A refused drive publishes nothing; a
    drive that stops before its start for another reason still publishes the step it stopped at."""
    s = _session()
    io = FakeIO(s)
    t = T0 + 5.0
    s.readiness(True, t)
    clocks = [Endpoint("/axle1/plant", "p1"), Endpoint("/axle2/plant", "p2")]
    with pytest.raises(LockstepError) as refused:
        s.try_start(t + 1.0, True, lambda: clocks, "/axle1/plant", 7)
    s.on_fault(str(refused.value), io)
    assert [e for e in io.events if e[0] == "step"] == [] and s.published_steps == 0
    assert ("end", 1) in io.events and s.error.startswith("lockstep: refusing to start: another /clock publisher")
    timed_out = _session()
    io = FakeIO(timed_out)
    timed_out.on_fault("lockstep: no controller", io)
    assert [e for e in io.events if e[0] == "step"] == [("step", 0)]


def test_commands_advance_the_simulation_like_a_bare_simulator() -> None:
    s = _started()
    ref = Simulator(s.cfg)
    for k, torque in enumerate([0.0, 500.0, 1500.0, 1500.0]):
        decision, reason = s.command(k, torque, T0 + 10 + k * 1e-3)
        assert (decision, reason) == (Decision.APPLY, "")
        ref.advance(torque)
        s.published(T0 + 10 + k * 1e-3)
    assert s.step == 4 and s.applied_nm == 1500.0
    assert s.sim.outputs().inertia_speeds_rad_s.tolist() == ref.outputs().inertia_speeds_rad_s.tolist()
    assert s.stamp_ns == step_to_ns(4, s.cfg.dt_s)
    assert s.summary()["published_steps"] == 4 and s.stepping_wall_s == pytest.approx(3e-3)


def test_a_repeat_is_a_duplicate_a_conflict_and_a_future_step_are_faults() -> None:
    s = _started()
    s.command(0, 100.0, T0 + 10)
    assert s.command(0, 100.0, T0 + 10)[0] is Decision.DUPLICATE
    decision, reason = s.command(0, 90.0, T0 + 10)
    assert decision is Decision.CONFLICT and "two different drive/torque_command for step 0" in reason
    assert s.command(5, 0.0, T0 + 10)[0] is Decision.FUTURE
    assert s.command(1, math.nan, T0 + 10)[0] is Decision.NON_FINITE


def test_commands_before_the_start_or_after_a_fault_are_ignored() -> None:
    s = _session()
    assert s.command(0, 100.0, T0)[0] is Decision.IGNORED and s.step == 0
    s = _started()
    assert s.fail("lockstep: something") and s.exit_code == 1 and s.error == "lockstep: something"
    assert s.command(0, 100.0, T0 + 10)[0] is Decision.IGNORED and s.step == 0
    assert s.fail("a second fault") and s.error == "lockstep: something"  # the first cause is kept
    s.done = True
    assert not s.fail("after the end")  # nothing more to do once the run is over
    rt = _session(mode="realtime")
    assert rt.fail("watchdog") and rt.exit_code == 0  # real time goes on, ramping
    assert not rt.fail("again")  # reported once


def test_a_fault_ramps_the_applied_torque_to_zero_at_the_watchdog_rate() -> None:
    s = _started()
    for k in range(3):
        s.command(k, 6000.0, T0 + 10)
    published: list[int] = []
    s.fail("command authority: test")
    steps = s.ramp(lambda: published.append(s.step))
    rate = s.settings.watchdog_ramp_nm_per_s
    assert steps == ramp_steps(6000.0, rate, s.cfg.dt_s) == len(published) == 120
    assert published == list(range(4, 4 + steps)) and s.applied_nm == 0.0
    assert s.ramp(lambda: published.append(-1)) == 0  # nothing more to ramp


def test_a_second_publisher_faults_at_once_and_is_reported_once_named() -> None:
    s = _started()
    assert s.check_authority([CTRL], T0 + 10) is None and s.authority.authorised == CTRL
    # an unnamed second publisher: the fault acts at once, the report waits for discovery to name it
    assert s.check_authority([CTRL, UNNAMED], T0 + 11) is None and s.fault
    assert s.command(3, 0.0, T0 + 11)[0] is Decision.IGNORED
    message = s.check_authority([CTRL, UNNAMED], T0 + 11 + NAME_WAIT_S)
    assert message is not None and message.startswith("command authority: /axle1/drive/torque_command has 2")
    # named at once: reported at once
    s = _started()
    s.check_authority([CTRL], T0 + 10)
    message = s.check_authority([CTRL, INTRUDER], T0 + 10)
    assert message is not None and "/axle1/controller, /intruder" in message


def test_the_health_says_waiting_running_and_names_the_fault() -> None:
    s = _session()
    (f,) = s.findings()
    assert (f.name, f.level, f.message, f.hardware_id) == ("plant", Level.OK, "waiting", "simulation")
    assert f.values["done"] == "false" and f.values["published_steps"] == 0
    s = _started()
    assert s.findings()[0].message == "running"
    s.fail("lockstep: no drive/torque_command for step 0 within 5 s")
    (f,) = s.findings()
    assert f.level is Level.ERROR and f.message == "lockstep: no drive/torque_command for step 0 within 5 s"


def test_a_late_command_times_out_naming_the_step() -> None:
    s = _started()
    s.published(T0 + 10)
    s.check_timeout(T0 + 14.9)
    with pytest.raises(LockstepError, match="no drive/torque_command for step 0 within 5 s"):
        s.check_timeout(T0 + 15.1)


def test_real_time_stale_commands_are_ignored_and_the_watchdog_trips() -> None:
    s = _session(mode="realtime")
    assert s.stamp_ns == 0  # simulation time, as /clock, in real time too
    assert s.command(0, 800.0, T0)[0] is Decision.APPLY
    assert not s.tick(T0 + 0.001) and s.applied_nm == 800.0
    for _ in range(20):
        s.tick(T0 + 0.002)
    # a command for a step older than the watchdog timeout (10 ms) is stale: counted, not applied
    assert s.command(0, 900.0, T0 + 0.002)[0] is Decision.IGNORED and s.lockstep.duplicates == 1
    assert s.command(s.step, math.inf, T0 + 0.002)[0] is Decision.NON_FINITE
    trip_step = s.step
    assert s.tick(T0 + 0.05)  # no fresh command for 10 ms: tripped, ramping
    assert s.watchdog_tripped
    assert s.applied_nm < 800.0 and s.findings()[0].level is Level.ERROR
    # a fresh command recovers it; the summary still tells of the trip, with its step
    assert s.command(s.step, 700.0, T0 + 0.051)[0] is Decision.APPLY
    assert not s.tick(T0 + 0.052) and not s.watchdog_tripped and s.findings()[0].level is Level.OK
    assert s.summary()["watchdog"] == {"trips": 1, "late_steps": 1, "first_trip_step": trip_step}
    assert s.findings()[0].values["watchdog_trips"] == 1


def test_the_summary_of_no_run() -> None:
    assert NO_RUN == {
        "steps": 0,
        "published_steps": 0,
        "stepping_wall_s": None,
        "error": "",
        "command_latency": None,
        "watchdog": None,
    }
    assert _session().summary() == {**NO_RUN}


def test_real_time_measures_each_steps_command_latency_at_the_drive() -> None:
    s = _session(mode="realtime")
    t = T0
    for k in range(4):
        s.published(t)  # step k out at t
        assert s.command(k, 100.0, t + 0.0004 * (k + 1))[0] is Decision.APPLY  # its command 0.4, 0.8, ... ms later
        t += 1e-3
        s.tick(t)
    s.published(t)  # step 4 out, never answered
    lat = s.summary()["command_latency"]
    assert isinstance(lat, dict)
    assert (lat["steps_sent"], lat["steps_answered"]) == (5, 4)
    assert lat["max_ms"] == pytest.approx(1.6) and 0.8 <= lat["p50_ms"] <= 0.81
    assert lat["within_limit_percent"] == pytest.approx(80.0)  # 4 of the 5 steps sent
    assert s.findings()[0].values["command_latency_max_ms"] == "1.60"
    lockstep = _started()
    lockstep.published(T0)
    assert lockstep.summary()["command_latency"] is None and lockstep.latency.steps_sent == 0


class FakeIO:
    """The node side of the session (DriveIO), recording what the session asked for."""

    def __init__(self, session: DriveSession) -> None:
        self.configured_session = session
        self.events: list[tuple[str, Any]] = []
        self.logger = self

    def info(self, message: str) -> None:
        self.events.append(("info", message))

    def warning(self, message: str) -> None:
        self.events.append(("warning", message))

    def error(self, message: str) -> None:
        self.events.append(("error", message))

    def publish_step(self) -> None:
        self.events.append(("step", self.configured_session.step))

    def report_health(self) -> None:
        self.events.append(("health", self.configured_session.findings()[0].level))

    def end_run(self) -> None:
        self.events.append(("end", self.configured_session.exit_code))


def test_a_lockstep_run_publishes_every_step_and_ends_at_its_duration() -> None:
    s = _started(duration_s=0.005)
    io = FakeIO(s)
    for k in range(5):
        s.on_command(k, 100.0, T0 + 10, io)
    s.on_command(2, 100.0, T0 + 10, io)  # after the end: ignored, nothing published
    assert [e for e in io.events if e[0] == "step"] == [("step", k) for k in range(1, 6)]
    assert io.events[-4:] == [("step", 5), ("info", "run complete: 5 steps"), ("health", Level.OK), ("end", 0)]
    assert s.done and s.complete


def test_a_conflicting_command_stops_the_run_ramping_every_step_published() -> None:
    s = _started()
    io = FakeIO(s)
    s.on_command(0, 5000.0, T0 + 10, io)
    s.on_command(1, 5000.0, T0 + 10, io)
    s.on_command(0, 5000.0, T0 + 10, io)  # an equal repeat: a logged duplicate, the run goes on
    assert io.events[-1][0] == "warning" and "step 0" in str(io.events[-1][1])
    io.events.clear()
    s.on_command(1, 10.0, T0 + 10, io)
    # two commanders, though discovery may not show the second yet: nothing more is applied, and the
    # authority check reports it naming both publishers as soon as it sees them
    assert s.fault and not io.events
    s.on_command(2, 5000.0, T0 + 10, io)
    assert not io.events  # held
    ctrl, rogue = Endpoint("/axle1/controller", "aa01"), Endpoint("/intruder", "bb02")
    assert (
        s.check_authority([ctrl], T0 + 10.1) is None
    )  # the first check authorises the controller; the second not seen
    message = s.check_authority([ctrl, rogue], T0 + 10.2)
    assert message is not None and message.startswith("command authority: /axle1/drive/torque_command has 2")
    assert "/axle1/controller, /intruder" in message and "two different drive/torque_command for step 1" in message
    s.on_fault(message, io)
    errors = [m for kind, m in io.events if kind == "error"]
    assert errors == [message]
    ramp = [k for kind, k in io.events if kind == "step"]
    assert len(ramp) == ramp_steps(5000.0, s.settings.watchdog_ramp_nm_per_s, s.cfg.dt_s) and s.applied_nm == 0.0
    assert io.events[-2:] == [("health", Level.ERROR), ("end", 1)]


def test_a_conflict_from_one_publisher_alone_is_reported_after_the_name_wait() -> None:
    """Two different commands for one step while discovery shows a single publisher (a controller that sent
    two): reported once :data:`NAME_WAIT_S` has passed, with the publisher seen."""
    s = _started()
    io = FakeIO(s)
    s.on_command(0, 5000.0, T0 + 10, io)
    s.on_command(0, 10.0, T0 + 10, io)
    ctrl = Endpoint("/axle1/controller", "aa01")
    assert s.check_authority([ctrl], T0 + 10 + NAME_WAIT_S - 0.1) is None
    message = s.check_authority([ctrl], T0 + 10 + NAME_WAIT_S)
    assert message == (
        "command authority: two different drive/torque_command for step 0: 5000.0 N*m applied, then 10.0 N*m "
        "(publishers seen: /axle1/controller)"
    )


def test_a_fault_before_the_start_publishes_the_step_it_stopped_at() -> None:
    s = _session()
    io = FakeIO(s)
    s.on_fault("lockstep: no controller", io)
    assert io.events == [("error", "lockstep: no controller"), ("step", 0), ("health", Level.ERROR), ("end", 1)]


def test_a_real_time_fault_is_reported_and_the_run_goes_on() -> None:
    s = _session(mode="realtime", duration_s=0.003)
    io = FakeIO(s)
    s.on_command(0, 800.0, T0, io)
    s.on_fault("command authority: a second publisher", io)
    assert io.events[-2:] == [("error", "command authority: a second publisher"), ("health", Level.ERROR)]
    for k in range(3):
        s.on_tick(T0 + 0.001 * (k + 1), io)
    assert [k for kind, k in io.events if kind == "step"] == [1, 2, 3] and io.events[-1] == ("end", 0)
    assert s.applied_nm < 800.0  # the fault ramps the torque although the command is fresh


def _no_source_run(s: DriveSession, io: FakeIO, until_s: float, publishers: int, t: float) -> float:
    """Real-time periods of 1 ms from ``t`` to ``until_s``, the authority's 20 ms check of the command source
    with ``publishers`` matched, as the node's watch timer does; returns the time reached."""
    k = 0
    while t < until_s:
        s.published(t)
        s.on_tick(t, io)
        if k % 20 == 0 and (message := s.check_command_source(publishers, t)) is not None:
            s.on_fault(message, io)
        t, k = t + 1e-3, k + 1
    return t


def test_a_real_time_drive_that_no_command_reaches_reports_no_command_source() -> None:
    """A hand-started real-time plant without a controller answered 0 of 12001 steps, said OK and exited 0.
    After the start-up grace (watchdog.start_grace_s of periods, no publisher matched) it is a fault, named."""
    s = _session(mode="realtime", duration_s=10.0)
    io = FakeIO(s)
    grace = s.settings.watchdog_start_grace_s
    t = _no_source_run(s, io, T0 + grace - 0.01, 0, T0)
    assert s.findings()[0].level is Level.OK and not s.error  # within the grace: waiting is normal
    t = _no_source_run(s, io, t + 0.05, 0, t)
    finding = s.findings()[0]
    assert finding.level is Level.ERROR, finding
    assert finding.message.startswith(f"no command source: no drive/torque_command {grace:g} s into the real-time")
    assert re.search(r"\(no publisher of it matched; 0 of \d+ steps answered\)", finding.message), finding.message
    assert [e for e in io.events if e[0] == "error"] == [("error", finding.message)]  # reported once
    t = _no_source_run(s, io, t + 0.5, 0, t)
    assert [e for e in io.events if e[0] == "error"] == [("error", finding.message)]  # and not again
    assert s.summary()["command_latency"]["steps_answered"] == 0  # type: ignore[index]
    # a command that comes now does not resume the run: the fault holds the torque at zero
    s.on_command(s.step, 800.0, t, io)
    s.on_tick(t + 1e-3, io)
    assert s.applied_nm == 0.0 and s.fault


def test_a_command_source_matched_late_gets_its_own_grace() -> None:
    """A controller started by hand after the drive: the grace counts from its publisher's match. One that is
    matched and never sends a command is a missing source too, named as such."""
    s = _session(mode="realtime", duration_s=10.0)
    io = FakeIO(s)
    grace = s.settings.watchdog_start_grace_s
    t = _no_source_run(s, io, T0 + 0.8 * grace, 0, T0)
    t = _no_source_run(s, io, T0 + 1.5 * grace, 1, t)  # matched at 0.8 grace: its grace runs to 1.8 grace
    assert not s.error and s.findings()[0].level is Level.OK
    _no_source_run(s, io, T0 + 1.9 * grace, 1, t)
    assert s.error.startswith("no command source") and "(its publisher sent none;" in s.error, s.error


def test_a_real_time_drive_commanded_in_time_is_not_a_missing_source() -> None:
    s = _session(mode="realtime", duration_s=6.0)
    io = FakeIO(s)
    t, grace = T0, s.settings.watchdog_start_grace_s
    for k in range(round(2.5 * grace / 1e-3)):
        s.published(t)
        if k >= round(0.9 * grace / 1e-3):  # the controller answered 0.9 grace into the run
            s.on_command(s.step, 500.0, t, io)
        s.on_tick(t + 1e-4, io)
        if k % 20 == 0 and (message := s.check_command_source(1, t)) is not None:
            s.on_fault(message, io)
        t += 1e-3
    assert not s.error and s.findings()[0].level is Level.OK and s.applied_nm == 500.0


def test_a_lockstep_drive_has_no_start_grace() -> None:
    s = _started()
    assert s.check_command_source(0, T0 + 3600.0) is None  # lockstep has its own start and command timeouts
