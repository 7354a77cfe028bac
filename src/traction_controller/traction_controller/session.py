"""One controller's run-time session without ROS: parameters, the core, the speed join, bumpless rebuilds.

The controller node (:mod:`traction_controller.node`) converts messages and
parameters and publishes; everything it decides lives here, deterministic and
testable without DDS:

* :func:`configure` turns parameter values into the PI, the slip reference and
  the scheme's core (:class:`traction_controller.core.TractionControllerCore`),
  refusing a bad value with its name;
* the **speed join**: step ``k``'s feedback is answered with step ``k``'s
  ground speed (lockstep determinism). The two topics arrive in either order;
  a feedback waits, at most until the next one, for its speed sample
  (:meth:`ControllerSession.on_feedback`, :meth:`ControllerSession.on_speed`);
* **NaN handling**: a non-finite motor speed, torque or ground speed gives a
  non-finite reference, and the core latches FAULT naming the field and value
  (the command ramps to zero);
* the **bumpless scheme switch** (:meth:`ControllerSession.reconfigure`): a new
  core that continues from the last torque, the modal state / absorber schemes
  started by the sliding factor (Fig. 6.7), the state machine's state kept;
* the wear adaptation on a new reduced model (:meth:`ControllerSession.on_wear`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from traction_contract.errors import ParameterError, TractionError
from traction_controller import schemes
from traction_controller.controller_design import build_core, wear_parameters
from traction_controller.core import Scheme, State, TractionControllerCore
from traction_controller.liveness import FeedbackWatch
from traction_controller.speed import AntiWindup, PIParameters, SlipReference, TractionDemand
from traction_plant.drivetrain import DriveTrainParameters
from traction_runtime.authority import CommandAuthority, Endpoint, names_known
from traction_runtime.findings import Finding, Level


class FaultResetError(TractionError, RuntimeError):
    """A ``reset_fault`` that is refused: the FAULT's cause has not cleared (the message says which)."""


PARAMETERS: dict[str, tuple[Any, str]] = {
    "scheme": (
        "standard_pi",
        "control scheme: " + ", ".join(schemes.names(runtime_only=True)) + " (standard_pi = standard)",
    ),
    "drivetrain": ("branched", "drive-train series of the design stage (front-end mapping, modal-state tuning)"),
    "kappa_start_s": (0.0, "modal_state: time the sliding factor kappa leaves 0 (standard controller before), s"),
    "kappa_ramp_s": (0.0, "modal_state: kappa ramp 0 -> 1 (0 = hard switching, Fig. 6.8), s"),
    "passive_coupling": (True, "modal_state, virtual_absorber: passive readhesion beyond the active limit (Fig. 6.9)"),
    "max_amplitude_nm": (30_000.0, "passive readhesion: tolerance band of the T67 envelope (T_p* > 0 above it), N*m"),
    "kp_nms_per_rad": (2000.0, "PI gain K_p (Eq. 2.1), N*m*s/rad"),
    "tn_s": (0.05, "PI reset time T_N (Eq. 2.1), s"),
    "anti_windup": ("modified", "none | classic | modified (Fig. 6.6)"),
    "delta1_1_s": (20.0, "pole of the modified windup prevention, 1/s"),
    "torque_limit_nm": (10_000.0, "reference-torque limit, N*m"),
    "dt_s": (1e-3, "control period, s"),
    "slip_reference.times_s": ([0.0, 0.4], "breakpoints of the demanded slip, s"),
    "slip_reference.slips_m_s": ([0.0, 0.75], "demanded slip at the breakpoints, m/s"),
    "traction_demand.times_s": ([0.0], "breakpoints of the driver's traction demand, s"),
    "traction_demand.fractions": (
        [1.0],
        "the driver's traction demand at the breakpoints: the fraction of torque_limit_nm the controller may "
        "command (1 = the full limit)",
    ),
    "gear_ratio": (4.0, "motor/wheel speed ratio until drive/info arrives (then the drive's)"),
    "wheel_radius_m": (0.575, "wheel radius until drive/info arrives (then the drive's), m"),
    "status_period_s": (0.1, "period of controller/status, s"),
    "speed_join": (
        "same_step",
        "same_step: each feedback waits (at most until the next one) for the vehicle/speed of its step (lockstep "
        "determinism); latest: answered at once with the latest ground speed (a drive whose vehicle/speed comes "
        "at a lower rate or unsynchronised: no added latency)",
    ),
    "feedback_timeout_s": (
        0.5,
        "FAULT when drive/feedback stops for this long while active (wall clock, after the first sample), s; "
        "0 = off (traction run: the simulated drive's lockstep owns the timing)",
    ),
    "max_feedback_age_s": (
        0.0,
        "in real time against a drive that stamps drive/feedback with its wall clock: a sample older than this "
        "when it is read goes unanswered (a backlog, as the samples a late-matched reader is repaired at start-up); "
        "stamps more than an hour off this machine's clock are another time base and never checked, s; 0 = off "
        "(lockstep, replay: the drive owns the timing; traction run against an external drive sets 0.05)",
    ),
}

#: the inclusive range of each numeric parameter (declared as the ROS range, checked by :func:`configure`)
RANGES: dict[str, tuple[float, float]] = {
    "kappa_start_s": (0.0, 1e5),
    "kappa_ramp_s": (0.0, 1e3),
    "max_amplitude_nm": (0.0, 1e7),
    "kp_nms_per_rad": (1e-3, 1e7),
    "tn_s": (1e-4, 100.0),
    "delta1_1_s": (0.0, 1e4),
    "torque_limit_nm": (1.0, 1e6),
    "dt_s": (1e-5, 0.01),
    "gear_ratio": (0.1, 100.0),
    "wheel_radius_m": (0.1, 2.0),
    "status_period_s": (1e-3, 60.0),
    "feedback_timeout_s": (0.0, 60.0),
    "max_feedback_age_s": (0.0, 60.0),
}

#: a feedback stamp further than this from the wall clock is on another time base (a simulation's), s
WALL_CLOCK_SPAN_S = 3600.0


#: parameters the running node accepts through ``set_parameters`` (the others need a restart)
RUNTIME_PARAMETERS = {
    "scheme",
    "kp_nms_per_rad",
    "tn_s",
    "anti_windup",
    "delta1_1_s",
    "kappa_start_s",
    "kappa_ramp_s",
    "passive_coupling",
    "max_amplitude_nm",
    "slip_reference.times_s",
    "slip_reference.slips_m_s",
    "traction_demand.times_s",
    "traction_demand.fractions",
}


def _scheme(name: object) -> schemes.SchemeEntry:
    """The runtime scheme the ``scheme`` parameter names (ParameterError: unknown, or analysis only)."""
    try:
        return schemes.lookup(str(name), runtime=True)
    except ParameterError as exc:
        raise ParameterError(f"parameter {exc}") from exc


def configure(val: dict[str, Any]) -> tuple[SlipReference, Scheme, TractionControllerCore]:
    """Slip reference, scheme and core from parameter values; ParameterError names the bad one."""
    for name, (lo, hi) in RANGES.items():
        value = val[name]
        if isinstance(value, bool) or not isinstance(value, int | float) or not lo <= value <= hi:  # NaN fails
            raise ParameterError(f"parameter {name} must be a number in [{lo:g}, {hi:g}], got {value!r}")
    scheme = _scheme(val["scheme"]).scheme
    try:
        aw = AntiWindup(str(val["anti_windup"]))
    except ValueError:
        raise ParameterError(
            f"parameter anti_windup must be none, classic or modified, got {val['anti_windup']!r}"
        ) from None
    try:
        pi = PIParameters(
            kp_nms_per_rad=float(val["kp_nms_per_rad"]),
            tn_s=float(val["tn_s"]),
            torque_limit_nm=float(val["torque_limit_nm"]),
            anti_windup=aw,
            delta1_1_s=float(val["delta1_1_s"]),
            dt_s=float(val["dt_s"]),
        )
        slip_ref = SlipReference(
            tuple(float(x) for x in val["slip_reference.times_s"]),
            tuple(float(x) for x in val["slip_reference.slips_m_s"]),
        )
        extra = {
            "kappa_start_s": float(val["kappa_start_s"]),
            "kappa_ramp_s": float(val["kappa_ramp_s"]),
            "passive_coupling": bool(val["passive_coupling"]),
            "max_amplitude_nm": float(val["max_amplitude_nm"]),
            "traction_demand": TractionDemand(
                tuple(float(x) for x in val["traction_demand.times_s"]),
                tuple(float(x) for x in val["traction_demand.fractions"]),
            ),
        }
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"controller parameters: {exc}") from exc
    return slip_ref, scheme, build_core(scheme, pi, str(val["drivetrain"]), **extra)


#: the severity a transition into each state is logged at
STATE_LEVEL = {
    State.GO: Level.OK,
    State.PROCEED_WITH_CAUTION: Level.WARN,
    State.STOP: Level.WARN,
    State.FAULT: Level.ERROR,
}


@dataclass(frozen=True)
class StatusReport:
    """What ``controller/status`` carries (its field names; Fig. 6.17-6.18, Tab. 6.1)."""

    step: int
    state: int
    scheme: int
    transition_cause: str
    sliding_factor: float
    passive_torque_reduction_nm: float
    adhesion_gradient_estimate_s_m: float
    closed_loop_damping_1_s: float
    recommendation: int
    vibration_envelope_nm: float
    tolerance_band_nm: float


@dataclass(frozen=True)
class Answer:
    """The command for one feedback step."""

    step: int
    torque_nm: float
    saturated: bool
    state_changed: bool
    #: what the caller passed with the feedback (the node: its header), handed back with the answer
    tag: Any = None


class ControllerSession:
    """The controller's state between messages (module docstring).

    Parameters
    ----------
    values
        Parameter values (every key of :data:`PARAMETERS`).
    """

    def __init__(self, values: dict[str, Any]) -> None:
        self.values = dict(values)
        self.slip_ref, self.scheme, self.core = configure(self.values)
        self.gear_ratio = float(values["gear_ratio"])
        self.wheel_radius_m = float(values["wheel_radius_m"])
        if not (self.gear_ratio > 0 and self.wheel_radius_m > 0):
            raise ParameterError(
                f"gear_ratio and wheel_radius_m must be > 0, got {self.gear_ratio}, {self.wheel_radius_m}"
            )
        self.ground_speed_m_s: float | None = None
        self.info_received = False  # drive/info: the drive's gear ratio and wheel radius
        self.step = 0
        self.answered = 0
        self.saturated_steps = 0
        self.reconfigurations: list[str] = []
        #: every wear estimate received: what was estimated, what was adopted (or why not)
        self.wear_log: list[dict[str, Any]] = []
        self.model_revisions: list[int] = []
        self.wear: DriveTrainParameters | None = None  # the series at the last wear estimate
        self._state_seen = self.core.state
        self._speed_step = -1
        self._pending: tuple[int, float, float, float, Any] | None = None
        self.feedback_watch = FeedbackWatch(float(values["feedback_timeout_s"]))
        self.max_feedback_age_s = float(values["max_feedback_age_s"])
        self.stale_skipped, self.stale_oldest_s = 0, 0.0  # too old to answer: in all, the oldest
        self._stale_run = (0, 0.0)  # the current run of them: count, oldest
        self._stamps_off_clock = False
        join = str(values["speed_join"])
        if join not in ("same_step", "latest"):
            raise ParameterError(f"parameter speed_join must be 'same_step' or 'latest', got {join!r}")
        self._join_latest = join == "latest"
        self.info_problem: str | None = None  # the last drive/info's mismatch (drivetrain, period), if any
        self.fault_resets: list[dict[str, Any]] = []
        self.activate()

    def activate(self, feedback_topic: str = "drive/feedback") -> None:
        """Activated: the feedback authority takes the next sole publisher of ``feedback_topic``; the feedback
        timeout arms at the first sample."""
        self.authority = CommandAuthority(feedback_topic)
        self._named = False
        self.feedback_watch.arm()

    def feedback_seen(self, now_s: float) -> None:
        """A ``drive/feedback`` sample arrived at monotonic ``now_s`` (the timeout counts from the last one)."""
        self.feedback_watch.seen(now_s)

    def skip_stale(self, stamp_s: float, now_s: float) -> tuple[bool, str | None]:
        """Whether a ``drive/feedback`` stamped ``stamp_s`` is older than ``max_feedback_age_s`` at wall time
        ``now_s`` (not answered: it would command a state the drive has left), and a line to log when a run of
        skipped samples ends, or once if the stamps lie :data:`WALL_CLOCK_SPAN_S` off (never checked then)."""
        limit = self.max_feedback_age_s
        if limit <= 0.0 or self._stamps_off_clock:
            return False, None
        age_s = now_s - stamp_s
        if abs(age_s) > WALL_CLOCK_SPAN_S:
            self._stamps_off_clock = True
            return False, f"drive/feedback stamps lie {age_s:.0f} s off this clock: max_feedback_age_s not checked"
        if age_s > limit:
            self.stale_skipped += 1
            self.stale_oldest_s = max(self.stale_oldest_s, age_s)
            self._stale_run = (self._stale_run[0] + 1, max(self._stale_run[1], age_s))
            return True, None
        (run, oldest_s), self._stale_run = self._stale_run, (0, 0.0)
        if not run:
            return False, None
        return False, (
            f"answering again after {run} drive/feedback sample(s) older than max_feedback_age_s {limit:g} s went "
            f"unanswered (the oldest {oldest_s:.3f} s old: a backlog the drive has moved past)"
        )

    def check_feedback_timeout(self, now_s: float) -> str | None:
        """Lost feedback (FAULT): no sample for ``feedback_timeout_s`` after the first one, judged while the
        controller itself ran (:mod:`.liveness`); the cause once, when it latches (else ``None``)."""
        silence_s = self.feedback_watch.silence_s(now_s)
        if silence_s is None or self.core.state is State.FAULT:
            return None
        self.fault(
            f"feedback timeout: no drive/feedback for {silence_s:.2f} s after step {self.step} "
            f"(feedback_timeout_s {self.feedback_watch.timeout_s:g} s)"
        )
        return self.core.cause

    def check_feedback(self, publishers: Sequence[Endpoint]) -> str | None:
        """The publishers of ``drive/feedback``: a second drive latches FAULT at once, named in the cause once
        discovery knows the names; returns the cause to log then (``None`` otherwise)."""
        problem = self.authority.check(publishers)
        if problem is None or self._named:
            return None
        core = self.core
        if core.state is not State.FAULT:
            self.fault(f"feedback authority: {problem}")
        elif core.cause.startswith("feedback authority"):
            core.cause = f"feedback authority: {problem}"
        self._named = names_known(publishers)
        return core.cause if self._named else None

    # --- the speed join ---------------------------------------------------------------------------
    def on_speed(self, step: int, speed_m_s: float) -> list[Answer]:
        """A ``vehicle/speed`` sample; answers the feedback that waited for it."""
        self.ground_speed_m_s, self._speed_step = float(speed_m_s), int(step)
        pending = self._pending
        if pending is not None and pending[0] == step:
            self._pending = None
            return [self.answer(*pending)]
        return []

    def on_feedback(
        self,
        step: int,
        t_s: float,
        motor_speed_rad_s: float,
        torque_nm: float,
        speed_publisher: bool = True,
        tag: Any = None,
    ) -> list[Answer]:
        """A ``drive/feedback`` sample: answered now if its speed is here (or no speed publisher exists),
        else held until its speed comes or the next feedback does (then answered with the latest speed)."""
        out = []
        if self._pending is not None:
            out.append(self.answer(*self._pending))  # its speed never came: the latest one
            self._pending = None
        if self._speed_step == step or not speed_publisher or self._join_latest:
            out.append(self.answer(step, t_s, motor_speed_rad_s, torque_nm, tag))
        else:
            self._pending = (step, t_s, motor_speed_rad_s, torque_nm, tag)
        return out

    def answer(self, step: int, t_s: float, motor_speed_rad_s: float, torque_nm: float, tag: Any = None) -> Answer:
        """One control period of the core for feedback ``step`` at simulation time ``t_s``."""
        self.step = step
        ground = self.ground_speed_m_s
        if math.isfinite(motor_speed_rad_s) and (ground is None or math.isfinite(ground)):
            v = ground if ground is not None else motor_speed_rad_s * self.wheel_radius_m / self.gear_ratio
            ref = self.slip_ref.motor_speed_reference(t_s, v, self.wheel_radius_m, self.gear_ratio)
        else:  # the core moves to FAULT and names the value
            ref = ground if ground is not None and not math.isfinite(ground) else float("nan")
        core = self.core
        torque = core.step(int(step), ref, float(motor_speed_rad_s), float(torque_nm))
        self.saturated_steps += int(core.saturated)
        self.answered += 1
        changed = core.state is not self._state_seen
        self._state_seen = core.state
        return Answer(step, torque, bool(core.saturated) and core.state is not State.FAULT, changed, tag)

    def on_info(
        self, gear_ratio: float, wheel_radius_m: float, drivetrain: str = "", control_period_s: float = 0.0
    ) -> str | None:
        """``drive/info``, at the start or republished mid-run.

        Parameters
        ----------
        gear_ratio, wheel_radius_m
            The drive's gear ratio and wheel radius (taken when both are positive): a change (wear, a wheel
            reprofiled) is taken and said.
        drivetrain, control_period_s
            The drive-train series (``SERIES+VARIANT`` for a variant of it, as ``branched+absorber``) and the
            drive's control period (``""`` / 0: not stated). Another series than
            the controller's design stage (parameter ``drivetrain``) or another period than its ``dt_s`` latches
            FAULT naming both values: the modal state design and the discrete filters hold for those only.

        Returns
        -------
        str or None
            The line to log: the FAULT's cause, or the change taken; ``None`` if nothing changed.
        """
        mine, period = str(self.values["drivetrain"]), float(self.values["dt_s"])
        cause = None
        if drivetrain and drivetrain.split("+", 1)[0] != mine:  # SERIES+VARIANT: e.g. a mechanical absorber added
            cause = f"drive/info: drivetrain {drivetrain!r}, but the controller is designed for {mine!r} (drivetrain)"
        elif control_period_s > 0 and not math.isclose(control_period_s, period, rel_tol=1e-9):
            cause = f"drive/info: control_period_s {control_period_s:g} s, but the controller's dt_s is {period:g} s"
        self.info_problem = cause
        if cause is not None:
            if self.core.state is not State.FAULT:
                self.fault(cause)
            return cause
        if not (gear_ratio > 0 and wheel_radius_m > 0):
            return None
        before = (self.gear_ratio, self.wheel_radius_m)
        changed = self.info_received and before != (gear_ratio, wheel_radius_m)
        self.gear_ratio, self.wheel_radius_m = float(gear_ratio), float(wheel_radius_m)
        self.info_received = True
        if not changed:
            return None
        return (
            f"drive/info changed at step {self.step}: wheel radius {before[1]:.4f} -> {wheel_radius_m:.4f} m, "
            f"gear ratio {before[0]:g} -> {gear_ratio:g} (the slip reference uses them from now on)"
        )

    def fault(self, cause: str) -> None:
        """Latch FAULT with ``cause`` (a second drive, an exception at the node's boundary)."""
        self.core.fault(self.step, cause)
        self._state_seen = self.core.state

    def reset_fault(self, now_s: float, publishers: Sequence[Endpoint]) -> str:
        """Clear a FAULT whose cause has cleared (the ``controller/reset_fault`` service): back to GO.

        Refused (:class:`FaultResetError`, the reason named, the FAULT kept) unless the controller is in FAULT,
        ``drive/feedback`` is flowing again (a sample within ``feedback_timeout_s`` of monotonic ``now_s``),
        exactly one drive publishes it (``publishers``: it becomes the authorised one; a drive restarted in the
        meantime is a new publisher, taken only by this explicit reset) and the last ``drive/info`` matched the
        design stage and ``dt_s``. A new core takes over, as :meth:`reconfigure`'s does, from the torque being
        commanded now (the FAULT ramp's, 0 N*m once it ended): the PI's integrator preset to it, a fresh
        observer and front end (the old ones stopped at the fault), an active scheme started again by its
        sliding factor; the state machine's history is kept, with the FAULT -> GO transition added. The
        command publisher is the node's own and stays the same, so the drive sees one publisher throughout.

        Returns the transition's cause, for the log.
        """
        old = self.core
        if old.state is not State.FAULT:
            raise FaultResetError(f"reset_fault refused: the controller is not in FAULT (state {old.state.name})")
        if not self.feedback_watch.flowing(now_s):
            last = self.feedback_watch.last_s
            since = "never" if last is None else f"{now_s - last:.2f} s ago"
            raise FaultResetError(
                f"reset_fault refused: drive/feedback is not flowing (last sample {since}); FAULT kept: {old.cause}"
            )
        authority = CommandAuthority(self.authority.topic)
        problem = authority.check(publishers) if publishers else f"{authority.topic} has no publisher"
        if problem is not None:
            raise FaultResetError(f"reset_fault refused: {problem}; FAULT kept: {old.cause}")
        if self.info_problem is not None:
            raise FaultResetError(f"reset_fault refused: {self.info_problem}; FAULT kept: {old.cause}")
        built = dict(self.values)
        if _scheme(built["scheme"]).sliding_factor:  # the PI first, then kappa slides the active scheme in
            built["kappa_start_s"] = self.step * float(built["dt_s"]) + 0.05
            built["kappa_ramp_s"] = max(float(built["kappa_ramp_s"]), 0.2)
        self.slip_ref, self.scheme, core = configure(built)
        if self.wear is not None:
            core.adapt_to_wear(self.wear)
        cause = f"fault reset at step {self.step}, from {old._last:.0f} N*m (was: {old.cause})"
        core.resume_after_fault(old, self.step, cause)
        self.core, self.authority, self._named = core, authority, False
        self._pending = None
        self._state_seen = core.state
        self.fault_resets.append({"step": self.step, "cleared": old.cause, "from_nm": old._last})
        return cause

    # --- design time at run time --------------------------------------------------------------------
    def on_wear(self, revision: int, wheel_radius_ratio: float, rubber_stiffness_ratio: float) -> str:
        """A wear estimate (``estimator/reduced_model``): the core re-adapts (bumplessly) or says why not.

        The model is the controller's own reduction of the drive-train series at ``r_w'``, ``c_r'``
        (:func:`traction_controller.controller_design.design_model_at_wear`). Raises :class:`ParameterError` if refused.
        """
        entry: dict[str, Any] = {
            "revision": int(revision),
            "r_w_ratio": wheel_radius_ratio,
            "c_r_ratio": rubber_stiffness_ratio,
        }
        try:
            wear = wear_parameters(str(self.values["drivetrain"]), wheel_radius_ratio, rubber_stiffness_ratio)
        except ParameterError as exc:
            self.wear_log.append({**entry, "adopted": False, "note": str(exc)})
            raise
        self.wear = wear
        note = self.core.adapt_to_wear(wear)
        adopted = (wear.wheel_radius_ratio, wear.rubber_stiffness_ratio)
        if abs(adopted[0] - wheel_radius_ratio) > 1e-3 or abs(adopted[1] - rubber_stiffness_ratio) > 1e-2:
            note = (
                f"estimate r_w' {wheel_radius_ratio:.4f}, c_r' {rubber_stiffness_ratio:.3f} taken as "
                f"r_w' {adopted[0]:.3f}, c_r' {adopted[1]:.2f} (within the estimator's error of the valid range); "
                + note
            )
        self.wear_log.append(
            {**entry, "adopted": True, "r_w_adopted": adopted[0], "c_r_adopted": adopted[1], "note": note}
        )
        self.model_revisions.append(int(revision))
        return note

    def reconfigure(self, changes: dict[str, Any]) -> str:
        """Scheme and gains at run time: a new core that continues from the last torque (bumpless).

        The new PI's integrator is set so that it outputs the last command at zero error, the modal state
        controller tracks it (joint windup prevention), the state machine keeps its state and history.
        Returns the change's description; raises :class:`ParameterError` (the running core untouched).
        """
        fixed = sorted(set(changes) - RUNTIME_PARAMETERS)
        if fixed:
            raise ParameterError(f"{', '.join(fixed)} cannot change at run time (restart the node)")
        merged = {**self.values, **changes}
        built = dict(merged)
        if _scheme(merged["scheme"]).sliding_factor:
            # started by the sliding factor (Fig. 6.7): the PI drives on for 50 ms while the active
            # controller tracks it (joint windup prevention), then kappa ramps it in
            built["kappa_start_s"] = self.step * float(merged["dt_s"]) + 0.05
            built["kappa_ramp_s"] = max(float(merged["kappa_ramp_s"]), 0.2)
        slip_ref, scheme, core = configure(built)
        # a new core starts from the design stage: back to the last wear estimate first, then continue
        adapted = f"; {core.adapt_to_wear(self.wear)}" if self.wear is not None else ""
        core.take_over_from(self.core)
        self.values, self.slip_ref, self.scheme, self.core = merged, slip_ref, scheme, core
        text = ", ".join(f"{k} = {v!r}" for k, v in sorted(changes.items())) + adapted
        self.reconfigurations.append(text)
        return text

    # --- what the node publishes ---------------------------------------------------------------------
    @property
    def status_code(self) -> int:
        """``controller/status`` ``scheme``: the running scheme's ``ControllerStatus.SCHEME_*`` (the registry's)."""
        code = schemes.REGISTRY[self.scheme].status_code
        assert code is not None  # configure runs runtime schemes only
        return code

    def status(self) -> StatusReport:
        """The state machine's state, the scheme, the sliding factor and the front end's findings."""
        core = self.core
        return StatusReport(
            step=self.step,
            state=int(core.state),
            scheme=self.status_code,
            transition_cause=core.cause,
            sliding_factor=core.kappa,
            passive_torque_reduction_nm=core.reduction_nm,
            adhesion_gradient_estimate_s_m=core.front.gradient_s_m,
            closed_loop_damping_1_s=core.front.sigma_cl_1_s,
            recommendation=int(core.front.recommendation),
            vibration_envelope_nm=core.front.envelope_nm,
            tolerance_band_nm=float(self.values["max_amplitude_nm"]),
        )

    def findings(self) -> list[Finding]:
        """Health: ERROR in FAULT (the cause); WARN while answering without ``drive/info`` (the parameters' gear
        ratio and wheel radius) or without ``vehicle/speed`` (the ground speed estimated from the motor speed:
        the slip is not seen): never a silent default. Values: the commands published (what a supervisor drains
        against)."""
        core = self.core
        level, text = (Level.ERROR, core.cause) if core.state is State.FAULT else (Level.OK, core.cause)
        if level is Level.OK and self.answered:
            missing = []
            if not self.info_received:
                missing.append(
                    f"no drive/info: gear ratio {self.gear_ratio:g} and wheel radius {self.wheel_radius_m:g} m "
                    "from the parameters"
                )
            if self.ground_speed_m_s is None:
                missing.append("no vehicle/speed: the ground speed is estimated from the motor speed (slip unseen)")
            if missing:
                level, text = Level.WARN, "; ".join(missing)
        values: dict[str, object] = {
            "state": core.state.name,
            "published": self.answered,
            "saturated_steps": self.saturated_steps,
        }
        if self.wear_log:
            last = self.wear_log[-1]
            values["wear"] = (
                f"revision {last['revision']}: r_w' {last['r_w_adopted']:.3f}, c_r' {last['c_r_adopted']:.2f} adopted"
                if last["adopted"]
                else f"revision {last['revision']} refused: {last['note']}"
            )
            if not last["adopted"] and level is Level.OK:
                level, text = Level.WARN, f"wear estimate refused: {last['note']}"
        return [Finding("controller", level, text, values, self.scheme.value)]

    def summary(self) -> dict[str, Any]:
        """Steps answered, saturation and state transitions (printed at exit)."""
        core = self.core
        return {
            "steps": self.answered,
            "scheme": self.scheme.value,
            "saturated_steps": self.saturated_steps,
            "state": core.state.name,
            "transitions": [t.as_dict() for t in core.transitions],
            "passive_torque_reduction_nms": core.torque_lost_nms,
            "reduced_model_revisions": self.model_revisions,
            "wear": self.wear_log,
            "reconfigurations": self.reconfigurations,
            "fault_resets": self.fault_resets,
            "stale_feedback_skipped": self.stale_skipped,
            "stale_feedback_oldest_s": self.stale_oldest_s,
        }
