"""``traction run SCENARIO``: the whole graph of one axle, recorded to MCAP, summarised: the run's supervision.

One path for every shape: a graph file says which processes host which nodes (``--single-process`` is the
``embedded`` file, ``--processes`` the ``one_per_node`` one), :class:`~traction_bringup.run_graph.RunGraph`
starts them, and :func:`_supervise` brings the nodes up with the plant last, waits until the plant is done
or a signal comes, drains the recorder against the plant's published steps (the lossless check) and takes
the graph down in order. Ctrl-C stops everything cleanly with a finished bag; a host process that dies
stops the run with its output; no child outlives the run. The summary is
:func:`traction_bringup.summary.summarise`'s.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import yaml

from traction_bringup.graph import GraphSpec, load_graph
from traction_bringup.host import node_parameters, write_spec
from traction_bringup.lifecycle_manager import AFTER_DRAIN
from traction_bringup.processes import NodeProcess, ros_isolation_env
from traction_bringup.run_graph import RunGraph
from traction_bringup.scenario import Scenario
from traction_bringup.summary import expected_counts, summarise, summarise_external
from traction_contract import (
    CLOCK,
    DRIVE_FEEDBACK,
    GROUP_AXLE_TOPICS,
    GROUP_TOPICS,
    PLANT_STATE,
    PLANT_TOPICS,
    RECORDED_TOPICS,
    TORQUE_COMMAND,
    VEHICLE_TOPICS,
    VIRTUAL_SENSORS,
    Topic,
)
from traction_contract.errors import ScenarioError, TractionError
from traction_plant.vehicle_drive import axle_namespace, group_namespace
from traction_runtime.supervision import StopSignals


def _nest(flat: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in flat.items():
        d = out
        *head, last = key.split(".")
        for h in head:
            d = d.setdefault(h, {})
        d[last] = value
    return out


def default_graph(scenario: Scenario, single_process: bool) -> str:
    """The graph ``traction run`` takes for ``scenario`` without ``--graph``: one axle's ``one_per_node`` or
    ``embedded``, a vehicle's ``vehicle_onboard`` or ``vehicle_embedded``, under group axle control
    ``vehicle_group_onboard`` or ``vehicle_group_embedded``."""
    if not scenario.n_axles:
        return "embedded" if single_process else "one_per_node"
    stem = "vehicle_group" if scenario.n_groups else "vehicle"
    return f"{stem}_{'embedded' if single_process else 'onboard'}"


def params_file(directory: Path, name: str, flat: dict[str, Any]) -> Path:
    """A ROS parameter file (keyed ``/**``) of the dotted ``flat`` parameters (tests start nodes with it)."""
    path = directory / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": _nest(flat)}}, sort_keys=False))
    return path


def _prepare(scenario: Scenario, out: Path | None, namespace: str) -> tuple[Path, dict[str, Any], list[str]]:
    """Bag path (refusing to overwrite), the plant's parameters for a recorded run, recorded topics (a
    vehicle's: every axle's under ``/axle<i>``, the vehicle's own once)."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    bag = Path(out) if out else Path("bags") / f"{scenario.name}-{stamp}.mcap"
    if bag.exists():
        raise TractionError(f"output {bag} already exists")
    plant_params = dict(scenario.plant_parameters)
    # recorder on every plant topic, controller on feedback and speed, estimator on feedback, monitor on the state
    plant_params["lockstep.min_subscribers"] = [1, 3, 2, 2]
    if scenario.n_axles:
        axles = [axle_namespace(i) for i in range(1, scenario.n_axles + 1)]
        topics = [t.name for t in RECORDED_TOPICS if not t.relative] + [t.resolve("") for t in VEHICLE_TOPICS]
        if not scenario.n_groups:
            return bag, plant_params, [t.resolve(ns) for t in RECORDED_TOPICS if t.relative for ns in axles] + topics
        # group control: each group's control unit (no estimator) in /group<g>, each axle's state and monitor
        plant_params["lockstep.min_subscribers"] = [1, 2, 2, 2]
        groups = [group_namespace(g) for g in range(1, scenario.n_groups + 1)]
        topics += [t.resolve(ns) for t in GROUP_TOPICS for ns in groups]
        return bag, plant_params, [t.resolve(ns) for t in GROUP_AXLE_TOPICS for ns in axles] + topics
    topics = [t.resolve(namespace) for t in RECORDED_TOPICS]
    return bag, plant_params, topics


#: bound on waiting for the recorder to write every message the plant published (after the run / on a signal)
DRAIN_TIMEOUT_S = 30.0
DRAIN_TIMEOUT_INTERRUPTED_S = 5.0
#: against an external drive, a feedback older than this goes unanswered (five times the plant's 10 ms
#: watchdog: by then the drive has ramped and left that state), s
EXTERNAL_MAX_FEEDBACK_AGE_S = 0.05


def _wait(graph: RunGraph, until: Callable[[], bool], timeout_s: float, stop: StopSignals | None = None) -> bool:
    """Spin ``graph`` until ``until()`` (True) or ``timeout_s`` / a stop signal (False)."""
    deadline = time.monotonic() + timeout_s
    while not until():
        graph.check_alive()
        if time.monotonic() > deadline or (stop is not None and stop.requested):
            return False
        graph.spin(0.02)
    return True


def _supervise(
    graph: RunGraph, stop: StopSignals, topics: list[str], limit_s: float, lockstep: bool = True
) -> dict[str, Any]:
    """Bring the graph up, run it until the plant is done or a signal comes, take it down in order.

    Returns ``{"interrupted", "error", "published_steps", "drain"}``; the drain is the lossless check: the
    recorder's per-topic counts against the plant's published steps, waited for (bounded) before the
    recorder is stopped.
    """
    mgr = graph.manager
    t0 = time.monotonic()
    error = ""
    fatal = False  # a node died: no drain, the bag is finished with what arrived
    try:
        if mgr.bring_up(lambda: stop.requested):
            _wait(graph, lambda: (graph.report("plant")).get("done") == "true", limit_s, stop)
            if not stop.requested and (graph.report("plant")).get("done") != "true":
                error = f"the run did not finish within {limit_s:.0f} s"
    except TractionError as exc:
        error, fatal = str(exc), True
    expected: dict[str, int] = {}
    drained = True
    try:
        # the drive first: a run still going ramps its torque to zero (every ramp step published and answered)
        mgr.deactivate("plant")
        if not fatal:
            _wait(graph, lambda: (graph.report("plant")).get("done") == "true", 5.0)
            report = graph.report("plant")
            published = int(report.get("published_steps", "0"))
            error = error or (report.get("error") or "")
            expected = expected_counts(published, topics, lockstep=lockstep)
            if not lockstep:  # the answers are counted by their publishers (see expected_counts)
                expected = {t: n for t, n in expected.items() if any(p.matches(t) for p in PLANT_TOPICS)}
            bound = DRAIN_TIMEOUT_INTERRUPTED_S if stop.requested or error else DRAIN_TIMEOUT_S

            def complete() -> bool:
                counts = graph.recorder_counts()
                return all(counts.get(t, 0) >= n for t, n in expected.items())

            drained = _wait(graph, complete, bound)
        for name in AFTER_DRAIN:
            mgr.deactivate_kind(name)
        if not fatal and not lockstep:
            # real time: the controller's and estimator's answers are counted by their publishers; their final
            # diagnostics (no longer active) give the counts, the recorder is drained against them too
            expected.update(
                _published_counts(graph, topics, {TORQUE_COMMAND: "controller", VIRTUAL_SENSORS: "estimator"})
            )
            drained = _wait(graph, complete, bound) and drained
        if not fatal:
            # the monitor's final histograms reach the bag: wait until the recorder's counts stop growing
            last: list[int] = [-1]
            quiet_since = [time.monotonic()]

            def settled() -> bool:
                n = sum(graph.recorder_counts().values())
                if n != last[0]:
                    last[0], quiet_since[0] = n, time.monotonic()
                return time.monotonic() - quiet_since[0] > 0.15

            _wait(graph, settled, 3.0)
    except TractionError as exc:
        error, fatal = error or str(exc), True
    finally:
        mgr.shutdown_all()
    return {
        "interrupted": stop.requested,
        "signal": stop.name,
        "error": error,
        "published_steps": max(expected.values(), default=0),
        "drained": drained,
        "wall_s": time.monotonic() - t0,
    }


def _supervise_external(
    graph: RunGraph, stop: StopSignals, topics: list[str], duration_s: float | None
) -> dict[str, Any]:
    """The control unit of an external drive: bring it up, follow the drive until ``duration_s`` (from the end
    of the bring-up; ``None``: until a signal) or a signal, take it down in order.

    Nothing here paces or counts the drive's steps: the controller stops commanding first (the drive's
    watchdog then ramps its torque to zero, the contract's rule), and the recorder is drained against what the
    controller and estimator answered (every feedback the controller took was recorded, every command and
    estimate it published too). Same return as :func:`_supervise`.
    """
    mgr = graph.manager
    t0 = time.monotonic()
    error = ""
    fatal = False
    try:
        if mgr.bring_up(lambda: stop.requested):
            end = math.inf if duration_s is None else time.monotonic() + duration_s
            _wait(graph, lambda: time.monotonic() >= end, math.inf, stop)
    except TractionError as exc:
        error, fatal = str(exc), True
    drained = True
    expected: dict[str, int] = {}
    try:
        for name in AFTER_DRAIN:
            mgr.deactivate_kind(name)
        if not fatal:
            answers = {TORQUE_COMMAND: "controller", VIRTUAL_SENSORS: "estimator", DRIVE_FEEDBACK: "controller"}
            expected = _published_counts(graph, topics, answers)

            def complete() -> bool:
                counts = graph.recorder_counts()
                return all(counts.get(t, 0) >= n for t, n in expected.items())

            drained = _wait(graph, complete, DRAIN_TIMEOUT_INTERRUPTED_S if stop.requested else DRAIN_TIMEOUT_S)
    except TractionError as exc:
        error, fatal = error or str(exc), True
    finally:
        mgr.shutdown_all()
    return {
        "interrupted": stop.requested,
        "signal": stop.name,
        "error": error,
        "published_steps": 0,
        "expected": expected,
        "drained": drained,
        "wall_s": time.monotonic() - t0,
    }


def _published_counts(graph: RunGraph, topics: list[str], answers: dict[Topic, str]) -> dict[str, int]:
    """What the nodes of ``answers`` (topic -> node) say they published on each of ``topics``, from their final
    diagnostics (waited for until they report ``inactive``, at most 5 s; a node that never does is left out)."""

    def final(name: str) -> bool:
        return graph.report(name).get("lifecycle") == "inactive"

    _wait(graph, lambda: all(final(n) for n in answers.values()), 5.0)
    return {
        t: int(graph.report(n).get("published", "0"))
        for t in topics
        for suffix, n in answers.items()
        if suffix.matches(t) and final(n)
    }


def _run_parameters(
    scenario: Scenario, bag: Path, plant_params: dict[str, Any], topics: list[str], estimator: bool = True
) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, Any]]]:
    """Per node kind: the scenario's parameters (a graph file's ``parameters`` go over them) and the run's own
    (over everything: the bag, what is recorded, the lifecycle left to the run); ``estimator``: the graph has
    one (its drive-train must have a design stage)."""
    from traction_plant.vehicle_node import FROM_VEHICLE

    run = {
        "recorder": {},
        "monitor": {"publish_period_s": 1.0},
        "estimator": {"drivetrain": _drivetrain_name(scenario), **scenario.estimator_parameters} if estimator else {},
        "controller": dict(scenario.controller_parameters),
        "plant": dict(plant_params),
        "vehicle": {
            **{k: v for k, v in plant_params.items() if k not in FROM_VEHICLE},
            **scenario.vehicle_parameters,
        },
    }
    fixed: dict[str, dict[str, Any]] = {kind: {"autostart": False} for kind in run}
    fixed["recorder"].update(output=str(bag.resolve()), topics=list(topics))
    return run, fixed


def _host_summaries(text: str) -> dict[str, dict[str, Any]]:
    """The ``TRACTION_SUMMARY </namespace/node> {json}`` lines of a host process's output, by fully-qualified name."""
    from traction_runtime.spin import SUMMARY_TAG

    out: dict[str, dict[str, Any]] = {}
    for line in text.splitlines():
        if line.startswith(SUMMARY_TAG + " "):
            _, name, payload = line.split(" ", 2)
            try:
                out[name] = dict(json.loads(payload))
            except ValueError:
                continue
    return out


def run_scenario(
    scenario: Scenario,
    out: Path | None = None,
    namespace: str = "",
    realtime: bool = False,
    domain_id: int | None = None,
    timeout_s: float | None = None,
    graph: GraphSpec | None = None,
    duration_s: float | None = None,
    bridge_port: int | None = None,
) -> dict[str, Any]:
    """Run ``scenario`` in the processes of ``graph`` (default ``one_per_node``: one process per node); returns
    the summary (also written next to the bag).

    A process of the graph file that is ``in_run`` (``embedded``: every node) has its nodes here, on one
    executor; every other process is a :mod:`traction_bringup.host` composing its nodes on one executor
    (:class:`~traction_bringup.run_graph.RunGraph`). The nodes start unconfigured (``autostart:=false``) and
    this process manages their lifecycle, by direct transitions or over the ``lifecycle_msgs`` services
    (:mod:`traction_bringup.lifecycle_manager`), in one sequence for every shape (:func:`_supervise`).
    SIGINT / SIGTERM stop the run in order (summary ``interrupted``); every child arms ``PR_SET_PDEATHSIG``,
    so none outlives this process. With ``realtime`` the plant paces the run on its wall-clock timer with
    the watchdog.

    A graph without a plant (``control_unit``) is the control unit of an **external drive**: in real time on
    the caller's ROS domain (``ROS_DOMAIN_ID``, else 0, ROS's default; ``domain_id`` over it), the monitor on
    the virtual sensors, nothing of the simulator recorded (``plant/state``, ``/clock``), for ``duration_s``
    or until a signal (:func:`_supervise_external`).

    With ``bridge_port`` the live Foxglove bridge (``traction bridge``, its own niced process) serves the run
    on ``ws://127.0.0.1:<bridge_port>`` from before the graph starts; the summary's ``bridge`` says what it
    forwarded.
    """
    from rclpy.parameter import Parameter

    graph = graph or load_graph(default_graph(scenario, single_process=False))
    if scenario.n_axles:
        if namespace or realtime:
            raise ScenarioError(
                f"scenario {scenario.name}: a vehicle runs in lockstep with its axles in /axle1../axle"
                f"{scenario.n_axles} (no --namespace, no --realtime)"
            )
        graph = graph.for_vehicle(scenario.n_axles, scenario.n_groups)
        kinds = {n.label: n for _, n in graph.nodes()}
    else:
        kinds = graph.single_axle()  # label = kind
    proc_of = {n.label: p for p, n in graph.nodes()}
    external = graph.external_drive
    if duration_s is not None and not (external and math.isfinite(duration_s) and duration_s > 0):
        raise ScenarioError(
            f"duration {duration_s!r}: a positive duration is for a graph without a plant (an external drive); "
            f"a simulated run lasts its scenario's duration_s ({scenario.duration_s:g} s)"
        )
    bag, plant_params, topic_list = _prepare(scenario, out, namespace)
    if external:
        topic_list = [t for t in topic_list if not (PLANT_STATE.matches(t) or CLOCK.matches(t))]
        plant_params["mode"], realtime = "realtime", True
        if domain_id is None:
            domain_id = int(os.environ.get("ROS_DOMAIN_ID") or 0)
    here = {label for label in kinds if proc_of[label].in_run}
    if here == set(kinds):
        plant_params["lockstep.start_delay_s"] = 0.1  # one process: every reader matched as it is created
    else:
        # the plant waits for the subscribers of its own topics; the recorder must also have matched the
        # controller's drive/torque_command, which DDS discovery between those two processes does not promise
        # within the default 0.3 s on a loaded machine (the recorder would miss the first commands)
        plant_params.setdefault("lockstep.start_delay_s", 1.0)
    if realtime:  # wall-clock pacing with the watchdog (docs/design.md, *Lockstep and real time*)
        plant_params["mode"] = "realtime"
    env = ros_isolation_env(domain_id)
    if external and os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE"):  # a drive on another computer: SUBNET
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]
    work = Path(tempfile.mkdtemp(prefix=f"traction-{scenario.name}-"))
    with_estimator = any(n.kind == "estimator" for _, n in graph.nodes())
    run_params, fixed = _run_parameters(scenario, bag, plant_params, topic_list, with_estimator)
    if external:
        from traction_controller.session import PARAMETERS as CONTROLLER_PARAMETERS

        fixed["monitor"]["source"] = "virtual"
        # a lockstep scenario turns the feedback timeout off (the plant owns the timing); a real drive that
        # goes silent must latch FAULT: the controller's default (a graph file's parameters may still set it)
        run_params["controller"]["feedback_timeout_s"] = CONTROLLER_PARAMETERS["feedback_timeout_s"][0]
        run_params["controller"].setdefault("max_feedback_age_s", EXTERNAL_MAX_FEEDBACK_AGE_S)
    fixed["recorder"]["provenance_file"] = str(_provenance(scenario, graph, run_params, fixed, work))
    local = {
        label: (n, [Parameter(k, value=v) for k, v in node_parameters(n, run_params[n.kind], fixed[n.kind]).items()])
        for label, n in kinds.items()
        if label in here
    }
    procs: dict[str, NodeProcess] = {}
    for proc in graph.processes:
        if not proc.in_run:
            spec = write_spec(work / f"{proc.name}.json", proc, run_params, fixed, namespace, realtime)
            procs[proc.name] = NodeProcess("traction_bringup.host", [str(spec)], env=env, name=proc.name)
    host_of = {label: proc_of[label].name for label in kinds if label not in here}
    prefix = namespace.rstrip("/")
    fqn = {label: f"/{label}" if "/" in label else f"{prefix}/{label}" for label in kinds}
    t0 = time.monotonic()
    limit = timeout_s if timeout_s is not None else 60.0 + 20.0 * scenario.duration_s
    summaries: dict[str, dict[str, Any]] = {}
    run: RunGraph | None = None
    outcome: dict[str, Any] = {"interrupted": False, "signal": "", "error": "", "published_steps": 0, "drained": True}
    lifecycle: list[dict[str, Any]] = []
    warnings: list[str] = []  # the host processes' WARN and ERROR log lines
    bridge = None if bridge_port is None else start_bridge(bridge_port, namespace, env)
    with StopSignals() as stop:
        try:
            for p in procs.values():
                p.start()
            run = RunGraph(local, procs, host_of, namespace, env, t0)
            run.wait_for_services(60.0)
            if external:
                outcome = _supervise_external(run, stop, topic_list, duration_s)
            else:
                outcome = _supervise(run, stop, topic_list, limit, lockstep=not realtime)
            lifecycle = run.manager.as_list()
            summaries = run.local_summaries()
        except TractionError as exc:
            outcome["error"] = str(exc)
            if run is not None:
                lifecycle = run.manager.as_list()
        finally:
            # the drive's process first; a host whose nodes are all shut down exits by itself (after their
            # summary lines): wait for that first, a signal in the middle of its interpreter's exit aborted it
            for name in sorted(procs, key=lambda n: n != host_of.get("plant")):
                procs[name].wait(10.0)
                procs[name].stop()
                text = procs[name].output(tail_chars=1_000_000)
                found = _host_summaries(text)
                warnings += [f"{name}: {line}" for line in text.splitlines() if "[WARN]" in line or "[ERROR]" in line]
                summaries.update({label: found[fqn[label]] for label in kinds if fqn[label] in found})
            for p in procs.values():
                p.close()
            if run is not None:
                run.close()
            bridged = None if bridge is None else stop_bridge(bridge)
        outcome["interrupted"] = stop.requested
        outcome["signal"] = stop.name
    plant = summaries.get("plant", {})
    if not outcome["published_steps"]:
        outcome["published_steps"] = int(plant.get("published_steps") or 0)
    outcome["error"] = outcome["error"] or str(plant.get("error") or "")
    wall_s = time.monotonic() - t0
    mode = _mode(graph, bool(here) and not procs, realtime)
    extra = {} if bridged is None else {"bridge": bridged}
    if external:
        where = {
            "ros_domain_id": int(env["ROS_DOMAIN_ID"]),
            "namespace": namespace or "/",
            "log_warnings": warnings[:100],  # what an integrator looks at first (a QoS mismatch, a FAULT)
        }
        return extra | summarise_external(scenario, bag, wall_s, outcome, summaries, mode, lifecycle, topic_list, where)
    if scenario.n_axles:
        from traction_bringup.vehicle_summary import summarise_vehicle

        return extra | summarise_vehicle(
            scenario, bag, plant_params, wall_s, outcome, summaries, mode, lifecycle, topic_list
        )
    return extra | summarise(scenario, bag, plant_params, wall_s, outcome, summaries, mode, lifecycle, topic_list)


#: bound on the bridge's start-up (its port accepting connections), s
BRIDGE_START_S = 30.0


def start_bridge(port: int, namespace: str, env: dict[str, str]) -> NodeProcess:
    """``traction bridge`` on ``port`` (serving ``namespace``, or everything) in its own niced process, once
    it accepts connections; a bridge that exits first raises :class:`TractionError` with its output."""
    import socket

    args = ["bridge", "--port", str(port)] + (["--namespace", namespace] if namespace else [])
    proc = NodeProcess("traction_bringup.cli", args, env=env, name="bridge").start()
    end = time.monotonic() + BRIDGE_START_S
    while time.monotonic() < end:
        if proc.returncode is not None:
            text = proc.output().strip().splitlines()
            proc.close()
            raise TractionError(f"the bridge did not start (exit {proc.returncode}): {text[-1] if text else ''}")
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
            return proc
        except OSError:
            time.sleep(0.1)
    proc.close()
    raise TractionError(f"the bridge did not listen on port {port} within {BRIDGE_START_S:g} s")


def stop_bridge(proc: NodeProcess) -> dict[str, Any]:
    """Stop the bridge (after the graph: the last messages reached it) and return its exit summary."""
    proc.stop()
    lines = [line for line in proc.output(tail_chars=200_000).splitlines() if line.startswith("{")]
    proc.close()
    try:
        return dict(json.loads(lines[-1])) if lines else {}
    except ValueError:
        return {}


def _provenance(
    scenario: Scenario,
    graph: GraphSpec,
    run_params: dict[str, dict[str, Any]],
    fixed: dict[str, dict[str, Any]],
    work: Path,
) -> Path:
    """The recorder's ``provenance_file`` (:mod:`traction_monitor.provenance`): the scenario, graph and
    drive-train files, every node's parameters as this run sets them (the rest are the nodes' defaults of
    ``version``), the version and the digest of the deciding sources."""
    from traction_bringup import __version__
    from traction_bringup.campaign import code_digest
    from traction_monitor.provenance import SCENARIO, Provenance, write_provenance_file
    from traction_plant.params_io import builtin_path, is_path

    drivetrain = str(scenario.plant_parameters.get("drivetrain", "branched"))
    params = {
        n.label: {"ros__parameters": node_parameters(n, run_params[n.kind], fixed[n.kind])} for _, n in graph.nodes()
    }
    attachments = {
        SCENARIO: scenario.path.read_text(),
        "parameters.yaml": yaml.safe_dump(params, sort_keys=False),
        "drivetrain.yaml": (Path(drivetrain) if is_path(drivetrain) else builtin_path(drivetrain)).read_text(),
    }
    if graph.path is not None:
        attachments["graph.yaml"] = graph.path.read_text()
    if scenario.n_axles:
        from traction_plant.vehicle import VEHICLE_DIR

        name = str(scenario.vehicle_parameters["vehicle"])
        attachments["vehicle.yaml"] = (Path(name) if is_path(name) else VEHICLE_DIR / f"{name}.yaml").read_text()
    for _, n in graph.nodes():
        if n.parameter_file is not None:
            attachments[f"parameter_file.{n.name}.yaml"] = n.parameter_file.read_text()
    metadata = {
        "scenario": scenario.name,
        "graph": graph.name,
        "drivetrain": drivetrain,
        **({"vehicle": str(scenario.vehicle_parameters["vehicle"])} if scenario.n_axles else {}),
        "version": __version__,
        "source_digest": code_digest(),
        "created_utc": f"{datetime.now(UTC):%Y-%m-%dT%H:%M:%SZ}",
    }
    return write_provenance_file(work / "provenance.yaml", Provenance(metadata, attachments))


def _mode(graph: GraphSpec, single_process: bool, realtime: bool) -> str:
    """The summary's name of the run's shape: ``single-process`` (every node in the run), ``processes``
    (``one_per_node``), else ``graph NAME``; ``, realtime`` when paced by the wall clock, ``, external
    drive`` for a graph without a plant."""
    shape = (
        "single-process" if single_process else "processes" if graph.name == "one_per_node" else f"graph {graph.name}"
    )
    if graph.external_drive:
        return f"{shape}, external drive"
    return f"{shape}, realtime" if realtime else shape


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
