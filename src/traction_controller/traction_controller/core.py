"""The controller node's core (no ROS): a scheme, the readhesion front end and the looping state machine.

Schemes (:class:`Scheme`): ``STANDARD`` (PI, Eq. 2.1), ``PASSIVE`` (PI with
passive readhesion), ``MODAL_STATE`` (modal state control coupled with
passive readhesion beyond its limit, Fig. 6.9), ``VIRTUAL_ABSORBER`` (the
standard PI plus the absorber on the observer's indirect-driven wheel, Sec.
6.4.2) and ``VIRTUAL_FILTERS`` (Sec. 6.5: green resonant filter in GO, the
virtual absorber as the yellow pair otherwise, the passive T_r reduction as red
in STOP). Every scheme runs the advanced front end (Fig. 6.1) on a virtual
``T67`` - the modal state controller's or the absorber's own observer, or for
the PI schemes an extended observer of the estimator core on the same reduced
model.

Looping state machine (Fig. 6.17) driven by the front end (Tab. 6.1):

* ``GO`` -> ``PROCEED_WITH_CAUTION`` when the recommendation is ATTENTION
  (gradient below ``attention_gradient_s_m`` within the tolerance band) or
  T_p EVALUATION (a decaying vibration beyond it);
* -> ``STOP`` on T_r REDUCTION (vibration beyond the tolerance band and still
  growing): schemes with passive readhesion take torque off ``T*`` at
  ``reduction_rate_nm_per_s`` while in STOP and give it back at
  ``release_rate_nm_per_s`` afterwards;
* back towards ``GO`` after the recommendation has been calmer for ``hold_s``;
* ``FAULT`` on a non-finite input (latched): the command ramps to zero at
  ``fault_ramp_nm_per_s``.

The driver's traction lever (:class:`~traction_controller.speed.TractionDemand`) scales every scheme's
reference limit: ``|T*| <= f(t) T_max``.

Every transition is recorded with its step and cause.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

from traction_contract.errors import ParameterError
from traction_controller.modal_state import ModalStateController, ModalStateDesign
from traction_controller.observer_absorber import (
    ObserverAbsorberController,
    ObserverAbsorberTuning,
)
from traction_controller.passive import (
    FrontEndOutput,
    FrontEndParameters,
    GradientMapping,
    ReadhesionFrontEnd,
    Recommendation,
)
from traction_controller.schemes import REGISTRY, Scheme
from traction_controller.speed import PIParameters, PISpeedController, TractionDemand
from traction_controller.virtual_filters import VirtualFilterController, VirtualFilterTuning
from traction_estimator.observers import FullOrderObserver
from traction_estimator.reduced_model import ThreeInertiaModel
from traction_plant.drivetrain import DriveTrainParameters
from traction_runtime.validation import require_fields_positive


class State(enum.IntEnum):
    """Looping state machine (Fig. 6.17); values equal ``ControllerStatus.STATE_*``."""

    GO = 0
    PROCEED_WITH_CAUTION = 1
    STOP = 2
    FAULT = 3


@dataclass(frozen=True)
class CoreParameters:
    """Settings of :class:`TractionControllerCore` besides the scheme's own design."""

    scheme: Scheme = Scheme.STANDARD
    pi: PIParameters = field(default_factory=PIParameters)
    reduction_rate_nm_per_s: float = 40_000.0
    release_rate_nm_per_s: float = 5_000.0
    hold_s: float = 0.2
    fault_ramp_nm_per_s: float = 20_000.0
    max_amplitude_nm: float = 30_000.0
    attention_gradient_s_m: float = -0.02
    kappa_start_s: float = 0.0
    kappa_ramp_s: float = 0.0
    passive_coupling: bool = True
    traction_demand: TractionDemand = field(default_factory=TractionDemand)

    def __post_init__(self) -> None:
        if not isinstance(self.traction_demand, TractionDemand):
            raise ParameterError(
                f"CoreParameters.traction_demand must be a TractionDemand, got {self.traction_demand!r}"
            )
        if not isinstance(self.scheme, Scheme):
            raise ParameterError(f"CoreParameters.scheme must be a Scheme, got {self.scheme!r}")
        if not REGISTRY[self.scheme].runtime:
            raise ParameterError(f"CoreParameters.scheme {self.scheme.value!r} is {REGISTRY[self.scheme].note}")
        require_fields_positive(
            self,
            "reduction_rate_nm_per_s",
            "release_rate_nm_per_s",
            "hold_s",
            "fault_ramp_nm_per_s",
            "max_amplitude_nm",
        )
        require_fields_positive(self, "kappa_start_s", "kappa_ramp_s", allow_zero=True)
        if not (math.isfinite(self.attention_gradient_s_m) and -0.2 < self.attention_gradient_s_m <= 0.0):
            raise ParameterError(
                f"CoreParameters.attention_gradient_s_m must be in (-0.2, 0], got {self.attention_gradient_s_m!r}"
            )


@dataclass(frozen=True)
class Transition:
    """One state change."""

    step: int
    source: State
    target: State
    cause: str

    def as_dict(self) -> dict[str, object]:
        """For summaries and JSON."""
        return {"step": self.step, "from": self.source.name, "to": self.target.name, "cause": self.cause}


class TractionControllerCore:
    """One axle's controller: scheme + front end + state machine (module docstring)."""

    def __init__(
        self,
        params: CoreParameters,
        model: ThreeInertiaModel,
        mapping: GradientMapping,
        modal_design: ModalStateDesign | None = None,
        absorber_tuning: ObserverAbsorberTuning | None = None,
        filter_tuning: VirtualFilterTuning | None = None,
    ) -> None:
        self.params = p = params
        #: passive readhesion reduces T* in STOP (Fig. 6.1): the passive scheme, and the active ones coupled to it
        entry = REGISTRY[p.scheme]
        self._passive = entry.passive_readhesion and (p.scheme is Scheme.PASSIVE or p.passive_coupling)
        self.model = model
        dt = p.pi.dt_s
        self.pi = PISpeedController(p.pi)
        self.modal: ModalStateController | None = None
        self.absorber: ObserverAbsorberController | None = None
        if p.scheme is Scheme.VIRTUAL_ABSORBER:  # the standard PI plus the absorber on the observer (Fig. 6.15)
            if absorber_tuning is None:
                raise ParameterError("scheme virtual_absorber needs an ObserverAbsorberTuning")
            self.absorber = ObserverAbsorberController(absorber_tuning, model, p.pi)
            self.pi = self.absorber.pi
        self.filters: VirtualFilterController | None = None
        if p.scheme is Scheme.VIRTUAL_FILTERS:  # green / yellow on the standard PI, red = passive (Sec. 6.5)
            if filter_tuning is None:
                raise ParameterError("scheme virtual_filters needs a VirtualFilterTuning")
            # yellow = the virtual absorber on the observer when its tuning is given (controller_design gives it)
            if absorber_tuning is not None:
                self.absorber = ObserverAbsorberController(absorber_tuning, model, p.pi)
            self.filters = VirtualFilterController(filter_tuning, p.pi, self.absorber)
            self.pi = self.filters.pi
        if p.scheme is Scheme.MODAL_STATE:
            if modal_design is None:
                raise ParameterError("scheme modal_state needs a ModalStateDesign")
            self.modal = ModalStateController(modal_design, p.pi.torque_limit_nm)
            self.observer = self.modal.observer
        elif self.absorber is not None:
            self.observer = self.absorber.observer
        else:
            self.observer = FullOrderObserver(model, dt)
        self.front_end = ReadhesionFrontEnd(
            FrontEndParameters(mapping.mode_frequency_hz, max_amplitude_nm=p.max_amplitude_nm, dt_s=dt), mapping
        )
        self.state = State.GO
        self.cause = f"start: {p.scheme.value}"
        self.transitions: list[Transition] = []
        self.reduction_nm = 0.0
        self.torque_lost_nms = 0.0
        self._calm_steps = 0
        self._quiet_steps = 0
        self._hold = max(1, round(p.hold_s / dt))
        self._last = 0.0
        self.last_controller_nm = 0.0
        self.last_error_rad_s = 0.0
        self.saturated = False
        self.front: FrontEndOutput = self.front_end.out
        #: the sliding factor (Fig. 6.7): 1 for a scheme that slides in from the start, 0 before kappa_start_s
        self.kappa = 1.0 if entry.sliding_factor and params.kappa_start_s == 0 else 0.0

    def _kappa(self, t_s: float) -> float:
        """Sliding factor at ``t_s`` (Fig. 6.7, Tab. 6.4): 0 before ``kappa_start_s``, then a ramp (or a step) to 1."""
        p = self.params
        if t_s < p.kappa_start_s:
            return 0.0
        return 1.0 if p.kappa_ramp_s == 0 else min(1.0, (t_s - p.kappa_start_s) / p.kappa_ramp_s)

    def take_over_from(self, old: TractionControllerCore) -> None:
        """Continue where ``old`` stopped (run-time scheme or gain change), bumplessly.

        The PI's integrator is preset so that it repeats the last command at the
        last speed error; the observer continues from the old estimate; the state
        machine keeps its state, history and the passive reduction. An active
        scheme starts by kappa (set ``kappa_start_s`` ahead when building it).
        """
        self.pi.reset(old.last_controller_nm - self.pi.params.kp_nms_per_rad * old.last_error_rad_s)
        if old.observer.initialised:
            self.observer.load_state(old.observer.state, old.observer.held_torque_nm)
        self.state, self.cause, self.transitions = old.state, old.cause, old.transitions
        self.torque_lost_nms, self.reduction_nm, self._last = old.torque_lost_nms, old.reduction_nm, old._last
        self.last_controller_nm, self.last_error_rad_s = old.last_controller_nm, old.last_error_rad_s  # chains too

    def resume_after_fault(self, old: TractionControllerCore, step: int, cause: str) -> None:
        """Take over from ``old``, in FAULT, at ``step``: back to GO from the torque ``old`` commands now.

        The PI's integrator is preset so that it outputs that torque at zero error (no step in the
        command); the observer and the front end start afresh (``old``'s stopped at the fault); the history of
        transitions and the torque lost to passive readhesion are kept, with FAULT -> GO added.
        """
        if old.state is not State.FAULT:
            raise ParameterError(f"resume_after_fault: the old core is in {old.state.name}, not FAULT")
        self.pi.reset(old._last)  # an active scheme: kappa 0 first, the active controller tracks the PI
        self._last = self.last_controller_nm = old._last
        self.state, self.cause, self.transitions = State.FAULT, old.cause, list(old.transitions)
        self.torque_lost_nms = old.torque_lost_nms
        self._go(State.GO, cause, step)

    def adapt(self, model: ThreeInertiaModel) -> str:
        """A new reduced model (``estimator/reduced_model``): the virtual absorber re-tunes bumplessly.

        The virtual absorber's J_a, c_a, d_a, its observer and modal gain follow
        the model (Sec. 6.4.2); the other schemes keep their design stage (the modal state
        design and the front-end mapping are made against the full plant). Returns
        what was done, for the log.
        """
        self.model = model
        if self.absorber is not None:
            self.absorber.retune(model)
            self.observer = self.absorber.observer
            w_a = self.absorber.absorber.frequency_rad_s
            w3 = model.natural_frequencies_rad_s()[1]
            return f"virtual absorber re-tuned to omega_a {w_a:.1f} rad/s (omega3 {w3:.1f} rad/s)"
        return f"{self.params.scheme.value}: design stage kept"

    def adapt_to_wear(self, wear: DriveTrainParameters) -> str:
        """:meth:`adapt` to this controller's own reduction of the series at an estimated wear state.

        ``wear`` from :func:`wear_parameters`; see :func:`design_model_at_wear` for why not the estimator's
        five parameters. Only a scheme that re-tunes pays the reduction (about 1 s for a new state).
        """
        if self.absorber is None:
            return f"{self.params.scheme.value}: design stage kept"
        from traction_controller.tuning import design_model_for

        return self.adapt(design_model_for(wear))

    def _go(self, state: State, cause: str, step: int) -> None:
        if state is not self.state:
            self.transitions.append(Transition(step, self.state, state, cause))
            self.state, self.cause = state, cause

    def fault(self, step: int, cause: str) -> None:
        """Latch FAULT with ``cause`` (e.g. a second drive on ``drive/feedback``): the command ramps to zero."""
        self._go(State.FAULT, cause, step)

    def step(
        self, step: int, omega1_ref_rad_s: float, motor_speed_rad_s: float, electromagnetic_torque_nm: float
    ) -> float:
        """One control period; returns the motor-side ``T*``."""
        p = self.params
        dt = p.pi.dt_s
        if self.state is State.FAULT:
            self._last = math.copysign(max(0.0, abs(self._last) - p.fault_ramp_nm_per_s * dt), self._last)
            return self._last
        bad = [
            (k, v)
            for k, v in (
                ("omega1_ref_rad_s", omega1_ref_rad_s),
                ("motor_speed_rad_s", motor_speed_rad_s),
                ("electromagnetic_torque_nm", electromagnetic_torque_nm),
            )
            if not math.isfinite(v)
        ]
        if bad:
            self._go(
                State.FAULT, f"non-finite input at step {step}: " + ", ".join(f"{k} = {v!r}" for k, v in bad), step
            )
            return self.step(step, 0.0, 0.0, 0.0)
        if not p.traction_demand.full:  # the driver's lever scales the limit (TractionDemand)
            self.pi.limit_nm = limit = p.pi.torque_limit_nm * p.traction_demand.fraction(step * dt)
            if self.modal is not None:
                self.modal.limit = limit
        self.last_error_rad_s = omega1_ref_rad_s - motor_speed_rad_s
        if self.modal is not None:
            kappa = self._kappa(step * dt)
            t_ms = self.modal.step(omega1_ref_rad_s, motor_speed_rad_s, electromagnetic_torque_nm)
            if kappa < 1.0:  # the standard controller runs; the active one tracks it (joint windup prevention)
                t_pi = self.pi.step(omega1_ref_rad_s - motor_speed_rad_s)
                if kappa == 0.0:
                    self.modal.track(t_pi)
                    t_ms = t_pi
                torque = (1.0 - kappa) * t_pi + kappa * t_ms
                self.saturated = self.pi.saturated
            else:
                torque = t_ms
                self.saturated = self.modal.saturated
            self.kappa = kappa
        elif self.filters is not None:
            torque = self.filters.step(omega1_ref_rad_s, motor_speed_rad_s, electromagnetic_torque_nm)
            if self.absorber is None:  # else the absorber's observer (the front end's too) was updated in step
                self.observer.update(motor_speed_rad_s, electromagnetic_torque_nm)
            self.saturated = self.pi.saturated
        elif self.absorber is not None:
            kappa = self._kappa(step * dt)
            self.absorber.kappa = self.kappa = kappa  # Tab. 6.4: 0 off, 1 full performance
            torque = self.absorber.step(omega1_ref_rad_s, motor_speed_rad_s, electromagnetic_torque_nm)  # + observer
            self.saturated = self.pi.saturated
        else:
            torque = self.pi.step(omega1_ref_rad_s - motor_speed_rad_s)
            self.observer.update(motor_speed_rad_s, electromagnetic_torque_nm)
            self.saturated = self.pi.saturated
        front = self.front_end.step(float(self.observer.state[3]))
        self.front = front
        rec = front.recommendation
        if rec is Recommendation.ATTENTION and front.gradient_s_m > p.attention_gradient_s_m:
            rec = Recommendation.NO_ACTION  # the noise floor's slope is no warning
        if rec is Recommendation.TR_REDUCTION:
            self._calm_steps = self._quiet_steps = 0
            applied = (
                "T_r reduction" if self._passive else "T_r reduction recommended, not applied (no passive readhesion)"
            )
            self._go(
                State.STOP, f"T_p* {front.tp_nm:.0f} N*m and dmu/dDv {front.gradient_s_m:+.3f} s/m: {applied}", step
            )
        else:
            self._quiet_steps += 1  # steps without T_r reduction
            self._calm_steps = self._calm_steps + 1 if rec is Recommendation.NO_ACTION else 0
            if self.state is State.STOP and self._quiet_steps >= self._hold:
                self._calm_steps = 0
                self._go(State.PROCEED_WITH_CAUTION, f"no T_r reduction for {p.hold_s:.2f} s", step)
            elif self.state is State.GO and rec is not Recommendation.NO_ACTION:
                self._go(State.PROCEED_WITH_CAUTION, f"{rec.name.lower()}: dmu/dDv {front.gradient_s_m:+.3f} s/m", step)
            elif self.state is State.PROCEED_WITH_CAUTION and self._calm_steps >= self._hold:
                self._go(State.GO, f"no action for {p.hold_s:.2f} s", step)
        self.last_controller_nm = torque  # before the passive reduction
        if self.filters is not None:  # Fig. 6.17: GO green, PROCEED WITH CAUTION yellow, STOP red (+ yellow)
            go = self.state is State.GO
            self.filters.apply(green=1.0 if go else 0.0, yellow=0.0 if go else 1.0)
        if self._passive:
            if self.state is State.STOP:
                self.reduction_nm += p.reduction_rate_nm_per_s * dt
            else:
                self.reduction_nm = max(0.0, self.reduction_nm - p.release_rate_nm_per_s * dt)
            self.reduction_nm = min(self.reduction_nm, abs(torque))
            reduced = torque - math.copysign(self.reduction_nm, torque)
            self.torque_lost_nms += abs(torque - reduced) * dt
            torque = reduced
        self._last = torque
        return torque
