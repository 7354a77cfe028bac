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
import signal
import tempfile
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import yaml

from traction_bringup import CLI_ARGS
from traction_bringup.graph import GraphFileError, GraphSpec, load_graph
from traction_bringup.host import node_parameters, write_spec
from traction_bringup.lifecycle_manager import AFTER_DRAIN, LifecycleManager, LocalMember, Member, RemoteMember
from traction_bringup.processes import GraphTimeoutError, NodeProcess, ros_isolation_env
from traction_bringup.scenario import Scenario
from traction_contract import (
    CLOCK,
    DIAGNOSTICS,
    LATCHED_QOS,
    PLANT_STATE,
    PLANT_TOPICS,
    RECORDED_TOPICS,
    RECORDER_STATUS,
    STATUS_QOS,
    TORQUE_COMMAND,
    VIRTUAL_SENSORS,
    convert,
)
from traction_contract.errors import ScenarioError, TractionError
from traction_plant.config import plant_config_from_parameters
from traction_runtime.findings import Level
from traction_runtime.strict_json import dumps as json_dumps
from traction_runtime.supervision import StopSignals, exit_code_for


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
    """A ROS parameter file (keyed ``/**``) of the dotted ``flat`` parameters (tests start nodes with it)."""
    path = directory / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": _nest(flat)}}, sort_keys=False))
    return path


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


def _prepare(scenario: Scenario, out: Path | None, namespace: str) -> tuple[Path, dict[str, Any], list[str]]:
    """Bag path (refusing to overwrite), the plant's parameters for a recorded run, recorded topics."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    bag = Path(out) if out else Path("bags") / f"{scenario.name}-{stamp}.mcap"
    if bag.exists():
        raise TractionError(f"output {bag} already exists")
    plant_params = dict(scenario.plant_parameters)
    # recorder on every plant topic, controller on feedback and speed, estimator on feedback, monitor on the state
    plant_params["lockstep.min_subscribers"] = [1, 3, 2, 2]
    topics = [t.resolve(namespace) for t in RECORDED_TOPICS]
    return bag, plant_params, topics


class _Graph(Protocol):
    """What the supervision loop needs of a running graph, in either shape."""

    manager: LifecycleManager

    def spin(self, timeout_s: float) -> None: ...
    def check_alive(self) -> None: ...
    def report(self, name: str) -> dict[str, str]:
        """The last ``/diagnostics`` values of node ``name`` (plant: ``done``, ``published_steps``, ``error``;
        controller and estimator: ``published``, ``lifecycle``); empty before the first."""
        ...

    def recorder_counts(self) -> dict[str, int]: ...


#: bound on waiting for the recorder to write every message the plant published (after the run / on a signal)
DRAIN_TIMEOUT_S = 30.0
DRAIN_TIMEOUT_INTERRUPTED_S = 5.0


def _wait(graph: _Graph, until: Callable[[], bool], timeout_s: float, stop: StopSignals | None = None) -> bool:
    """Spin ``graph`` until ``until()`` (True) or ``timeout_s`` / a stop signal (False)."""
    deadline = time.monotonic() + timeout_s
    while not until():
        graph.check_alive()
        if time.monotonic() > deadline or (stop is not None and stop.requested):
            return False
        graph.spin(0.02)
    return True


def _expected_counts(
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
        if any(p.matches(t) for p in PLANT_TOPICS):
            out[t] = published_steps
        elif TORQUE_COMMAND.matches(t):
            out[t] = published_steps if commands is None else commands
        elif VIRTUAL_SENSORS.matches(t):
            out[t] = published_steps if virtual_sensors is None else virtual_sensors
    return out


def _supervise(
    graph: _Graph, stop: StopSignals, topics: list[str], limit_s: float, lockstep: bool = True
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
            expected = _expected_counts(published, topics, lockstep=lockstep)
            if not lockstep:  # the answers are counted by their publishers (see _expected_counts)
                expected = {t: n for t, n in expected.items() if any(p.matches(t) for p in PLANT_TOPICS)}
            bound = DRAIN_TIMEOUT_INTERRUPTED_S if stop.requested or error else DRAIN_TIMEOUT_S

            def complete() -> bool:
                counts = graph.recorder_counts()
                return all(counts.get(t, 0) >= n for t, n in expected.items())

            drained = _wait(graph, complete, bound)
        for name in AFTER_DRAIN:
            mgr.deactivate(name)
        if not fatal and not lockstep:
            # real time: the controller's and estimator's answers are counted by their publishers; their final
            # diagnostics (no longer active) give the counts, the recorder is drained against them too
            answers = {TORQUE_COMMAND: "controller", VIRTUAL_SENSORS: "estimator"}

            def final(name: str) -> bool:
                return graph.report(name).get("lifecycle") == "inactive"

            _wait(graph, lambda: all(final(n) for n in answers.values()), 5.0)
            more = {
                t: int(graph.report(n).get("published", "0"))
                for t in topics
                for suffix, n in answers.items()
                if suffix.matches(t) and final(n)
            }
            expected.update(more)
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


class _ProcessesGraph:
    """The graph as OS processes each hosting one or more nodes (a graph file's processes), managed over the
    lifecycle services; ``procs`` by process name, ``host_of`` node -> its process."""

    def __init__(
        self,
        procs: dict[str, NodeProcess],
        host_of: dict[str, str],
        namespace: str,
        env: dict[str, str],
        t0: float,
    ) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.procs = procs
        self.ctx = Context()
        rclpy.init(
            args=CLI_ARGS,
            context=self.ctx,
            domain_id=int(env["ROS_DOMAIN_ID"]),
            signal_handler_options=SignalHandlerOptions.NO,
        )
        self.node = rclpy.create_node("traction_run", namespace=namespace or None, context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self._reports: dict[str, dict[str, str]] = {}
        self._counts: dict[str, int] = {}
        prefix = namespace.rstrip("/")
        names = {f"{prefix}/{n}: {n}": n for n in ("plant", "controller", "estimator")}

        def on_diag(msg: DiagnosticArray) -> None:
            for st in msg.status:
                name = names.get(st.name)
                if name is not None:
                    values = convert.values_of(st)
                    values["error"] = st.message if st.level == DiagnosticStatus.ERROR else ""
                    self._reports[name] = values

        def on_status(msg: DiagnosticStatus) -> None:
            self._counts = convert.recorded_counts(msg)

        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS.name, on_diag, STATUS_QOS)
        self.node.create_subscription(DiagnosticStatus, RECORDER_STATUS.name, on_status, LATCHED_QOS)
        members: dict[str, Member] = {
            name: RemoteMember(name, self.node, self.spin, f"{prefix}/{name}", procs[host].check_alive)
            for name, host in host_of.items()
        }
        self.manager = LifecycleManager(members, t0)

    def wait_for_services(self, timeout_s: float) -> None:
        for m in self.manager.members.values():
            assert isinstance(m, RemoteMember)
            m.wait_for_services(timeout_s)

    def spin(self, timeout_s: float) -> None:
        self.executor.spin_once(timeout_sec=timeout_s)

    def check_alive(self) -> None:
        for name, p in self.procs.items():
            if p.returncode is not None:
                raise GraphTimeoutError(f"process {name} exited with code {p.returncode} during the run:\n{p.output()}")

    def report(self, name: str) -> dict[str, str]:
        return self._reports.get(name, {})

    def recorder_counts(self) -> dict[str, int]:
        return self._counts

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


def _run_parameters(
    scenario: Scenario, bag: Path, plant_params: dict[str, Any], topics: list[str]
) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, Any]]]:
    """Per node kind: the scenario's parameters (a graph file's ``parameters`` go over them) and the run's own
    (over everything: the bag, what is recorded, the lifecycle left to the run)."""
    run = {
        "recorder": {},
        "monitor": {"publish_period_s": 1.0},
        "estimator": {"drivetrain": _drivetrain_name(scenario), **scenario.estimator_parameters},
        "controller": dict(scenario.controller_parameters),
        "plant": dict(plant_params),
    }
    fixed: dict[str, dict[str, Any]] = {kind: {"autostart": False} for kind in run}
    fixed["recorder"].update(output=str(bag.resolve()), topics=list(topics))
    return run, fixed


def _host_summaries(text: str) -> dict[str, dict[str, Any]]:
    """The ``TRACTION_SUMMARY <node> {json}`` lines of a host process's output, by node name."""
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
) -> dict[str, Any]:
    """Run ``scenario`` in the processes of ``graph`` (default ``one_per_node``: one process per node); returns
    the summary (also written next to the bag).

    Every process is a :mod:`traction_bringup.host` composing its nodes on one executor. The nodes start
    unconfigured (``autostart:=false``) and this process manages their lifecycle over the ``lifecycle_msgs``
    services (:mod:`traction_bringup.lifecycle_manager`). SIGINT / SIGTERM stop the run in order (summary
    ``interrupted``); every child arms ``PR_SET_PDEATHSIG``, so none outlives this process.
    """
    graph = graph or load_graph("one_per_node")
    kinds = graph.single_axle()
    if any(p.in_run for p in graph.processes):
        raise GraphFileError(f"{graph.path}: an in_run process is run by run_scenario_single_process")
    bag, plant_params, topic_list = _prepare(scenario, out, namespace)
    # the plant waits for the subscribers of its own topics; the recorder must also have matched the
    # controller's drive/torque_command, which DDS discovery between those two processes does not promise
    # within the default 0.3 s on a loaded machine (the recorder would miss the first commands)
    plant_params.setdefault("lockstep.start_delay_s", 1.0)
    if realtime:  # wall-clock pacing with the watchdog (DESIGN.md section 3)
        plant_params["mode"] = "realtime"
    env = ros_isolation_env(domain_id)
    work = Path(tempfile.mkdtemp(prefix=f"traction-{scenario.name}-"))
    run_params, fixed = _run_parameters(scenario, bag, plant_params, topic_list)
    procs: dict[str, NodeProcess] = {}
    for proc in graph.processes:
        spec = write_spec(work / f"{proc.name}.json", proc, run_params, fixed, namespace)
        procs[proc.name] = NodeProcess("traction_bringup.host", [str(spec)], env=env, name=proc.name)
    host_of = {kind: graph.process_of(n.name).name for kind, n in kinds.items()}
    t0 = time.monotonic()
    limit = timeout_s if timeout_s is not None else 60.0 + 20.0 * scenario.duration_s
    summaries: dict[str, dict[str, Any]] = {}
    pg: _ProcessesGraph | None = None
    outcome: dict[str, Any] = {"interrupted": False, "signal": "", "error": "", "published_steps": 0, "drained": True}
    lifecycle: list[dict[str, Any]] = []
    with StopSignals() as stop:
        try:
            for p in procs.values():
                p.start()
            pg = _ProcessesGraph(procs, host_of, namespace, env, t0)
            pg.wait_for_services(60.0)
            outcome = _supervise(pg, stop, topic_list, limit, lockstep=not realtime)
            lifecycle = pg.manager.as_list()
        except TractionError as exc:
            outcome["error"] = str(exc)
            if pg is not None:
                lifecycle = pg.manager.as_list()
        finally:
            # the drive's process first; a host whose nodes are all shut down exits by itself (after their
            # summary lines): wait for that first, a signal in the middle of its interpreter's exit aborted it
            for name in sorted(procs, key=lambda n: n != host_of["plant"]):
                procs[name].wait(10.0)
                procs[name].stop()
                found = _host_summaries(procs[name].output(tail_chars=1_000_000))
                summaries.update({kind: found[n.name] for kind, n in kinds.items() if n.name in found})
            for p in procs.values():
                p.close()
            if pg is not None:
                pg.close()
        outcome["interrupted"] = stop.requested
        outcome["signal"] = stop.name
    shape = "processes" if graph.name == "one_per_node" else f"graph {graph.name}"
    mode = f"{shape}, realtime" if realtime else shape
    plant = summaries.get("plant", {})
    if not outcome["published_steps"]:
        outcome["published_steps"] = int(plant.get("published_steps") or 0)
    outcome["error"] = outcome["error"] or str(plant.get("error") or "")
    return _summarise(
        scenario, bag, plant_params, time.monotonic() - t0, outcome, summaries, mode, lifecycle, topic_list
    )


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


def _summarise(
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
    from traction_monitor.bag import inspect_bag

    mon, ctrl = summaries.get("monitor", {}), summaries.get("controller", {})
    est, plant = summaries.get("estimator", {}), summaries.get("plant", {})
    interrupted = bool(outcome.get("interrupted"))
    dt_s = float(plant_params.get("dt_s", 1e-3))
    simulated_s = int(plant.get("steps") or 0) * dt_s
    stepping_wall_s = plant.get("stepping_wall_s")
    try:
        info = inspect_bag(bag)
    except TractionError as exc:  # a node died mid-write: say so, and read what is there
        outcome["error"] = outcome.get("error") or f"bag {bag}: {exc}"
        info = inspect_bag(bag, recover=True)
    recorded = {t: v["count"] for t, v in info["topics"].items()}
    if not outcome.get("error") and not interrupted:
        outcome["error"] = _unfinished(plant, dt_s, scenario.duration_s)
    expected = _expected_counts(
        int(outcome.get("published_steps") or 0),
        topics,
        commands=ctrl.get("steps"),
        virtual_sensors=est.get("samples_published"),
        lockstep=plant_params.get("mode") != "realtime",
    )
    lost = {t: n - recorded.get(t, 0) for t, n in expected.items() if n > recorded.get(t, 0)}
    code = _exit_code(outcome, lost)
    status = "interrupted" if interrupted else "failed" if outcome.get("error") else "messages lost" if lost else "ok"
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "figure": scenario.figure,
        "mode": mode,
        "bag": str(bag),
        "status": status,
        "exit_code": code,
        "error": outcome.get("error") or None,
        "interrupted": interrupted,
        "signal": outcome.get("signal") or None,
        "simulated_s": simulated_s,
        "scenario_duration_s": scenario.duration_s,
        "wall_s": wall,
        "realtime_factor": simulated_s / wall if wall > 0 else 0.0,
        # the lockstep loop alone (the plant's first to last step, no start-up or design stage)
        "stepping_wall_s": stepping_wall_s,
        "stepping_realtime_factor": None if not stepping_wall_s else simulated_s / stepping_wall_s,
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


def _overrides(flat: dict[str, Any]) -> list[Any]:
    from rclpy.parameter import Parameter

    return [Parameter(k, value=v) for k, v in flat.items()]


class _EmbeddedGraph:
    """The graph's nodes on one executor in this process, managed by direct transitions."""

    def __init__(self, nodes: dict[str, Any], executor: Any, t0: float) -> None:
        from traction_runtime.spin import spin_for  # rclpy: imported with the graph, not with the CLI

        self.nodes = nodes
        self.executor = executor
        self.manager = LifecycleManager({n: LocalMember(n, node) for n, node in nodes.items()}, t0)
        self._spin_for = spin_for

    def spin(self, timeout_s: float) -> None:
        # the whole timeout: every callback due in it runs; the supervisor's checks come between two spins,
        # not between two callbacks (one spin_once per callback had them read the plant's health ten
        # times a step, a fifth of the embedded loop)
        self._spin_for(self.executor, timeout_s)

    def check_alive(self) -> None:
        return None

    def report(self, name: str) -> dict[str, str]:
        # what the node's /diagnostics status says (the processes shape reads the same from DDS)
        node = self.nodes[name]
        findings = node.health()
        if not findings:
            return {}
        f = findings[0]
        values = {k: str(v) for k, v in f.values.items()}
        values["lifecycle"] = "active" if node.active else "inactive"
        values["error"] = f.message if f.level >= Level.ERROR else ""
        return values

    def recorder_counts(self) -> dict[str, int]:
        recording = self.nodes["recorder"].session
        return {} if recording is None else dict(recording.bag.counts)


def run_scenario_single_process(
    scenario: Scenario,
    out: Path | None = None,
    namespace: str = "",
    domain_id: int | None = None,
    realtime: bool = False,
    graph: GraphSpec | None = None,
) -> dict[str, Any]:
    """All nodes in this process on one executor (a graph file whose one process is ``in_run``, default
    ``embedded``; its nodes' ``parameters`` go over the scenario's) (the embedded default; ``EventsExecutor`` unless
    ``$TRACTION_EXECUTOR`` says ``single``, :func:`traction_runtime.executor.make_executor`), managed through
    the same lifecycle sequence as the processes shape (:func:`_supervise`).

    With ``realtime`` the plant paces the run on its 1 kHz wall-clock timer with the watchdog, as in the
    processes shape; the EventsExecutor keeps that pace with room to spare (lockstep loop at 2.3-2.6x real
    time here), the SingleThreadedExecutor does not (0.5x: the watchdog ramps the torque down)."""
    import os

    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    from traction_controller.node import ControllerNode
    from traction_estimator.node import EstimatorNode
    from traction_monitor.node import MonitorNode
    from traction_monitor.recorder_node import RecorderNode
    from traction_plant.node import PlantNode
    from traction_runtime.executor import make_executor

    bag, plant_params, topics = _prepare(scenario, out, namespace)
    plant_params["lockstep.start_delay_s"] = 0.1
    if realtime:
        plant_params["mode"] = "realtime"
    env = ros_isolation_env(domain_id)
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = env["ROS_AUTOMATIC_DISCOVERY_RANGE"]
    ctx = Context()
    rclpy.init(args=CLI_ARGS, context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    ns = namespace or None
    t0 = time.monotonic()
    nodes: dict[str, Any] = {}
    summaries: dict[str, dict[str, Any]] = {}
    outcome: dict[str, Any] = {"interrupted": False, "signal": "", "error": "", "published_steps": 0, "drained": True}
    lifecycle: list[dict[str, Any]] = []
    graph = graph or load_graph("embedded")
    kinds = graph.single_axle()
    run_params, fixed = _run_parameters(scenario, bag, plant_params, topics)
    classes = {
        "recorder": RecorderNode,
        "monitor": MonitorNode,
        "controller": ControllerNode,
        "estimator": EstimatorNode,
        "plant": PlantNode,
    }
    with StopSignals() as stop:
        try:
            for kind, cls in classes.items():  # construction order: the plant (the time owner) last
                spec = kinds[kind]
                cli = ["--ros-args", "--params-file", str(spec.parameter_file)] if spec.parameter_file else None
                flat = node_parameters(spec, run_params[kind], fixed[kind])
                nodes[kind] = cls(context=ctx, namespace=ns, parameter_overrides=_overrides(flat), cli_args=cli)
            executor = make_executor(context=ctx)
            for n in nodes.values():
                executor.add_node(n)
            embedded = _EmbeddedGraph(nodes, executor, t0)
            outcome = _supervise(embedded, stop, topics, 60.0 + 20.0 * scenario.duration_s, lockstep=not realtime)
            lifecycle = embedded.manager.as_list()
            summaries = {
                "monitor": nodes["monitor"].summary() if nodes["monitor"].session is not None else {},
                "controller": nodes["controller"].summary(),
                "estimator": nodes["estimator"].summary(),
                "plant": nodes["plant"].summary(),
            }
        finally:
            for n in nodes.values():
                if isinstance(n, RecorderNode):
                    n.at_exit()  # the bag finished
                n.destroy_node()
            rclpy.try_shutdown(context=ctx)
        outcome["interrupted"] = stop.requested
        outcome["signal"] = stop.name
    mode = "single-process, realtime" if realtime else "single-process"
    return _summarise(scenario, bag, plant_params, time.monotonic() - t0, outcome, summaries, mode, lifecycle, topics)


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
    status = s["status"]
    if s["interrupted"]:
        status = f"interrupted by {s['signal']} at {s['simulated_s']:.3f} s of {s['scenario_duration_s']:g} s"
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
