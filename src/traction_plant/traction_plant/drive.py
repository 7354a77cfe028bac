"""The drive interface's run policy without ROS: one :class:`Simulator` run under lockstep or real-time command.

:class:`DriveSession` holds everything the plant node decides: when a lockstep
run may start (readers matched, ``lockstep.start_delay_s``, the discovery
settle time, the start timeout), what a command means
(:class:`traction_plant.lockstep.Lockstep`), the real-time dead-man
(:class:`traction_plant.lockstep.Watchdog`), the command-authority doubt
(:mod:`traction_runtime.authority`), the ramp to zero on a fault or a
deactivation, and when the run is over. The node (:mod:`traction_plant.node`)
converts messages, asks the graph, publishes and logs. Times are monotonic
seconds passed in by the caller, so every decision is testable without a clock.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Sequence
from typing import Any, Protocol

from traction_contract.errors import LockstepError
from traction_plant.config import PlantMode, PlantNodeSettings
from traction_plant.lockstep import CommandLatency, Decision, Lockstep, Watchdog, ramp_toward_zero
from traction_plant.simulation import PlantConfig, Simulator
from traction_runtime.authority import NAME_WAIT_S, CommandAuthority, Endpoint, describe, foreign_clocks, names_known
from traction_runtime.findings import Finding, Level
from traction_runtime.timebase import step_to_ns

#: :meth:`DriveSession.summary` of a node never configured
NO_RUN: dict[str, object] = {
    "steps": 0,
    "published_steps": 0,
    "stepping_wall_s": None,
    "error": "",
    "command_latency": None,
    "watchdog": None,
}


class Start(enum.Enum):
    """Where a lockstep run stands before its first step."""

    WAITING = "waiting"
    START = "start"


class Logger(Protocol):
    """What the session logs to (an rclpy logger has these)."""

    def info(self, message: str) -> Any: ...
    def warning(self, message: str) -> Any: ...
    def error(self, message: str) -> Any: ...


class DriveIO(Protocol):
    """What the session needs of its node to act on a decision (the plant node; a list-recording fake in tests)."""

    @property
    def logger(self) -> Logger: ...
    def publish_step(self) -> None:
        """Publish the current step (``drive/feedback``, ``vehicle/speed``, ``/clock``, ``plant/state``)."""

    def report_health(self) -> None:
        """Publish :meth:`DriveSession.findings` on ``/diagnostics``."""

    def end_run(self) -> None:
        """The run is over: the node deactivates itself."""


class DriveSession:
    """One run of the simulated drive (module docstring).

    Parameters
    ----------
    cfg, settings
        The plant's physics and node settings (:func:`traction_plant.config.plant_config_from_parameters`).
    now_s
        Monotonic time the node came up (the discovery settle time counts from it).
    """

    def __init__(self, cfg: PlantConfig, settings: PlantNodeSettings, now_s: float) -> None:
        self.cfg, self.settings = cfg, settings
        self.sim = self._make_simulator(cfg)
        self.lockstep = Lockstep()
        self.watchdog = Watchdog(settings.watchdog_timeout_s, settings.watchdog_ramp_nm_per_s, cfg.dt_s)
        #: real time: publish of a step -> arrival of its command, as the drive sees it
        self.latency = CommandLatency()
        self.steps_total = round(settings.duration_s / cfg.dt_s) if settings.duration_s > 0 else None
        self.started = False
        self.done = False
        self.fault = False  # invalid or unauthorised command, or a doubt about one (sticky)
        self.error = ""
        self.exit_code = 0
        self.applied_nm = 0.0
        self.authority_fault_since_s: float | None = None
        self.conflict: str | None = None  # the first conflicting command: a doubt about the command authority
        self.authority = CommandAuthority("drive/torque_command")
        self._t_node = now_s
        self._t_activated = now_s
        self._ready_since: float | None = None
        self.last_published_s = math.inf
        self.published_steps = 0  # what a supervisor drains the recorder against
        self.stepping_first_s: float | None = None
        self.first_trip_step: int | None = None  # real time: the step at which the watchdog first tripped
        self.source_matched_s: float | None = None  # real time: when a command publisher was first matched
        self.refused_start = False  # lockstep: another /clock publisher was found at the start

    def _make_simulator(self, cfg: PlantConfig) -> Simulator:
        """The simulated drive this session runs (one axle's; a vehicle's session gives its own)."""
        return Simulator(cfg)

    @property
    def lockstep_mode(self) -> bool:
        """True in lockstep, False in real time."""
        return self.settings.mode is PlantMode.LOCKSTEP

    @property
    def step(self) -> int:
        """The simulator's current step."""
        return int(self.sim.step_index)

    def activate(self, now_s: float, command_topic: str = "drive/torque_command") -> None:
        """The node was activated: the start timeout counts from here, and the command authority
        (:class:`~traction_runtime.authority.CommandAuthority`) takes the next sole publisher of ``command_topic``."""
        self._t_activated, self._ready_since, self.last_published_s = now_s, None, math.inf
        self.authority = CommandAuthority(command_topic)

    def published(self, now_s: float) -> None:
        """The node published the outputs of the current step at ``now_s``."""
        self.last_published_s = now_s
        self.stepping_first_s = self.stepping_first_s if self.stepping_first_s is not None else now_s
        self.published_steps += 1
        if not self.lockstep_mode:
            self.latency.sent(self.step, now_s)

    @property
    def stepping_wall_s(self) -> float | None:
        """Wall time from the first to the last step published (start-up and linger excluded); ``None`` before
        two steps."""
        first = self.stepping_first_s
        return None if first is None or self.last_published_s <= first else self.last_published_s - first

    # --- lockstep start ------------------------------------------------------------------------
    def readers_matched(self, *counts: int) -> bool:
        """The matched subscriber counts of ``/clock``, ``drive/feedback``, ``vehicle/speed`` and ``plant/state``
        (and the publishers of ``drive/torque_command``) meet ``lockstep.min_subscribers`` /
        ``lockstep.wait_for_state_subscribers``: at least one controller. ``counts`` are in that order."""
        clock, feedback, speed, state, commanders = counts
        need = self.settings.min_subscribers
        return (
            clock >= need[0]
            and feedback >= max(1, need[1])
            and speed >= need[2]
            and state >= max(need[3], self.settings.wait_for_state_subscribers)
            and commanders >= 1
        )

    def readiness(self, matched: bool, now_s: float) -> Start:
        """``START`` once ``matched`` has held for ``start_delay_s`` and the node is ``discovery_settle_s`` old.

        Raises
        ------
        LockstepError
            No controller within ``lockstep.start_timeout_s`` of the activation.
        """
        s = self.settings
        if not matched:
            self._ready_since = None
        elif self._ready_since is None:
            self._ready_since = now_s
        if (
            self._ready_since is not None
            and now_s - self._ready_since >= s.start_delay_s
            and now_s - self._t_node >= s.discovery_settle_s
        ):
            return Start.START
        if now_s - self._t_activated > s.start_timeout_s:
            raise LockstepError(
                f"lockstep: no controller on drive/feedback + drive/torque_command within {s.start_timeout_s:g} s"
            )
        return Start.WAITING

    def waited_s(self, now_s: float) -> tuple[float, float]:
        """(readers matched, first step) in seconds after the activation, for the start log."""
        ready = self._ready_since if self._ready_since is not None else now_s
        return ready - self._t_activated, now_s - self._t_activated

    def try_start(
        self, now_s: float, matched: bool, clock_publishers: Callable[[], Sequence[Endpoint]], me: str, domain_id: int
    ) -> str | None:
        """Start the lockstep run once :meth:`readiness` says so and no other node publishes ``/clock``;
        returns the start's log line (``None`` while waiting).

        Raises
        ------
        LockstepError
            The start timeout, or another ``/clock`` publisher on the domain (named).
        """
        if self.readiness(matched, now_s) is Start.WAITING:
            return None
        refusal = foreign_clocks(clock_publishers(), me, domain_id)
        if refusal is not None:
            self.refused_start = True  # another node owns the domain's time: this drive publishes nothing
            raise LockstepError(refusal)
        self.started = True
        matched_s, first_s = self.waited_s(now_s)
        return (
            f"lockstep start: readers matched {matched_s:.2f} s after activation, first step {first_s:.2f} s after; "
            f"commanded by {self.commanders()}"
        )

    def commanders(self) -> str:
        """The command source the authority has taken, named for the logs (``none`` before one)."""
        return describe([self.authority.authorised] if self.authority.authorised else [])

    def check_timeout(self, now_s: float) -> None:
        """Raise :class:`LockstepError` when the command of the current step is later than ``lockstep.timeout_s``."""
        if self.started and now_s - self.last_published_s > self.settings.lockstep_timeout_s:
            raise LockstepError(
                f"lockstep: no drive/torque_command for step {self.step} within {self.settings.lockstep_timeout_s:g} s"
            )

    # --- commands --------------------------------------------------------------------------------
    def command(self, command_step: int, torque_nm: float, now_s: float) -> tuple[Decision, str]:
        """One ``drive/torque_command``. Lockstep: ``APPLY`` advances the simulator one period (the caller
        publishes); a fault decision is to be passed to :meth:`fail`. Real time: a fresh finite command feeds the
        watchdog (``APPLY``), a stale one is ``IGNORED`` (counted), a non-finite one a ``NON_FINITE`` fault."""
        if self.done or (self.fault and self.lockstep_mode):
            return Decision.IGNORED, "no command is applied (run over, or a fault)"
        if not self.lockstep_mode:
            if self.watchdog.is_stale(self.step, command_step):
                self.lockstep.duplicates += 1
                return Decision.IGNORED, f"stale drive/torque_command for step {command_step} (at {self.step})"
            if not math.isfinite(torque_nm):
                return Decision.NON_FINITE, f"torque_reference_nm = {torque_nm!r} (step {command_step}) is not finite"
            self.watchdog.command(torque_nm, now_s)
            self.latency.answered(command_step, now_s)
            return Decision.APPLY, ""
        if not self.started:
            return Decision.IGNORED, "lockstep not started"
        decision, reason = self.lockstep.decide(self.step, command_step, torque_nm)
        if decision is Decision.APPLY:
            self.applied_nm = self.lockstep.applied_nm
            self.sim.advance(self.applied_nm)
        return decision, reason

    def tick(self, now_s: float) -> bool:
        """One real-time period: advance with the watchdog's torque; True if the watchdog just tripped."""
        self.started = True
        self.applied_nm, tripped = self.watchdog.tick(now_s, fault=self.fault)
        if tripped and self.first_trip_step is None:
            self.first_trip_step = self.step
        self.sim.advance(self.applied_nm)
        return tripped

    @property
    def watchdog_tripped(self) -> bool:
        """Real time: the last command is older than ``watchdog.timeout_s``."""
        return self.watchdog.tripped

    @property
    def complete(self) -> bool:
        """The scenario's duration is reached."""
        return self.steps_total is not None and self.step >= self.steps_total

    # --- faults, authority and the end -----------------------------------------------------------
    def check_authority(self, commanders: Sequence[Endpoint], now_s: float) -> str | None:
        """Check the publishers of the command topic; returns the fault message once it is due.

        A problem acts at once (:attr:`fault`: no command applied in lockstep, the torque ramps in real time);
        its report waits up to :data:`~traction_runtime.authority.NAME_WAIT_S` for discovery to name the nodes.
        """
        problem = self.authority.check(commanders)
        if problem is None and self.conflict is None:
            return None
        if self.authority_fault_since_s is None:
            self.authority_fault_since_s, self.fault = now_s, True
        waited = now_s - self.authority_fault_since_s >= NAME_WAIT_S
        if problem is None:  # a conflicting command whose second publisher discovery has not shown yet
            return f"command authority: {self.conflict} (publishers seen: {describe(commanders)})" if waited else None
        if not names_known(commanders) and not waited:
            return None
        return f"command authority: {problem}" + (f"; {self.conflict}" if self.conflict else "")

    def check_command_source(self, publishers: int, now_s: float) -> str | None:
        """Real time: the fault message of a drive that no command has reached, once it is due; ``None`` before.

        The start-up grace (``watchdog.start_grace_s``) counts from the first period, or from the moment a
        publisher of the command topic was first matched if that is later (discovery of a controller started
        after the drive): a drive never commanded by then has no command source. The fault holds the torque at
        zero for the rest of the run, as any fault does; the summary's ``command_latency`` counts 0 answered.

        Parameters
        ----------
        publishers
            The matched publishers of ``drive/torque_command`` now.
        now_s
            Monotonic time, s.
        """
        first = self.stepping_first_s
        if self.lockstep_mode or self.done or self.error or first is None or self.watchdog.latest_nm is not None:
            return None
        if publishers > 0 and self.source_matched_s is None:
            self.source_matched_s = now_s
        since = max(first, self.source_matched_s if self.source_matched_s is not None else first)
        grace = self.settings.watchdog_start_grace_s
        if now_s - since <= grace:
            return None
        seen = "no publisher of it matched" if self.source_matched_s is None else "its publisher sent none"
        return (
            f"no command source: no drive/torque_command {grace:g} s into the real-time run ({seen}; "
            f"{self.latency.steps_answered} of {self.latency.steps_sent} steps answered), torque held at zero"
        )

    def fail(self, message: str) -> bool:
        """A fault that ends a lockstep run (real time: the watchdog ramps the torque, the run goes on); False if
        there is nothing more to do (the run is over, or a real-time fault is already reported)."""
        if self.done or (self.error and not self.lockstep_mode):
            return False
        self.fault = True
        self.error = self.error or message
        if self.lockstep_mode:
            self.exit_code = 1
        return True

    def ramp(self, publish: Callable[[], object]) -> int:
        """Advance with the applied torque ramped to zero at ``watchdog.ramp_nm_per_s``, calling ``publish`` after
        each step; returns the number of steps. Used at a lockstep fault and at a deactivation during a run."""
        rate, dt, steps = self.settings.watchdog_ramp_nm_per_s, self.cfg.dt_s, 0
        while self.applied_nm != 0.0:
            self.applied_nm = ramp_toward_zero(self.applied_nm, rate, dt)
            self.watchdog.applied_nm = self.applied_nm
            self.sim.advance(self.applied_nm)
            publish()
            steps += 1
        return steps

    @property
    def stamp_ns(self) -> int:
        """The stamp of the current step's messages: its simulation time, in lockstep and in real time alike,
        the time ``/clock`` carries (:func:`~traction_runtime.timebase.step_to_ns`): one time base per bag."""
        return step_to_ns(self.step, self.cfg.dt_s)

    # --- acting on the decisions (through the node's DriveIO) ---------------------------------------
    def on_command(self, command_step: int, torque_nm: float, now_s: float, io: DriveIO) -> None:
        """A ``drive/torque_command``: a fault stops the run, an applied lockstep command publishes the next
        step, a duplicate is logged (:meth:`command` decides)."""
        decision, reason = self.command(command_step, torque_nm, now_s)
        self.act_on(decision, reason, now_s, io)

    def act_on(self, decision: Decision, reason: str, now_s: float, io: DriveIO) -> None:
        """What a command's ``decision`` does (:meth:`on_command`; a vehicle's axle commands alike)."""
        if decision is Decision.CONFLICT:
            # two different commands for one step: two commanders, although discovery may not show the second
            # publisher yet (under load a command of the intruder's came before). No command is applied from
            # now on; the authority check (:meth:`check_authority`, every 20 ms) reports it with the publishers named.
            self.conflict = self.conflict or reason
            self.fault = True
            if self.authority_fault_since_s is None:
                self.authority_fault_since_s = now_s
        elif decision.is_fault:
            self.on_fault(reason, io)
        elif decision is Decision.APPLY and self.lockstep_mode:
            self.advanced(io)
        elif decision is Decision.DUPLICATE:
            io.logger.warning(f"ignoring {reason}")

    def on_tick(self, now_s: float, io: DriveIO) -> None:
        """One real-time period (:meth:`tick`); the watchdog's trip is logged and reported."""
        if self.done:
            return
        if self.tick(now_s):
            io.logger.error("watchdog: torque commands late, torque ramped to zero")
            io.report_health()
        self.advanced(io)

    def advanced(self, io: DriveIO) -> None:
        """A step was simulated: publish it; the end of the scenario ends the run."""
        io.publish_step()
        if self.complete:
            io.logger.info(f"run complete: {self.step} steps")
            self.finish(io)

    def on_fault(self, message: str, io: DriveIO) -> None:
        """A fault (:meth:`fail`): lockstep stops the run with the torque ramped to zero, every step published
        (before the start: the step it stopped at, unless the start was refused for another time owner, whose
        graph a ``/clock`` at t = 0 would send back in time); real time reports it and ramps on under the
        watchdog."""
        if not self.fail(message):
            return
        io.logger.error(message)
        if not self.lockstep_mode:
            io.report_health()
            return
        if not self.started and not self.refused_start:
            io.publish_step()
        self.ramp(io.publish_step)
        self.finish(io)

    def finish(self, io: DriveIO) -> None:
        """The run is over: the final health (``done``), then the run ends."""
        self.done = True
        io.report_health()
        io.end_run()

    # --- what the node reports -----------------------------------------------------------------------
    def findings(self) -> list[Finding]:
        """The drive's health for ``/diagnostics``: ERROR on a fault, an authority doubt or a tripped watchdog."""
        ok = not (self.error or self.fault or self.watchdog_tripped)
        if ok:
            text = "running" if self.started or not self.lockstep_mode else "waiting"
        elif self.error:
            text = self.error
        elif self.authority_fault_since_s is not None:
            text = "command authority: a second publisher on drive/torque_command (being named), torque ramped to zero"
        else:
            text = "watchdog: torque commands late, torque ramped to zero"
        values = {
            "mode": self.settings.mode.value,
            "step": self.step,
            "stale_commands": self.lockstep.duplicates,
            "applied_torque_nm": f"{self.applied_nm:.1f}",
            "published_steps": self.published_steps,
            "done": str(self.done).lower(),
        }
        if not self.lockstep_mode:
            values["command_latency_p99_ms"] = f"{1e3 * self.latency.percentile_s(99):.2f}"
            values["command_latency_max_ms"] = f"{1e3 * self.latency.max_s:.2f}"
            values["watchdog_trips"] = self.watchdog.trips
        return [Finding("plant", Level.OK if ok else Level.ERROR, text, values, "simulation")]

    def summary(self) -> dict[str, object]:
        """Steps, steps published, the stepping wall time, the error ("" if none; :data:`NO_RUN` before a run) and,
        in real time, the command latency (:meth:`CommandLatency.summary`, limit 2 ms) and the watchdog's trips
        (:meth:`watchdog_summary`)."""
        return {
            "steps": self.step,
            "published_steps": self.published_steps,
            "stepping_wall_s": self.stepping_wall_s,
            "error": self.error,
            "command_latency": None if self.lockstep_mode else self.latency.summary(),
            "watchdog": None if self.lockstep_mode else self.watchdog_summary(),
        }

    def watchdog_summary(self) -> dict[str, int | None]:
        """Real time: how often the watchdog tripped (``trips``; one that recovered on the next fresh command
        counts too), the periods it ramped the torque (``late_steps``) and the step of its first trip."""
        return {
            "trips": self.watchdog.trips,
            "late_steps": self.watchdog.late_periods,
            "first_trip_step": self.first_trip_step,
        }
