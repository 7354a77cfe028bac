"""The estimator node's numerical core (no ROS): virtual sensors, input checks, identification.

:class:`VirtualSensorCore` owns the full-order observer (Eq. 5.6-5.15) on the
current reduced model, checks every feedback sample before it touches the
observer state, keeps the recent motor speed for natural identification
(Sec. 4.5) and swaps in a new model after a successful identification
(Fig. 4.16) without a bump: the observer state is physical (speeds, shaft
torques, adhesion torque), so it carries over to the new matrices.

Input rules
-----------
* a non-finite speed or torque is **rejected**: the observer predicts one
  step without correction (the last torque held), the sample is counted and
  the status says ``INPUT_REJECTED``; the step counts as seen, so the next
  sample continues without a reset;
* a step that is not larger than the last accepted one is **out of order**:
  rejected and counted the same way;
* a step gap (``step > last + 1``) means samples were lost: the observer is
  **reset** to the measured speed, counted, and reports ``CONVERGING`` for five
  time constants of its slowest pole.
"""

from __future__ import annotations

import enum
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from traction_contract.errors import IdentificationError, ParameterError
from traction_estimator.estimation import DesignStage, ParameterEstimate
from traction_estimator.identification import IdentificationResult, IdentificationSettings, natural_identification
from traction_estimator.identification_calibration import IdentificationCalibration
from traction_estimator.observers import FullOrderObserver, ObserverPoles, VirtualSensorReading
from traction_estimator.reduced_model import ReductionMethod, ThreeInertiaModel
from traction_runtime.validation import require_int_in

FloatArray = NDArray[np.float64]


class EstimateStatus(enum.IntEnum):
    """Status of one estimate; values equal ``VirtualSensors.STATUS_*``."""

    OK = 0
    CONVERGING = 1
    INPUT_REJECTED = 2


@dataclass
class InputCounters:
    """Bad feedback seen so far."""

    accepted: int = 0
    non_finite: int = 0
    out_of_order: int = 0
    step_gaps: int = 0
    resets: int = 0

    def as_dict(self) -> dict[str, int]:
        """Plain counters (diagnostics, summary)."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class ModelRecord:
    """One reduced model with where it came from."""

    model: ThreeInertiaModel
    omega2_rad_s: float
    omega3_rad_s: float
    estimate: ParameterEstimate
    revision: int
    identification: IdentificationResult | None = None


@dataclass
class IdentificationLog:
    """Outcome of the identification attempts."""

    attempts: int = 0
    successes: int = 0
    last_error: str = ""
    history: list[dict[str, float | int | str]] = field(default_factory=list)


class VirtualSensorCore:
    """Virtual sensors and identification of one drive (the estimator node without ROS).

    Parameters
    ----------
    stage
        Design stage of the drive-train series (Fig. 4.16).
    dt_s
        Control period, s.
    poles
        Observer design poles.
    window_s
        Motor-speed history kept for natural identification, s.
    initial_frequencies_rad_s
        ``(omega2, omega3)`` of the start-up model; default the design stage's
        new-condition values.
    events
        Vibration events one identification averages: the full windows of the
        last ``events - 1`` successful identifications are kept, and their
        spectra are averaged with the current window's (a
        window shorter than full is identified alone).
    calibration
        The identification run's bias (:mod:`~traction_estimator.identification_calibration`),
        removed from the identified frequencies before the estimate and the
        model; ``None`` takes them as identified (the seed's "to a sufficient extent").
    """

    def __init__(
        self,
        stage: DesignStage,
        dt_s: float = 1e-3,
        poles: ObserverPoles | None = None,
        window_s: float = 8.0,
        initial_frequencies_rad_s: tuple[float, float] | None = None,
        events: int = 1,
        calibration: IdentificationCalibration | None = None,
    ) -> None:
        if not (math.isfinite(window_s) and 0.1 <= window_s <= 120.0):
            raise ParameterError(f"identification window_s must be in [0.1, 120] s, got {window_s!r}")
        require_int_in("identification events", events, 1, 64)
        if calibration is not None:
            calibration.require_stage(stage)
        self.calibration = calibration
        self._events: deque[FloatArray] = deque(maxlen=events - 1)
        self.stage = stage
        self.dt_s = float(dt_s)
        self.poles = ObserverPoles() if poles is None else poles
        w2, w3 = initial_frequencies_rad_s or (stage.omega2_new_rad_s, stage.omega3_new_rad_s)
        est = stage.estimate(w2, w3)
        self.record = ModelRecord(est.model, w2, w3, est, revision=1)
        self.observer = FullOrderObserver(stage.observer_model(w2, w3), self.dt_s, self.poles)
        self.counters = InputCounters()
        self.log = IdentificationLog()
        self._n = max(64, round(window_s / self.dt_s))
        self._speed = np.zeros(self._n)
        self._t67 = np.zeros(self._n)
        self._filled = 0
        self._head = 0
        self._last_step = -1
        slowest = float(np.min(np.abs(np.real(self.observer.continuous_poles))))
        self._settle_steps = max(1, math.ceil(5.0 / slowest / self.dt_s))
        self._converging = 0
        self.reading: VirtualSensorReading = self.observer.reading()
        self.status = EstimateStatus.CONVERGING

    @property
    def model(self) -> ThreeInertiaModel:
        """The current reduced model (physical ``J_t``; the observer runs on its virtual-sensor scaling)."""
        return self.record.model

    # --- real time ------------------------------------------------------------------------------
    def step(self, step: int, motor_speed_rad_s: float, electromagnetic_torque_nm: float) -> EstimateStatus:
        """Check one feedback sample and advance the observer; the result is in :attr:`reading`."""
        if step <= self._last_step:
            self.counters.out_of_order += 1
            self.status = EstimateStatus.INPUT_REJECTED
            return self.status
        if not (math.isfinite(motor_speed_rad_s) and math.isfinite(electromagnetic_torque_nm)):
            self.counters.non_finite += 1
            self.status = EstimateStatus.INPUT_REJECTED
            if self._last_step >= 0 and step == self._last_step + 1 and self.observer.initialised:
                self.observer.predict()
                self.reading = self.observer.reading()
            self._last_step = step
            return self.status
        if self._last_step >= 0 and step != self._last_step + 1:
            self.counters.step_gaps += 1
            self.reset(motor_speed_rad_s)
        elif self._last_step < 0 or not self.observer.initialised:
            self.reset(motor_speed_rad_s)
        self._last_step = step
        self.counters.accepted += 1
        obs = self.observer
        obs.update(motor_speed_rad_s, electromagnetic_torque_nm)
        self.reading = obs.reading()
        h = self._head
        self._speed[h] = motor_speed_rad_s
        self._t67[h] = self.reading.wheelset_shaft_torque_nm
        self._head = (h + 1) % self._n
        if self._filled < self._n:
            self._filled += 1
        if self._converging > 0:
            self._converging -= 1
            self.status = EstimateStatus.CONVERGING
        else:
            self.status = EstimateStatus.OK
        return self.status

    def reset(self, motor_speed_rad_s: float) -> None:
        """Restart the observer at the measured speed (counted)."""
        self.observer.reset(motor_speed_rad_s)
        self.counters.resets += 1
        self._converging = self._settle_steps
        self._filled = 0

    def speed_history(self) -> FloatArray:
        """The buffered motor speed, oldest first (at most ``window_s``)."""
        if self._filled < self._n:
            return self._speed[(self._head - self._filled) % self._n :][: self._filled].copy()
        return np.roll(self._speed, -self._head)

    def vibration_level_nm(self) -> float:
        """Standard deviation of ``T~67`` over the buffered window (vibration indicator)."""
        if self._filled < 2:
            return 0.0
        return float(np.std(np.roll(self._t67, -self._head)[-self._filled :]))

    # --- intervals (Fig. 4.16) ------------------------------------------------------------------
    def identify(self, settings: IdentificationSettings | None = None) -> ModelRecord:
        """Natural identification on the buffer, parameter estimation, model swap.

        Raises
        ------
        IdentificationError
            With the reason; the old model stays in place.
        """
        self.log.attempts += 1
        try:
            history = self.speed_history()
            if history.size < self._n // 2:
                raise IdentificationError(
                    f"only {history.size * self.dt_s:.2f} s of continuous feedback buffered; "
                    f"need {self._n // 2 * self.dt_s:.2f} s"
                )
            full = history.size == self._n
            records = [*self._events, history] if full and self._events else [history]
            ident = natural_identification(records, self.dt_s, settings)
            w2, w3 = ident.omega2_rad_s, ident.omega3_rad_s
            if self.calibration is not None:
                w2, w3 = self.calibration.correct(w2, w3, self.stage)
            est = self.stage.estimate(w2, w3)
        except (IdentificationError, ParameterError) as exc:
            self.log.last_error = str(exc)
            self.log.history.append({"result": "failed", "reason": str(exc)})
            raise IdentificationError(str(exc)) from exc
        model = ThreeInertiaModel(
            est.model.j1_kgm2,
            est.model.c1_nm_per_rad,
            est.model.j2_kgm2,
            est.model.c2_nm_per_rad,
            est.model.j3_kgm2,
            est.model.gear_ratio,
            ReductionMethod.NATURAL_IDENTIFICATION,
        )
        self.swap_model(self.stage.observer_model(w2, w3))
        self.record = ModelRecord(model, w2, w3, est, self.record.revision + 1, identification=ident)
        if full and self._events.maxlen:
            self._events.append(history)
        self.log.successes += 1
        self.log.last_error = ""
        corrected = {"omega2_corrected_rad_s": w2, "omega3_corrected_rad_s": w3} if self.calibration else {}
        self.log.history.append({"result": "ok", **ident.as_dict(), **corrected, **est.as_dict()})
        return self.record

    def swap_model(self, model: ThreeInertiaModel) -> None:
        """New observer matrices for ``model``, same physical state (bumpless)."""
        obs = FullOrderObserver(model, self.dt_s, self.poles)
        if self.observer.initialised:
            obs.load_state(self.observer.state, self.observer.held_torque_nm)
        self.observer = obs
