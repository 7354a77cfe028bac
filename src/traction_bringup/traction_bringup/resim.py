"""Re-simulating a bag through the current controller and estimator, open loop (``traction resim BAG``).

The recorded inputs of the controller, ``vehicle/speed``, ``drive/feedback``, ``drive/info`` and
``estimator/reduced_model``, are fed in the bag's order into a fresh
:class:`~traction_controller.session.ControllerSession` (the code the controller node runs). It is configured
from the parameters the run recorded (the bag's provenance, :mod:`traction_monitor.provenance`), with
``--set key=value`` overrides over them. Its answers are compared step by step with the recorded
``drive/torque_command``, and its state transitions (step, target state, cause) with the changes of state on
the recorded ``controller/status``.

The recorded ``drive/feedback`` also goes, in step order, into a fresh
:class:`~traction_estimator.session.EstimatorSession` configured from the estimator's recorded parameters (the
code the estimator node runs, with its automatic identifications where they fall due); its virtual sensors are
compared with the recorded ``estimator/virtual_sensors`` (``T~67``, the signal the controller's schemes and the
monitor use, and the status). An identification requested over the estimator's service during the run is not
in the bag: a difference that starts there says so.

The first ``drive/info`` is taken before the first feedback, as a lockstep plant publishes it at its
activation, before step 0. A wear estimate (``estimator/reduced_model``) is taken where the bag logged it,
which in a real-time run need not be where the controller received it: a difference that starts there says so.
A bag without provenance is resimulated with the controller's defaults, and the result names that assumption.

:mod:`traction_bringup.resim_nodes` (``--through-nodes``) gives the same comparison through the controller and
estimator nodes over DDS.

A vehicle's bag is resimulated one axle at a time (``namespace``): that axle's topics, its controller's and
estimator's recorded parameters.

``drivetrain`` (``--drivetrain``) names the drive-train the bag must come from: a bag whose provenance or
``drive/info`` names another is refused, naming both; a bag without provenance is resimulated with the
controller and estimator designed for it (else for the one its ``drive/info`` names), and says so. A
truncated bag is refused unless ``recover`` (``--recover``): then it is compared up to the last step whose
command it holds, and the result says where it was cut.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from traction_bringup.resim_parameters import ESTIMATOR_PREFIX, controller_values, estimator_values
from traction_bringup.tolerance import DEFAULT, Tolerances
from traction_contract import (
    CONTROLLER_STATUS,
    DRIVE_FEEDBACK,
    DRIVE_INFO,
    REDUCED_MODEL,
    TORQUE_COMMAND,
    VEHICLE_SPEED,
    VIRTUAL_SENSORS,
)
from traction_contract.errors import BagError, ParameterError

#: the default tolerance on ``T*`` and ``T~67``, N·m: the current code reproduces its own bags bit for bit
DEFAULT_TOLERANCE_NM = DEFAULT
#: the signals a resimulation compares (``--tolerance torque_command=...``, :mod:`traction_bringup.tolerance`)
SIGNAL_NAMES = ("drive/torque_command", "estimator/virtual_sensors")
#: what a resimulation reads of a bag: the controller's and estimator's inputs and their recorded outputs
TOPICS = (DRIVE_FEEDBACK, VEHICLE_SPEED, DRIVE_INFO, REDUCED_MODEL, TORQUE_COMMAND, CONTROLLER_STATUS, VIRTUAL_SENSORS)


@dataclass(frozen=True)
class SignalDiff:
    """The difference of one resimulated signal from the recording, over the steps both hold."""

    name: str
    steps_compared: int
    max_abs: float
    rms: float
    tolerance: float
    first_step_beyond: int | None
    #: steps recorded but not resimulated, and the other way round
    missing_steps: int = 0
    extra_steps: int = 0

    @property
    def within(self) -> bool:
        """No step beyond the tolerance and none missing on either side."""
        return self.first_step_beyond is None and not self.missing_steps and not self.extra_steps


@dataclass(frozen=True)
class ResimResult:
    """What ``traction resim`` prints (``as_dict``) and decides (``within``)."""

    bag: str
    parameters_from: str
    overrides: Mapping[str, Any]
    torque: SignalDiff
    transitions_recorded: list[dict[str, Any]]
    transitions_resimulated: list[dict[str, Any]]
    assumed: list[str] = field(default_factory=list)
    #: the estimator's ``T~67`` against the recorded virtual sensors (``None``: the bag recorded none)
    virtual_sensors: SignalDiff | None = None
    #: steps whose virtual-sensor status differs from the recorded one
    status_differs: int = 0
    #: per signal (``torque_command``, ``wheelset_shaft_torque``, ``state``): steps, recorded, resimulated
    #: on the steps both hold (what ``--plot`` draws; not in :meth:`as_dict`)
    series: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)
    #: the axle's namespace (``/axle2`` in a vehicle's bag; ``""`` at the root)
    namespace: str = ""

    @property
    def transitions_differ(self) -> bool:
        """The two transition lists differ in any step, target state or cause."""
        return self.transitions_recorded != self.transitions_resimulated

    @property
    def within(self) -> bool:
        """The verdict: ``T*`` and ``T~67`` within tolerance on every step, the same statuses and transitions."""
        estimator = self.virtual_sensors is None or (self.virtual_sensors.within and not self.status_differs)
        return self.torque.within and not self.transitions_differ and estimator

    def as_dict(self) -> dict[str, Any]:
        """For ``--json``."""
        return {
            "bag": self.bag,
            "namespace": self.namespace,
            "parameters_from": self.parameters_from,
            "overrides": dict(self.overrides),
            "assumed": list(self.assumed),
            "torque_command": {
                "steps_compared": self.torque.steps_compared,
                "max_abs_nm": self.torque.max_abs,
                "rms_nm": self.torque.rms,
                "tolerance_nm": self.torque.tolerance,
                "first_step_beyond": self.torque.first_step_beyond,
                "missing_steps": self.torque.missing_steps,
                "extra_steps": self.torque.extra_steps,
            },
            "virtual_sensors": None if self.virtual_sensors is None else _as_dict(self.virtual_sensors, "nm"),
            "virtual_sensor_status_differs": self.status_differs,
            "transitions_differ": self.transitions_differ,
            "transitions_recorded": self.transitions_recorded,
            "transitions_resimulated": self.transitions_resimulated,
            "verdict": "within tolerance" if self.within else "different",
        }


def _as_dict(d: SignalDiff, unit: str) -> dict[str, Any]:
    return {
        "steps_compared": d.steps_compared,
        f"max_abs_{unit}": d.max_abs,
        f"rms_{unit}": d.rms,
        f"tolerance_{unit}": d.tolerance,
        "first_step_beyond": d.first_step_beyond,
        "missing_steps": d.missing_steps,
        "extra_steps": d.extra_steps,
    }


def _refuse_gaps(path: Path, steps: list[int]) -> None:
    """BagError when the recorded ``drive/feedback`` skips steps: the controller's state at a step depends on
    every step before it, so a bag with a gap is refused rather than compared past it."""
    for a, b in itertools.pairwise(steps):
        if b > a + 1:
            raise BagError(
                f"bag {path}: drive/feedback jumps from step {a} to step {b} ({b - a - 1} steps missing); resim "
                "feeds the controller every step in order and refuses a bag with gaps"
            )


def _series_name(drivetrain: str) -> str:
    """``SERIES+VARIANT`` (a mechanical absorber added) -> ``SERIES``, as the controller compares them."""
    return drivetrain.split("+", 1)[0]


def _drivetrain(
    path: Path, wanted: str | None, recorded: str | None, info: str | None, assumed: list[str]
) -> str | None:
    """The drive-train to design the resimulated controller and estimator for (``None``: as recorded).

    ``wanted`` is ``--drivetrain``, ``recorded`` the provenance's controller parameter, ``info`` the first
    ``drive/info``'s name; a bag of another drive-train than ``wanted`` is refused, naming both."""
    for source, name in (("its provenance", recorded), ("its drive/info", info)):
        if wanted is not None and name and _series_name(name) != _series_name(wanted):
            raise BagError(f"bag {path} is from drive-train {name!r} ({source}), not {wanted!r} (--drivetrain)")
    if recorded is not None:
        return None
    chosen = wanted or (_series_name(info) if info else None)
    if chosen is not None:
        how = "--drivetrain" if wanted else "the bag's drive/info"
        assumed.append(f"the controller and estimator designed for drive-train {chosen!r} ({how})")
    return chosen


def axle_namespaces(bag: str | Path, recover: bool = False) -> list[str]:
    """The namespaces of the bag's ``drive/feedback`` topics in axle order (``/axle1``, ``/axle2``, ...; a
    one-axle bag's single one, possibly ``""``)."""
    from traction_monitor.bag import index_bag

    found = [t[: -len(DRIVE_FEEDBACK.name) - 1] for t in index_bag(bag, recover).topics if DRIVE_FEEDBACK.matches(t)]
    return sorted(found, key=lambda ns: (int("".join(c for c in ns if c.isdigit()) or 0), ns))


@dataclass(frozen=True)
class Prepared:
    """A bag read for a resimulation, and the parameters to resimulate it with (:func:`prepare`)."""

    path: Path
    #: the axle's namespace (``""`` at the root)
    namespace: str
    #: ``(topic, raw, message)`` of :data:`TOPICS` in that namespace, in the bag's order
    messages: list[tuple[Any, Any, Any]]
    controller: dict[str, Any]
    #: the estimator's parameters (``None``: the bag recorded no virtual sensors, no estimator compared)
    estimator: dict[str, Any] | None
    assumed: list[str]
    overrides: dict[str, Any]
    from_provenance: bool
    #: where a truncated bag was cut (``--recover``; empty for a whole one)
    damage: dict[str, int]

    @property
    def first_info(self) -> Any:
        """The first recorded ``drive/info`` (``None``: the bag holds none)."""
        return next((m for t, _, m in self.messages if t is DRIVE_INFO), None)


def prepare_axles(
    bag: str | Path,
    overrides: Mapping[str, str] | None = None,
    drivetrain: str | None = None,
    recover: bool = False,
    namespaces: list[str] | None = None,
    controller_params: Mapping[str, Any] | None = None,
) -> list[Prepared]:
    """Read ``bag`` once for the resimulation of every axle (``namespaces`` ``None``) or of those named, and
    resolve each one's parameters (:func:`resim`'s errors); ``controller_params`` (``--controller-params``,
    :func:`params_file_values`) go over the recorded ones, ``overrides`` over both."""
    from traction_monitor.bag import decoded, resolve_bag
    from traction_monitor.provenance import read_provenance

    path = resolve_bag(bag)
    provenance = read_provenance(path)
    axles = axle_namespaces(path, recover)
    wanted = (axles or [""]) if namespaces is None else namespaces
    for ns in wanted:
        if axles and ns not in axles:
            raise BagError(f"bag {path} holds no axle {ns!r} (it holds {', '.join(repr(a) for a in axles)})")
    text = None if provenance is None else provenance.attachments.get("parameters.yaml")
    damage: dict[str, int] = {}
    every = list(decoded(path, *TOPICS, recover=recover, damage=damage))
    return [
        _prepared(
            path,
            ns,
            [(t, raw, m) for t, raw, m in every if not t.relative or raw.topic == f"{ns}/{t.name}"],
            text,
            overrides or {},
            drivetrain,
            damage,
            controller_params,
        )
        for ns in wanted
    ]


def prepare(
    bag: str | Path,
    overrides: Mapping[str, str] | None = None,
    drivetrain: str | None = None,
    recover: bool = False,
    namespace: str | None = None,
) -> Prepared:
    """Read ``bag`` for the resimulation of one axle (``None``: a one-axle bag's) and resolve the parameters
    (:func:`resim`'s, whose errors it raises)."""
    preps = prepare_axles(bag, overrides, drivetrain, recover, None if namespace is None else [namespace])
    if len(preps) > 1:
        names = ", ".join(p.namespace for p in preps)
        raise BagError(f"bag {preps[0].path} holds the axles {names}: name one (--axle N) or resimulate every one")
    return preps[0]


def _prepared(
    path: Path,
    ns: str,
    messages: list[tuple[Any, Any, Any]],
    text: str | None,
    overrides: Mapping[str, str],
    drivetrain: str | None,
    damage: dict[str, int],
    controller_params: Mapping[str, Any] | None = None,
) -> Prepared:
    """One axle's messages checked, and its controller's and estimator's parameters resolved."""
    values, assumed, parsed = controller_values(text, overrides, ns, controller_params)
    topics = {t for t, _, _ in messages}
    for needed in (DRIVE_FEEDBACK, TORQUE_COMMAND):
        if needed not in topics:
            where = f" under {ns}" if ns else ""
            raise BagError(f"bag {path} holds no {needed.name}{where}: nothing to resimulate against")
    _refuse_gaps(path, [int(m.step) for t, _, m in messages if t is DRIVE_FEEDBACK])
    info = next((m for t, _, m in messages if t is DRIVE_INFO), None)
    recorded_drivetrain = None if text is None else str(values["drivetrain"])
    chosen = _drivetrain(path, drivetrain, recorded_drivetrain, None if info is None else str(info.drivetrain), assumed)
    if chosen is not None:
        values["drivetrain"] = chosen
    est_values = None
    if VIRTUAL_SENSORS in topics:
        est_values, est_assumed, est_parsed = estimator_values(
            text, {k: v for k, v in overrides.items() if k.startswith(ESTIMATOR_PREFIX)}, ns
        )
        assumed += est_assumed
        parsed.update(est_parsed)
        if chosen is not None:
            est_values["drivetrain"] = chosen
    if info is None:
        assumed.append("the bag holds no drive/info: the parameters' gear ratio and wheel radius")
    return Prepared(path, ns, messages, values, est_values, assumed, parsed, text is not None, damage)


@dataclass
class Outputs:
    """What a controller and estimator answered, by step: ``T*``, ``T~67``, the virtual-sensor status, the
    state once each step's feedback was taken, and the transitions (step, target state, cause)."""

    torque_nm: dict[int, float] = field(default_factory=dict)
    t67_nm: dict[int, float] = field(default_factory=dict)
    vs_status: dict[int, int] = field(default_factory=dict)
    states: dict[int, int] = field(default_factory=dict)
    transitions: list[dict[str, Any]] = field(default_factory=list)


def recorded_outputs(messages: list[tuple[Any, Any, Any]]) -> tuple[Outputs, list[tuple[int, int, str]]]:
    """The recording's outputs (the first message of a step counts) and its ``controller/status`` as
    ``(step, state, cause)``."""
    out, statuses = Outputs(), []
    for topic, _, m in messages:
        if topic is TORQUE_COMMAND:
            out.torque_nm.setdefault(int(m.step), float(m.torque_reference_nm))
        elif topic is CONTROLLER_STATUS:
            statuses.append((int(m.step), int(m.state), str(m.transition_cause)))
        elif topic is VIRTUAL_SENSORS:
            out.t67_nm.setdefault(int(m.step), float(m.wheelset_shaft_torque_nm))
            out.vs_status.setdefault(int(m.step), int(m.status))
    out.transitions = status_changes(statuses)
    return out, statuses


def _core_outputs(prep: Prepared) -> Outputs:
    """The recorded inputs through a fresh :class:`ControllerSession` and :class:`EstimatorSession`."""
    from traction_controller.session import ControllerSession
    from traction_runtime.timebase import stamp_seconds

    session = ControllerSession(prep.controller)
    estimator = None
    if prep.estimator is not None:
        from traction_estimator.session import EstimatorSession

        estimator = EstimatorSession(prep.estimator)
    if prep.first_info is not None:  # a lockstep plant publishes it at its activation, before step 0
        _info(session, prep.first_info)
    out = Outputs()
    first_info = True
    for topic, _, m in prep.messages:
        answers = []
        if topic is VEHICLE_SPEED:
            answers = session.on_speed(int(m.step), float(m.speed_m_s))
        elif topic is DRIVE_FEEDBACK:
            t = stamp_seconds(m.header.stamp.sec, m.header.stamp.nanosec)
            answers = session.on_feedback(int(m.step), t, m.motor_speed_rad_s, m.electromagnetic_torque_nm)
            out.states[int(m.step)] = int(session.core.state)
            if estimator is not None:
                _estimate(estimator, m, out.t67_nm, out.vs_status)
        elif topic is DRIVE_INFO:
            if not first_info:
                _info(session, m)
            first_info = False
        elif topic is REDUCED_MODEL:
            try:  # refused as the node refuses it: logged, the run goes on with the model it had
                session.on_wear(int(m.revision), float(m.wheel_radius_ratio), float(m.rubber_stiffness_ratio))
            except ParameterError as exc:
                prep.assumed.append(f"estimator/reduced_model revision {m.revision} refused, as the node would: {exc}")
        for a in answers:
            out.torque_nm.setdefault(a.step, a.torque_nm)
    out.transitions = [{"step": tr.step, "to": tr.target.name, "cause": tr.cause} for tr in session.core.transitions]
    return out


def compare(prep: Prepared, sim: Outputs, tolerance_nm: float | Tolerances) -> ResimResult:
    """The resimulated outputs ``sim`` against the recording of ``prep`` (a truncated bag up to its last
    answered step)."""
    rec, statuses = recorded_outputs(prep.messages)
    assumed = list(prep.assumed)
    if prep.damage:  # cut short: the last step answered in the bag is the last one compared
        last = max(rec.torque_nm)
        for d in (sim.torque_nm, sim.t67_nm, rec.t67_nm, sim.states):
            for k in [k for k in d if k > last]:
                del d[k]
        assumed.append(
            f"the bag is truncated at byte {prep.damage['damage_at_byte']} of {prep.damage['file_bytes']} "
            f"(--recover): compared up to step {last}, the last step whose command it holds"
        )
    tol = Tolerances.of_value(tolerance_nm)
    torque_name, vs_name = SIGNAL_NAMES
    torque = compare_signal(torque_name, rec.torque_nm, sim.torque_nm, tol.of(torque_name))
    vs = None if prep.estimator is None else compare_signal(vs_name, rec.t67_nm, sim.t67_nm, tol.of(vs_name))
    differs = sum(1 for k, a in rec.vs_status.items() if k in sim.vs_status and sim.vs_status[k] != a)
    return ResimResult(
        bag=str(prep.path),
        parameters_from="the bag's provenance" if prep.from_provenance else "the controller's defaults",
        overrides=prep.overrides,
        torque=torque,
        transitions_recorded=rec.transitions,
        transitions_resimulated=sim.transitions,
        assumed=assumed,
        virtual_sensors=vs,
        status_differs=differs,
        series=_series(rec.torque_nm, sim.torque_nm, rec.t67_nm, sim.t67_nm, statuses, sim.states),
        namespace=prep.namespace,
    )


def resim(
    bag: str | Path,
    overrides: Mapping[str, str] | None = None,
    tolerance_nm: float | Tolerances = DEFAULT_TOLERANCE_NM,
    drivetrain: str | None = None,
    recover: bool = False,
    namespace: str | None = None,
) -> ResimResult:
    """Resimulate the controller of ``bag`` open loop and compare it with the recording (module docstring).

    ``namespace`` names the axle of a vehicle's bag (``/axle2``: its topics, its controller's and estimator's
    recorded parameters); ``None`` takes a one-axle bag's only one.

    Raises
    ------
    BagError
        The bag holds no ``drive/feedback`` or no ``drive/torque_command`` (named), is a vehicle's and no
        ``namespace`` is given, holds no axle ``namespace``, comes from another drive-train than
        ``drivetrain`` (both named), is truncated and ``recover`` is false, or its ``drive/feedback`` skips
        steps (the first gap named).
    ParameterError
        An unknown override, a tolerance that is not a finite number >= 0, or parameters the
        controller refuses.
    """
    tol = Tolerances.of_value(tolerance_nm)
    return resimulate(prepare(bag, overrides, drivetrain, recover, namespace), tol)


def resimulate(prep: Prepared, tolerance_nm: float | Tolerances = DEFAULT_TOLERANCE_NM) -> ResimResult:
    """The core path of a bag already read (:func:`prepare`, :func:`prepare_axles`)."""
    return compare(prep, _core_outputs(prep), tolerance_nm)


def aligned(a: dict[int, float], b: dict[int, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(steps, a, b)`` on the steps both hold, ascending."""
    steps = np.array(sorted(set(a) & set(b)), dtype=np.int64)
    return steps, np.array([a[k] for k in steps], float), np.array([b[k] for k in steps], float)


def _series(
    torque_rec: dict[int, float],
    torque_sim: dict[int, float],
    t67_rec: dict[int, float],
    t67_sim: dict[int, float],
    statuses: list[tuple[int, int, str]],
    states: dict[int, int],
) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The signals ``--plot`` draws, on the steps both sides hold (the recorded state: :func:`state_at`)."""
    out = {"torque_command": aligned(torque_rec, torque_sim)}
    if t67_rec and t67_sim:
        out["wheelset_shaft_torque"] = aligned(t67_rec, t67_sim)
    if statuses:
        steps = np.array(sorted(states), dtype=np.int64)
        rec = state_at(statuses, steps)
        known = ~np.isnan(rec)
        out["state"] = (steps[known], rec[known], np.array([states[k] for k in steps[known]], float))
    return out


def state_at(statuses: list[tuple[int, int, str]], steps: np.ndarray) -> np.ndarray:
    """The recorded state at each of ``steps``: that of the last ``controller/status`` published at or before
    it (it is published on every change; NaN before the first)."""
    order = sorted(range(len(statuses)), key=lambda i: statuses[i][0])  # stable: the last of a step wins
    at = np.array([statuses[i][0] for i in order], np.int64)
    level = np.array([statuses[i][1] for i in order], float)
    idx = np.searchsorted(at, steps, side="right") - 1
    return np.where(idx >= 0, level[np.maximum(idx, 0)], np.nan)


def overlays(result: ResimResult) -> list[Any]:
    """What ``traction resim --plot DIR`` draws: recorded against resimulated T*, T~67 and state."""
    from traction_bringup.overlay import Overlay
    from traction_controller.core import State

    titles = {
        "torque_command": ("drive/torque_command: reference torque T*", "N*m"),
        "wheelset_shaft_torque": ("estimator/virtual_sensors: virtual wheelset-shaft torque T~67", "N*m"),
        "state": ("controller state (Fig. 6.17)", "state"),
    }
    out = []
    for key, (steps, rec, sim) in result.series.items():
        title, unit = titles[key]
        levels = tuple(s.name for s in State) if key == "state" else ()
        name = f"{Path(result.bag).name}: {title}"
        out.append(Overlay(key, name, unit, steps, rec, sim, "recorded", "resim", levels))
    return out


def _estimate(estimator: Any, m: Any, t67: dict[int, float], status: dict[int, int]) -> None:
    """One recorded feedback through the estimator as its node takes it (an automatic identification where
    it falls due): its ``T~67`` and status by step."""
    step = int(m.step)
    got, due = estimator.on_feedback(step, float(m.motor_speed_rad_s), float(m.electromagnetic_torque_nm))
    t67.setdefault(step, float(estimator.core.reading.wheelset_shaft_torque_nm))
    status.setdefault(step, int(got))
    if due:
        estimator.identify("automatic")


def _info(session: Any, m: Any) -> None:
    session.on_info(float(m.gear_ratio), float(m.wheel_radius_m), str(m.drivetrain), float(m.control_period_s))


def compare_signal(
    name: str, recorded: dict[int, float], resimulated: dict[int, float], tolerance: float
) -> SignalDiff:
    steps = sorted(set(recorded) & set(resimulated))
    a = np.array([resimulated[k] for k in steps]) - np.array([recorded[k] for k in steps])
    beyond = np.flatnonzero(~(np.abs(a) <= tolerance))  # NaN on one side counts as beyond
    return SignalDiff(
        name=name,
        steps_compared=len(steps),
        max_abs=float(np.max(np.abs(a))) if steps else 0.0,
        rms=float(np.sqrt(np.mean(a**2))) if steps else 0.0,
        tolerance=tolerance,
        first_step_beyond=int(steps[beyond[0]]) if beyond.size else None,
        missing_steps=len(set(recorded) - set(resimulated)),
        extra_steps=len(set(resimulated) - set(recorded)),
    )


def status_changes(statuses: list[tuple[int, int, str]]) -> list[dict[str, Any]]:
    """The recorded transitions: each ``controller/status`` whose state differs from the one before (the first
    status is the start state, no transition)."""
    from traction_controller.core import State

    out = []
    for (_, before, _), (step, state, cause) in itertools.pairwise(statuses):
        if state != before:
            out.append({"step": step, "to": State(state).name, "cause": cause})
    return out
