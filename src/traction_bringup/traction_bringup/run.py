"""``traction run SCENARIO``: the whole graph of one axle in lockstep, recorded to MCAP, summarised.

Each node runs in its own OS process (the production shape, DDS in the loop)
from a parameter file written for the run: recorder, monitor, controller and
plant. The plant waits until the recorder and the monitor are on
``plant/state`` (and the controller is matched), runs the scenario in lockstep
and exits; then the others are stopped with SIGINT and report their JSON
summaries. Ctrl-C stops everything cleanly with a finished bag; a node that
dies stops the run with that node's output; no child outlives the run.
"""

from __future__ import annotations

import json
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from traction_bringup.processes import GraphTimeoutError, NodeProcess, ros_isolation_env
from traction_bringup.scenario import Scenario
from traction_plant.config import plant_config_from_parameters
from traction_plant.errors import ScenarioError, TractionError
from traction_plant.jsonout import dumps as json_dumps

RECORDED_TOPICS = [
    "/clock",
    "drive/feedback",
    "drive/torque_command",
    "vehicle/speed",
    "plant/state",
    "drive/info",
    "controller/status",
    "estimator/virtual_sensors",
    "estimator/reduced_model",
    "monitor/load_spectrum",
    "monitor/gradient_spectrum",
    "monitor/load_cycles",
    "/diagnostics",
]
CONTROL_TOPICS = (
    "/clock",
    "drive/feedback",
    "drive/torque_command",
    "vehicle/speed",
    "plant/state",
    "estimator/virtual_sensors",
)


def _nest(flat: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in flat.items():
        d = out
        *head, last = key.split(".")
        for h in head:
            d = d.setdefault(h, {})
        d[last] = value
    return out


def _params_file(directory: Path, name: str, flat: dict[str, Any]) -> Path:
    path = directory / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": _nest(flat)}}, sort_keys=False))
    return path


def _last_json(text: str) -> dict[str, Any]:
    for line in reversed(text.splitlines()):
        if line.startswith("{"):
            try:
                return dict(json.loads(line))
            except ValueError:
                continue
    return {}


def _utilisation(bag: Path, scenario: Scenario) -> dict[str, float]:
    """Tractive effort used against the adhesion available: mean mu / mu_max of the active curve."""
    from rclpy.serialization import deserialize_message
    from traction_msgs.msg import DriveTrainState

    from traction_monitor.bag import read_messages

    cfg, _ = plant_config_from_parameters(scenario.plant_parameters)
    peaks = [seg.indirect.peak()[1] for seg in cfg.adhesion.segments]
    starts = [seg.start for seg in cfg.adhesion.segments]
    util, slips = [], []
    for m in read_messages(bag):
        if not m.topic.endswith("plant/state"):
            continue
        s = deserialize_message(m.data, DriveTrainState)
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


def _prepare(scenario: Scenario, out: Path | None, namespace: str) -> tuple[Path, dict[str, Any], list[str]]:
    """Bag path (refusing to overwrite), the plant's parameters for a recorded run, recorded topics."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    bag = Path(out) if out else Path("bags") / f"{scenario.name}-{stamp}.mcap"
    if bag.exists():
        raise TractionError(f"output {bag} already exists")
    plant_params = dict(scenario.plant_parameters)
    # recorder on every plant topic, controller on feedback and speed, estimator on feedback, monitor on the state
    plant_params["lockstep.min_subscribers"] = [1, 3, 2, 2]
    topics = [t if t.startswith("/") else (f"{namespace}/{t}" if namespace else f"/{t}") for t in RECORDED_TOPICS]
    return bag, plant_params, topics


def run_scenario(
    scenario: Scenario,
    out: Path | None = None,
    namespace: str = "",
    realtime: bool = False,
    domain_id: int | None = None,
    timeout_s: float | None = None,
) -> dict[str, Any]:
    """Run ``scenario`` with one process per node; returns the summary (also written next to the bag)."""
    bag, plant_params, topic_list = _prepare(scenario, out, namespace)
    # the plant waits for the subscribers of its own topics; the recorder must also have matched the
    # controller's drive/torque_command, which DDS discovery between those two processes does not promise
    # within the default 0.3 s on a loaded machine (a run once lost its first 294 commands that way)
    plant_params.setdefault("lockstep.start_delay_s", 1.0)
    if realtime:  # wall-clock pacing with the watchdog (DESIGN.md section 3)
        plant_params["mode"] = "realtime"
    env = ros_isolation_env(domain_id)
    ns_args = ["-r", f"__ns:={namespace}"] if namespace else []
    work = Path(tempfile.mkdtemp(prefix=f"traction-{scenario.name}-"))
    plant_file = _params_file(work, "plant", plant_params)
    ctrl_file = _params_file(work, "controller", scenario.controller_parameters)
    topics = "[" + ",".join(topic_list) + "]"
    procs = {
        "recorder": NodeProcess(
            "traction_monitor.recorder_node",
            ["--ros-args", "-p", f"output:={bag.resolve()}", "-p", f"topics:={topics}", *ns_args],
            env=env,
            name="recorder",
        ),
        "monitor": NodeProcess(
            "traction_monitor.node",
            ["--ros-args", "-p", "publish_period_s:=1.0", *ns_args],
            env=env,
            name="monitor",
        ),
        "estimator": NodeProcess(
            "traction_estimator.node",
            [
                "--ros-args",
                "-p",
                f"drivetrain:={_drivetrain_name(scenario)}",
                *[a for k, v in scenario.estimator_parameters.items() for a in ("-p", f"{k}:={v}")],
                *ns_args,
            ],
            env=env,
            name="estimator",
        ),
        "controller": NodeProcess(
            "traction_controller.node",
            ["--ros-args", "--params-file", str(ctrl_file), *ns_args],
            env=env,
            name="controller",
        ),
        "plant": NodeProcess(
            "traction_plant.node",
            ["--ros-args", "--params-file", str(plant_file), *ns_args],
            env=env,
            name="plant",
        ),
    }
    t0 = time.monotonic()
    limit = timeout_s if timeout_s is not None else 60.0 + 20.0 * scenario.duration_s
    summaries: dict[str, dict[str, Any]] = {}
    interrupted = False
    try:
        for p in procs.values():
            p.start()
        plant = procs["plant"]
        while plant.returncode is None:
            for name, p in procs.items():
                if name != "plant" and p.returncode is not None:
                    raise GraphTimeoutError(f"{name} exited with code {p.returncode} during the run:\n{p.output()}")
            if time.monotonic() - t0 > limit:
                raise GraphTimeoutError(f"the run did not finish within {limit:.0f} s")
            time.sleep(0.05)
        if plant.returncode != 0:
            raise TractionError(f"plant stopped the run (exit {plant.returncode}):\n{plant.output()}")
        time.sleep(1.0)  # the last messages reach the recorder and the monitor
    except KeyboardInterrupt:
        interrupted = True
    finally:
        for name in ("plant", "controller", "estimator", "monitor", "recorder"):
            procs[name].stop()
            summaries[name] = _last_json(procs[name].output())
        for p in procs.values():
            p.close()
    mon = summaries.get("monitor", {})
    ctrl = summaries.get("controller", {})
    est = summaries.get("estimator", {})
    mode = "processes, realtime" if realtime else "processes"
    stepping = summaries.get("plant", {}).get("stepping_wall_s")
    wall = time.monotonic() - t0
    return _summarise(scenario, bag, plant_params, wall, interrupted, mon, ctrl, mode, est, stepping)


def _drivetrain_name(scenario: Scenario) -> str:
    """The design stage the estimator uses: the scenario's drive-train series (must have one)."""
    from traction_estimator.estimation import DESIGN_DIR

    name = str(scenario.plant_parameters.get("drivetrain", "branched"))
    if not (DESIGN_DIR / f"{name}.yaml").is_file():
        known = ", ".join(sorted(p.stem for p in DESIGN_DIR.glob("*.yaml")))
        raise ScenarioError(
            f"scenario {scenario.name}: drivetrain {name!r} has no estimator design stage (have: {known}); "
            f"write one with tools/design_stage.py"
        )
    return name


def _identified(est: dict[str, Any]) -> dict[str, Any] | None:
    """The estimator's current model when an identification succeeded during the run."""
    if not est.get("identification_successes"):
        return None
    keys = ("omega2_rad_s", "omega3_rad_s", "estimate_jt_ratio", "estimate_cr_ratio", "estimate_rw_ratio")
    return {k.removeprefix("estimate_"): est[k] for k in keys if k in est}


def _summarise(
    scenario: Scenario,
    bag: Path,
    plant_params: dict[str, Any],
    wall: float,
    interrupted: bool,
    mon: dict[str, Any],
    ctrl: dict[str, Any],
    mode: str,
    est: dict[str, Any] | None = None,
    stepping_wall_s: float | None = None,
) -> dict[str, Any]:
    from traction_monitor.bag import inspect_bag

    info = inspect_bag(bag, recover=interrupted)
    steps = round(scenario.duration_s / float(plant_params.get("dt_s", 1e-3)))
    recorded = {t: v["count"] for t, v in info["topics"].items()}
    expected = {t: steps + 1 for t in recorded if t.endswith(CONTROL_TOPICS)}
    lost = {t: expected[t] - recorded[t] for t in expected if expected[t] > recorded[t]}
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "figure": scenario.figure,
        "mode": mode,
        "bag": str(bag),
        "interrupted": interrupted,
        "simulated_s": scenario.duration_s,
        "wall_s": wall,
        "realtime_factor": scenario.duration_s / wall,
        # the lockstep loop alone (single process: the plant's first to last step, no start-up or design stage)
        "stepping_wall_s": stepping_wall_s,
        "stepping_realtime_factor": None if not stepping_wall_s else scenario.duration_s / stepping_wall_s,
        "vibration_events": mon.get("events", 0),
        "max_t67_amplitude_nm": mon.get("max_t67_amplitude_nm", 0.0),
        "mean_t67_amplitude_nm": mon.get("mean_t67_amplitude_nm", 0.0),
        "events": mon.get("event_list", []),
        "state_transitions": ctrl.get("transitions", []),
        "torque_lost_to_passive_readhesion_nms": ctrl.get("passive_torque_reduction_nms", 0.0),
        "identified_parameters": _identified(est or {}),
        "virtual_sensors": {
            k: (est or {}).get(k, 0) for k in ("samples_published", "non_finite", "step_gaps", "resets")
        },
        "wheelset_shaft_damage": mon.get("t67_damage", 0.0),
        "messages_recorded": info["message_count"],
        "messages_recorded_per_topic": recorded,
        "messages_lost": lost,
        "maintenance": mon.get("findings", []),
    }
    if not interrupted:
        summary.update(_utilisation(bag, scenario))
    bag.with_suffix(".summary.json").write_text(json_dumps(summary, indent=2))
    return summary


def _overrides(flat: dict[str, Any]) -> list[Any]:
    from rclpy.parameter import Parameter

    return [Parameter(k, value=v) for k, v in flat.items()]


def run_scenario_single_process(
    scenario: Scenario,
    out: Path | None = None,
    namespace: str = "",
    domain_id: int | None = None,
    realtime: bool = False,
) -> dict[str, Any]:
    """All four nodes in this process on one executor (the embedded default; ``EventsExecutor`` unless
    ``$TRACTION_EXECUTOR`` says ``single``, :func:`traction_plant.node_runner.make_executor`).

    With ``realtime`` the plant paces the run on its 1 kHz wall-clock timer with the watchdog, as in the
    processes shape; the EventsExecutor keeps that pace with room to spare (lockstep loop at 2.3-2.6x real
    time here), the SingleThreadedExecutor does not (0.5x: the watchdog ramps the torque down)."""
    import os

    import rclpy
    from rclpy.context import Context

    from traction_controller.node import ControllerNode
    from traction_estimator.node import EstimatorNode
    from traction_monitor.node import MonitorNode
    from traction_monitor.recorder_node import RecorderNode
    from traction_plant.node import PlantNode
    from traction_plant.node_runner import make_executor

    bag, plant_params, topics = _prepare(scenario, out, namespace)
    plant_params["lockstep.start_delay_s"] = 0.1
    if realtime:
        plant_params["mode"] = "realtime"
    env = ros_isolation_env(domain_id)
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = env["ROS_AUTOMATIC_DISCOVERY_RANGE"]
    ctx = Context()
    rclpy.init(context=ctx)
    ns = namespace or None
    interrupted = False
    t0 = time.monotonic()
    nodes: list[Any] = []
    try:
        recorder = RecorderNode(
            context=ctx, namespace=ns, parameter_overrides=_overrides({"output": str(bag), "topics": topics})
        )
        monitor = MonitorNode(context=ctx, namespace=ns, parameter_overrides=_overrides({"publish_period_s": 1.0}))
        controller = ControllerNode(
            context=ctx, namespace=ns, parameter_overrides=_overrides(scenario.controller_parameters)
        )
        estimator = EstimatorNode(
            context=ctx,
            namespace=ns,
            parameter_overrides=_overrides({"drivetrain": _drivetrain_name(scenario), **scenario.estimator_parameters}),
        )
        plant = PlantNode(context=ctx, namespace=ns, parameter_overrides=_overrides(plant_params))
        nodes = [recorder, monitor, controller, estimator, plant]
        executor = make_executor(context=ctx)
        for n in nodes:
            executor.add_node(n)
        try:
            while not plant.done:
                executor.spin_once(timeout_sec=0.1)
            # the last messages reach the recorder and the monitor: spin until the bag has grown by nothing
            # for 50 ms (at most 0.5 s; in one process the delivery takes a few ms, a fixed 0.5 s was 15 % of
            # a 6 s run's wall time)
            end = time.monotonic() + 0.5
            written, quiet_since = -1, time.monotonic()
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.01)
                now_written = sum(recorder.bag.counts.values())
                if now_written != written:
                    written, quiet_since = now_written, time.monotonic()
                elif time.monotonic() - quiet_since > 0.05:
                    break
        except KeyboardInterrupt:
            interrupted = True
        if plant.exit_code != 0:
            raise TractionError(f"plant stopped the run: {plant.error}")
        monitor.close(publish=True)
        mon, ctrl, est = monitor.summary(), controller.summary(), estimator.summary()
        stepping = plant.stepping_wall_s
    finally:
        for n in nodes:
            if isinstance(n, RecorderNode):
                n.bag.close()
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)
    wall = time.monotonic() - t0
    mode = "single-process, realtime" if realtime else "single-process"
    return _summarise(scenario, bag, plant_params, wall, interrupted, mon, ctrl, mode, est, stepping)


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


def format_summary(s: dict[str, Any]) -> str:
    """Human-readable form of :func:`run_scenario`'s summary."""
    lines = [
        f"{s['scenario']} ({s['figure']}): {s['simulated_s']:.1f} s simulated in {s['wall_s']:.1f} s "
        f"({s['realtime_factor']:.2f}x real time)",
        f"  bag: {s['bag']}  ({s['messages_recorded']} messages, lost: {s['messages_lost'] or 'none'})",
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
