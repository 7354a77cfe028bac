"""The summary of a ``traction run``: what the run did, what it recorded and lost, and its exit code.

:func:`summarise` builds it from the nodes' own summaries and the bag (read back, the lossless check's
other half), writes it next to the bag as ``<bag>.summary.json``, and :func:`format_summary` prints it;
:func:`sweep_row` is one row of a ``sweep:`` scenario's table (identified against the plant).
"""

from __future__ import annotations

import signal
from pathlib import Path
from typing import Any

import numpy as np

from traction_bringup.scenario import Scenario
from traction_contract import (
    CLOCK,
    DRIVE_FEEDBACK,
    PLANT_STATE,
    PLANT_TOPICS,
    TORQUE_COMMAND,
    VEHICLE_TRACTION,
    VIRTUAL_SENSORS,
)
from traction_contract.errors import TractionError
from traction_plant.config import plant_config_from_parameters
from traction_runtime.strict_json import dumps as json_dumps
from traction_runtime.supervision import exit_code_for


def expected_counts(
    published_steps: int,
    topics: list[str],
    commands: int | None = None,
    virtual_sensors: int | None = None,
    lockstep: bool = True,
) -> dict[str, int]:
    """Messages published per control topic: the plant's steps on its own topics (``/clock`` in lockstep
    only: a real-time drive publishes none); on ``drive/torque_command`` and ``estimator/virtual_sensors`` the
    controller's and estimator's own counts when given (real time: a backlog left at deactivation is never
    answered), else one per plant step (lockstep: every feedback is answered before the next step)."""
    out: dict[str, int] = {}
    for t in topics:
        if CLOCK.matches(t) and not lockstep:
            continue
        if any(p.matches(t) for p in PLANT_TOPICS) or VEHICLE_TRACTION.matches(t):
            out[t] = published_steps
        elif TORQUE_COMMAND.matches(t):
            out[t] = published_steps if commands is None else commands
        elif VIRTUAL_SENSORS.matches(t):
            out[t] = published_steps if virtual_sensors is None else virtual_sensors
    return out


def _utilisation(bag: Path, scenario: Scenario) -> dict[str, float]:
    """Tractive effort used against the adhesion available: mean mu / mu_max of the active curve."""
    from traction_monitor.bag import decoded

    cfg, _ = plant_config_from_parameters(scenario.plant_parameters)
    peaks = [seg.indirect.peak()[1] for seg in cfg.adhesion.segments]
    starts = [seg.start for seg in cfg.adhesion.segments]
    util, slips = [], []
    for _, _, s in decoded(bag, PLANT_STATE):
        t = s.step * cfg.dt_s
        idx = max(i for i, st in enumerate(starts) if st <= t) if cfg.adhesion.trigger.value == "time" else 0
        mu = 0.5 * (s.direct_adhesion_coefficient + s.indirect_adhesion_coefficient)
        util.append(mu / peaks[idx])
        slips.append(s.indirect_wheel_slip_m_s)
    u = np.asarray(util)
    return {
        "mean_mu_utilisation": float(u.mean()) if u.size else 0.0,
        "mean_indirect_slip_m_s": float(np.mean(slips)) if slips else 0.0,
    }


def _identified(est: dict[str, Any]) -> dict[str, Any] | None:
    """The estimator's current model when an identification succeeded during the run."""
    if not est.get("identification_successes"):
        return None
    keys = ("omega2_rad_s", "omega3_rad_s", "estimate_jt_ratio", "estimate_cr_ratio", "estimate_rw_ratio")
    return {k.removeprefix("estimate_"): est[k] for k in keys if k in est}


def _unfinished(plant: dict[str, Any], dt_s: float, duration_s: float) -> str:
    """What a run that named no error still did wrong ("" if nothing): the real-time drive's watchdog tripped
    (a late command; one that recovered counts too), or the drive stopped short of the scenario's end."""
    watchdog = plant.get("watchdog") or {}
    if watchdog.get("trips"):
        first = watchdog.get("first_trip_step")
        at = f"first at step {first} ({first * dt_s:.3f} s)" if first is not None else "first step unknown"
        return (
            f"watchdog: torque commands late, torque ramped to zero: {watchdog['trips']} trips ({at}), "
            f"{watchdog.get('late_steps', 0)} steps ramped toward zero"
        )
    steps, total = int(plant.get("steps") or 0), round(duration_s / dt_s)
    if steps < total:
        return (
            f"the drive stopped at step {steps} ({steps * dt_s:.3f} s) of the scenario's {total} "
            f"({duration_s:g} s) and named no error (another run on this ROS domain? its diagnostics say 'done')"
        )
    return ""


def _exit_code(outcome: dict[str, Any], lost: dict[str, int]) -> int:
    """0 complete, 1 messages lost, 2 the run failed, 130 / 143 interrupted by SIGINT / SIGTERM."""
    if outcome.get("interrupted"):
        return exit_code_for(getattr(signal, str(outcome.get("signal") or "SIGINT")))
    if outcome.get("error"):
        return 2
    return 1 if lost else 0


def record_check(
    scenario: Scenario,
    bag: Path,
    plant_params: dict[str, Any],
    outcome: dict[str, Any],
    plant: dict[str, Any],
    topics: list[str],
    commands: int | None = None,
    virtual_sensors: int | None = None,
) -> dict[str, Any]:
    """What a simulated run recorded against what it published (the lossless check), its status and exit code:
    ``info`` (:func:`~traction_monitor.bag.inspect_bag`), ``recorded``, ``expected``, ``lost``, ``code``,
    ``status``; a bag a node died writing is read as far as it goes, and the error says so (in ``outcome``)."""
    from traction_monitor.bag import inspect_bag

    interrupted = bool(outcome.get("interrupted"))
    dt_s = float(plant_params.get("dt_s", 1e-3))
    try:
        info = inspect_bag(bag)
    except TractionError as exc:  # a node died mid-write: say so, and read what is there
        outcome["error"] = outcome.get("error") or f"bag {bag}: {exc}"
        info = inspect_bag(bag, recover=True)
    recorded = {t: v["count"] for t, v in info["topics"].items()}
    if not outcome.get("error") and not interrupted:
        outcome["error"] = _unfinished(plant, dt_s, scenario.duration_s)
    expected = expected_counts(
        int(outcome.get("published_steps") or 0),
        topics,
        commands=commands,
        virtual_sensors=virtual_sensors,
        lockstep=plant_params.get("mode") != "realtime",
    )
    lost = {t: n - recorded.get(t, 0) for t, n in expected.items() if n > recorded.get(t, 0)}
    code = _exit_code(outcome, lost)
    status = "interrupted" if interrupted else "failed" if outcome.get("error") else "messages lost" if lost else "ok"
    return {"info": info, "recorded": recorded, "expected": expected, "lost": lost, "code": code, "status": status}


def run_fields(
    scenario: Scenario,
    bag: Path,
    outcome: dict[str, Any],
    rec: dict[str, Any],
    mode: str,
    wall: float,
    plant: dict[str, Any],
    dt_s: float,
) -> dict[str, Any]:
    """The head of a simulated run's summary: what ran, where it recorded, its status (:func:`record_check`'s
    ``rec``), the simulated time against the wall time."""
    simulated_s = int(plant.get("steps") or 0) * dt_s
    stepping_wall_s = plant.get("stepping_wall_s")
    return {
        "scenario": scenario.name,
        "figure": scenario.figure,
        "mode": mode,
        "bag": str(bag),
        "status": rec["status"],
        "exit_code": rec["code"],
        "error": outcome.get("error") or None,
        "interrupted": bool(outcome.get("interrupted")),
        "signal": outcome.get("signal") or None,
        "simulated_s": simulated_s,
        "scenario_duration_s": scenario.duration_s,
        "wall_s": wall,
        "realtime_factor": simulated_s / wall if wall > 0 else 0.0,
        # the lockstep loop alone (the plant's first to last step, no start-up or design stage)
        "stepping_wall_s": stepping_wall_s,
        "stepping_realtime_factor": None if not stepping_wall_s else simulated_s / stepping_wall_s,
    }


def summarise(
    scenario: Scenario,
    bag: Path,
    plant_params: dict[str, Any],
    wall: float,
    outcome: dict[str, Any],
    summaries: dict[str, dict[str, Any]],
    mode: str,
    lifecycle: list[dict[str, Any]],
    topics: list[str],
) -> dict[str, Any]:
    mon, ctrl = summaries.get("monitor", {}), summaries.get("controller", {})
    est, plant = summaries.get("estimator", {}), summaries.get("plant", {})
    dt_s = float(plant_params.get("dt_s", 1e-3))
    rec = record_check(
        scenario, bag, plant_params, outcome, plant, topics, ctrl.get("steps"), est.get("samples_published")
    )
    info, recorded, expected, lost, status = (rec[k] for k in ("info", "recorded", "expected", "lost", "status"))
    summary: dict[str, Any] = {
        **run_fields(scenario, bag, outcome, rec, mode, wall, plant, dt_s),
        # real time: the drive's own measure, its publish of a step -> the arrival of that step's command
        "command_latency_ms": plant.get("command_latency"),
        # real time: the drive's watchdog (trips, steps ramped toward zero, the step of the first trip)
        "watchdog": plant.get("watchdog"),
        "vibration_events": mon.get("events", 0),
        "max_t67_amplitude_nm": mon.get("max_t67_amplitude_nm", 0.0),
        "mean_t67_amplitude_nm": mon.get("mean_t67_amplitude_nm", 0.0),
        "events": mon.get("event_list", []),
        "state_transitions": ctrl.get("transitions", []),
        "torque_lost_to_passive_readhesion_nms": ctrl.get("passive_torque_reduction_nms", 0.0),
        "identified_parameters": _identified(est),
        "virtual_sensors": {k: est.get(k, 0) for k in ("samples_published", "non_finite", "step_gaps", "resets")},
        "wheelset_shaft_damage": mon.get("t67_damage", 0.0),
        "messages_published_per_topic": expected,
        "messages_recorded": info["message_count"],
        "messages_recorded_per_topic": recorded,
        "messages_lost": lost,
        "maintenance": mon.get("findings", []),
        "lifecycle": lifecycle,
    }
    if status == "ok":
        summary.update(_utilisation(bag, scenario))
    bag.with_suffix(".summary.json").write_text(json_dumps(summary, indent=2))
    return summary


def drive_steps(bag: Path, recover: bool = False) -> dict[str, Any]:
    """An external drive's steps as the bag holds them: the feedback steps (first, last, how many, the steps
    missing from the drive's sequence) and which of them no ``drive/torque_command`` answered."""
    from traction_contract.cdr import step_from_cdr
    from traction_monitor.bag import read_messages

    feedback: set[int] = set()
    commands: set[int] = set()
    for m in read_messages(bag, recover=recover):
        if DRIVE_FEEDBACK.matches(m.topic):
            feedback.add(step_from_cdr(m.data, m.topic))
        elif TORQUE_COMMAND.matches(m.topic):
            commands.add(step_from_cdr(m.data, m.topic))
    if not feedback:
        return {"feedback_steps": 0, "answered_steps": 0, "unanswered_steps": 0, "unanswered_while_commanding": 0}
    first, last = min(feedback), max(feedback)
    answered = feedback & commands
    unanswered = sorted(feedback - commands)
    lo, hi = (min(answered), max(answered)) if answered else (last + 1, last)
    commanding = [k for k in unanswered if lo <= k <= hi]
    return {
        "feedback_steps": len(feedback),
        "first_step": first,
        "last_step": last,
        # steps the drive's sequence skipped (never published, or lost before the recorder)
        "missing_steps": last - first + 1 - len(feedback),
        "answered_steps": len(answered),
        # before the controller's activation and after its deactivation the recorder still takes the feedback
        "unanswered_steps": len(unanswered),
        # between the controller's first and last answer: the steps it missed while commanding
        "unanswered_while_commanding": len(commanding),
        "unanswered": commanding[:100],
    }


def summarise_external(
    scenario: Scenario,
    bag: Path,
    wall: float,
    outcome: dict[str, Any],
    summaries: dict[str, dict[str, Any]],
    mode: str,
    lifecycle: list[dict[str, Any]],
    topics: list[str],
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The summary of the control unit's run against an external drive (``traction run --graph
    control_unit``): :func:`summarise`'s sections that hold without a simulator, the drive's steps as recorded
    (:func:`drive_steps`: every step answered or counted) and the controller's final state; a run in which
    no feedback came, or that ends in FAULT, failed (exit 2). Written next to the bag as :func:`summarise`'s."""
    from traction_monitor.bag import inspect_bag

    mon, ctrl, est = summaries.get("monitor", {}), summaries.get("controller", {}), summaries.get("estimator", {})
    interrupted = bool(outcome.get("interrupted"))
    recover = False
    try:
        info = inspect_bag(bag)
    except TractionError as exc:
        outcome["error"] = outcome.get("error") or f"bag {bag}: {exc}"
        info, recover = inspect_bag(bag, recover=True), True
    recorded = {t: v["count"] for t, v in info["topics"].items()}
    steps = drive_steps(bag, recover=recover)
    state = str(ctrl.get("state") or "UNCONFIGURED")
    transitions = ctrl.get("transitions", [])
    if not outcome.get("error"):
        if not steps["feedback_steps"]:
            where = extra or {}
            outcome["error"] = (
                f"no drive/feedback arrived in {wall:.1f} s: is the drive running, in namespace "
                f"{where.get('namespace', '/')} on ROS_DOMAIN_ID {where.get('ros_domain_id', '?')}?"
            )
        elif state == "FAULT":
            cause = transitions[-1]["cause"] if transitions else "unknown"
            outcome["error"] = f"the controller ended in FAULT: {cause}"
    # what the controller took and answered and the estimator published (the supervisor's drain, else their
    # exit summaries): the recorder must hold at least that
    answered, estimated = int(ctrl.get("steps") or 0), int(est.get("samples_published") or 0)
    expected = dict(outcome.get("expected") or {}) or {
        t: answered if (DRIVE_FEEDBACK.matches(t) or TORQUE_COMMAND.matches(t)) else estimated
        for t in topics
        if DRIVE_FEEDBACK.matches(t) or TORQUE_COMMAND.matches(t) or VIRTUAL_SENSORS.matches(t)
    }
    lost = {t: n - recorded.get(t, 0) for t, n in expected.items() if n > recorded.get(t, 0)}
    code = _exit_code(outcome, lost)
    status = "interrupted" if interrupted else "failed" if outcome.get("error") else "messages lost" if lost else "ok"
    start, end = info.get("start_ns"), info.get("end_ns")
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "mode": mode,
        "bag": str(bag),
        "status": status,
        "exit_code": code,
        "error": outcome.get("error") or None,
        "interrupted": interrupted,
        "signal": outcome.get("signal") or None,
        "wall_s": wall,
        "bag_time_range_s": None if start is None or end is None else [start / 1e9, end / 1e9],
        "drive_steps": steps,
        "controller_state": state,
        "state_transitions": transitions,
        "fault_resets": ctrl.get("fault_resets", []),
        # feedback older than max_feedback_age_s, left unanswered by the controller (a backlog the drive left)
        "stale_feedback_skipped": int(ctrl.get("stale_feedback_skipped", 0)),
        "vibration_events": mon.get("events", 0),
        "max_t67_amplitude_nm": mon.get("max_t67_amplitude_nm", 0.0),
        "events": mon.get("event_list", []),
        "torque_lost_to_passive_readhesion_nms": ctrl.get("passive_torque_reduction_nms", 0.0),
        "virtual_sensors": {k: est.get(k, 0) for k in ("samples_published", "non_finite", "step_gaps", "resets")},
        "wheelset_shaft_damage": mon.get("t67_damage", 0.0),
        "messages_published_per_topic": expected,
        "messages_recorded": info["message_count"],
        "messages_recorded_per_topic": recorded,
        "messages_lost": lost,
        "maintenance": mon.get("findings", []),
        "lifecycle": lifecycle,
        **(extra or {}),
    }
    bag.with_suffix(".summary.json").write_text(json_dumps(summary, indent=2))
    return summary


def _format_external(s: dict[str, Any]) -> list[str]:
    """The first lines of :func:`format_summary` for a run against an external drive."""
    d = s["drive_steps"]
    status = f"interrupted by {s['signal']}" if s["interrupted"] else s["status"]
    lines = [
        f"{s['scenario']} against an external drive ({s['mode']}): {d['feedback_steps']} drive steps in "
        f"{s['wall_s']:.1f} s; {status}",
        f"  bag: {s['bag']}  ({s['messages_recorded']} messages, lost: {s['messages_lost'] or 'none'})",
    ]
    if d["feedback_steps"]:
        lines.append(
            f"  drive steps {d['first_step']}..{d['last_step']}: {d['answered_steps']} answered, "
            f"{d['unanswered_while_commanding']} unanswered while commanding ({d['unanswered_steps']} in all, "
            f"before activation and after), {d['missing_steps']} missing from the drive's sequence; "
            f"{s['stale_feedback_skipped']} left unanswered as stale (older than max_feedback_age_s)"
        )
    lines.append(
        f"  controller: {s['controller_state']}, {len(s['state_transitions'])} transitions, "
        f"{len(s['fault_resets'])} fault resets; vibration events: {s['vibration_events']}, T67 amplitude max "
        f"{s['max_t67_amplitude_nm'] / 1e3:.1f} kN*m"
    )
    vs = s.get("virtual_sensors") or {}
    lines.append(
        f"  virtual sensors: {vs.get('samples_published', 0)} samples, {vs.get('non_finite', 0)} rejected, "
        f"{vs.get('step_gaps', 0)} gaps; wheelset-shaft fatigue damage (Miner): {s['wheelset_shaft_damage']:.3e}"
    )
    warned = s.get("log_warnings") or []
    lines += [f"  log: {len(warned)} WARN / ERROR lines" + (":" if warned else "")] + [f"    {w}" for w in warned[:5]]
    return lines


def sweep_row(scenario: Scenario, summary: dict[str, Any]) -> dict[str, Any]:
    """One run of a sweep: the plant's condition and eigenfrequencies beside what the estimator found."""
    from traction_estimator.reduced_model import full_model_reference
    from traction_plant.drivetrain import DriveTrain

    cfg, _ = plant_config_from_parameters(scenario.plant_parameters)
    ref = full_model_reference(DriveTrain(cfg.drivetrain))
    p = scenario.plant_parameters
    row: dict[str, Any] = {
        "run": scenario.name,
        "wheel_radius_ratio": float(p.get("wheel_radius_ratio", 1.0)),
        "rubber_stiffness_ratio": float(p.get("rubber_stiffness_ratio", 1.0)),
        "plant_omega2_rad_s": ref.omega2_rad_s,
        "plant_omega3_rad_s": ref.omega3_rad_s,
    }
    ident = summary.get("identified_parameters")
    if ident:
        row.update(
            identified_omega2_rad_s=float(ident["omega2_rad_s"]),
            identified_omega3_rad_s=float(ident["omega3_rad_s"]),
            omega2_error_pct=100.0 * (float(ident["omega2_rad_s"]) / ref.omega2_rad_s - 1.0),
            omega3_error_pct=100.0 * (float(ident["omega3_rad_s"]) / ref.omega3_rad_s - 1.0),
        )
        for key in ("rw_ratio", "cr_ratio", "jt_ratio"):
            if key in ident:
                row[f"estimated_{key}"] = float(ident[key])
    else:
        row["identified"] = "no identification succeeded"
    return row


def _number(value: float | None, spec: str) -> str:
    """:func:`traction_monitor.report.format_measured`, ``n/a`` padded to the width of a number (summary columns)."""
    from traction_monitor.report import format_measured

    return format_measured(value, spec).rjust(len(format(0.0, spec)))


def status_text(s: dict[str, Any]) -> str:
    """A simulated run's status for its summary's first line: its ``status``, or where a signal stopped it."""
    if s["interrupted"]:
        return f"interrupted by {s['signal']} at {s['simulated_s']:.3f} s of {s['scenario_duration_s']:g} s"
    return str(s["status"])


def format_summary(s: dict[str, Any]) -> str:
    """Human-readable form of :func:`run_scenario`'s summary."""
    if "drive_steps" in s:
        return "\n".join(_format_external(s))
    if "per_axle" in s:
        from traction_bringup.vehicle_summary import format_vehicle_summary

        return "\n".join(format_vehicle_summary(s))
    status = status_text(s)
    lines = [
        f"{s['scenario']} ({s['figure']}): {s['simulated_s']:.1f} s simulated in {s['wall_s']:.1f} s "
        f"({s['realtime_factor']:.2f}x real time); {status}",
        f"  bag: {s['bag']}  ({s['messages_recorded']} messages, lost: {s['messages_lost'] or 'none'})",
    ]
    lat = s.get("command_latency_ms")
    if lat and lat.get("steps_answered"):
        lines.append(
            f"  command latency at the drive (step published -> its command): p50 {lat['p50_ms']:.2f} ms, "
            f"p99 {lat['p99_ms']:.2f} ms, max {lat['max_ms']:.1f} ms; {lat['within_limit_percent']:.2f} % of "
            f"{lat['steps_sent']} steps answered within {lat['limit_ms']:g} ms"
        )
    dog = s.get("watchdog")
    if dog:
        lines.append(f"  watchdog: {dog['trips']} trips, {dog['late_steps']} steps ramped toward zero")
    lines += [
        f"  vibration events: {s['vibration_events']}, T67 amplitude max {s['max_t67_amplitude_nm'] / 1e3:.1f} kN*m, "
        f"mean {s['mean_t67_amplitude_nm'] / 1e3:.1f} kN*m",
    ]
    for e in s["events"]:
        lines.append(
            f"    {e['start_s']:6.2f}-{e['end_s']:6.2f} s  {e['peak_amplitude_nm'] / 1e3:6.1f} kN*m  "
            f"{e['frequency_hz']:5.1f} Hz  sigma {_number(e['sigma_1_s'], '6.2f')} 1/s  "
            f"gradient {_number(e['gradient_s_m'], '+.3f')} s/m"
        )
    if "mean_mu_utilisation" in s:
        lines.append(
            f"  adhesion utilisation (mean mu / mu_max): {s['mean_mu_utilisation']:.1%}, "
            f"mean slip {s['mean_indirect_slip_m_s']:.2f} m/s"
        )
    lines.append(
        f"  state transitions: {len(s['state_transitions'])}; torque lost to passive readhesion: "
        f"{s['torque_lost_to_passive_readhesion_nms']:.0f} N*m*s; identified parameters: "
        + (
            ", ".join(f"{k} {v:.4g}" for k, v in s["identified_parameters"].items())
            if s.get("identified_parameters")
            else "none"
        )
    )
    vs = s.get("virtual_sensors") or {}
    if vs:
        lines.append(
            f"  virtual sensors: {vs.get('samples_published', 0)} samples, {vs.get('non_finite', 0)} rejected, "
            f"{vs.get('step_gaps', 0)} gaps"
        )
    lines.append(f"  wheelset-shaft fatigue damage (Miner): {s['wheelset_shaft_damage']:.3e}")
    return "\n".join(lines)
