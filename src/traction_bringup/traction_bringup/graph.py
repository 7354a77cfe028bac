"""Graph files: which OS processes a run starts and which nodes each one hosts.

A graph file (``traction_bringup/graphs/<name>.yaml``, or any path) describes the
shape of the node graph on a vehicle's computers::

    schema_version: 1
    name: onboard
    description: the drive, the traction control unit, diagnostics beside them
    processes:
      - name: drive               # one OS process ...
        nodes:
          - node: plant           # ... hosting these nodes, composed on one executor
      - name: control_unit
        slice_us: 400             # optional: a short scheduler slice, to preempt the niced processes at once
        nodes: [estimator, controller]   # a bare kind is {node: <kind>}
      - name: diagnostics
        nice: 10                  # scheduling of the whole process (its nodes share one thread)
        policy: idle              # optional: SCHED_IDLE, the CPU only when no other process wants it
        cpu_affinity: [1]         # optional: the CPUs it may run on
        nodes:
          - node: monitor
            parameters: {publish_period_s: 1.0}
          - node: recorder

Keys. A **process**: ``name`` (unique), ``nodes`` (at least one), ``nice``
(0..19: a process may only lower its own priority, no privilege needed),
``policy`` (``normal``, the default, or ``idle``: Linux's ``SCHED_IDLE``, which runs
the process only on CPU time no other process wants and lets any of them preempt it at once; the opposite
of a real-time priority, no privilege needed), ``slice_us`` (100..100000, or 0 for the kernel's default: the
scheduler slice the process asks for, so that it takes a CPU at its wake-up from a longer-sliced process
instead of waiting out that one's slice; its share of the CPU is unchanged, :func:`traction_bringup.host.set_own_slice`;
``normal`` policy only), ``cpu_affinity`` (CPU numbers),
``executor`` (``shared``: one executor for the process's nodes, the default;
``per_node``: each node on its own executor and thread, so that one blocked in a callback delays none of the others),
``in_run`` (true: hosted in the ``traction run`` process itself, managed by
direct calls - the ``embedded`` shape; at most one such process), ``per_axle``
(a vehicle graph: the process once per axle, ``<name>_axle<i>``, its nodes in
``/axle<i>``), ``per_group`` (the same once per inverter group of a vehicle under group axle control,
``<name>_group<g>`` in ``/group<g>``). A **node**:
``node`` (its kind: ``plant``, ``estimator``, ``controller``, ``monitor``,
``recorder``, or ``vehicle``: a locomotive's drives, :mod:`traction_plant.vehicle_node`),
``name`` (default the kind, ``plant`` for a vehicle; unique within its namespace),
``per_axle`` (a vehicle graph: the node once per axle in ``/axle<i>``), ``per_group`` (once per inverter
group in ``/group<g>``: a group-controlled vehicle's control units),
``namespace`` (default: the run's ``--namespace``), ``parameters`` (a
mapping, applied over what the run's scenario sets) and ``parameter_file`` (a
ROS parameter file, relative to the graph file; its values come before
``parameters``). A node's scheduling is its process's.

Errors (:class:`GraphFileError`) name the file, the key and the reason: an
unknown key, a node named twice, a process with no node, an unknown kind.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from traction_contract.errors import ParameterError
from traction_plant.params_io import read_named_yaml

SCHEMA_VERSION = 1
#: node kind -> (module, class) of the managed node
KINDS: dict[str, tuple[str, str]] = {
    "plant": ("traction_plant.node", "PlantNode"),
    "estimator": ("traction_estimator.node", "EstimatorNode"),
    "controller": ("traction_controller.node", "ControllerNode"),
    "monitor": ("traction_monitor.node", "MonitorNode"),
    "recorder": ("traction_monitor.recorder_node", "RecorderNode"),
    "vehicle": ("traction_plant.vehicle_node", "VehiclePlantNode"),
}
#: the kinds of a vehicle graph's axle: one node of each per axle (``per_axle``)
AXLE_KINDS = ("estimator", "controller", "monitor")
TOP_KEYS = {"schema_version", "name", "description", "processes"}
PROCESS_KEYS = {
    "name",
    "nodes",
    "nice",
    "policy",
    "slice_us",
    "cpu_affinity",
    "in_run",
    "executor",
    "per_axle",
    "per_group",
}
#: a process's ``slice_us`` other than 0: what the kernel takes (``sched_setattr(2)``'s runtime), us
SLICE_US_RANGE = (100, 100_000)
#: a process's scheduling policy: ``normal`` (SCHED_OTHER) or ``idle`` (SCHED_IDLE)
POLICIES = ("normal", "idle")
#: ``executor`` of a process: every node on one (``shared``) or each on its own thread (``per_node``)
EXECUTOR_MODES = ("shared", "per_node")
NODE_KEYS = {"node", "name", "namespace", "parameters", "parameter_file", "per_axle", "per_group"}
#: the kinds of a group-controlled vehicle: a controller per inverter group, a monitor per axle (no estimator:
#: one stator voltage system for two machines gets no anti-vibration control, Sec. 2.1.1)
GROUP_KINDS = ("controller",)
GROUP_AXLE_KINDS = ("monitor",)


class GraphFileError(ParameterError):
    """A graph file that cannot be used; the message names the file, the key and the reason."""


@dataclass(frozen=True)
class NodeSpec:
    """One node of a process."""

    kind: str
    name: str
    namespace: str | None = None
    parameters: dict[str, Any] = field(default_factory=dict)
    parameter_file: Path | None = None
    per_axle: bool = False
    per_group: bool = False

    @property
    def label(self) -> str:
        """The node's name in a run: ``controller``, or ``axle2/controller`` for a node placed in ``/axle2``."""
        ns = (self.namespace or "").strip("/")
        return f"{ns}/{self.name}" if ns else self.name

    def node_class(self) -> Any:
        """The managed node class of this kind (imported on demand: rclpy)."""
        import importlib

        module, cls = KINDS[self.kind]
        return getattr(importlib.import_module(module), cls)


@dataclass(frozen=True)
class ProcessSpec:
    """One OS process and the nodes it hosts."""

    name: str
    nodes: tuple[NodeSpec, ...]
    nice: int = 0
    cpu_affinity: tuple[int, ...] = ()
    in_run: bool = False
    executor: str = "shared"
    policy: str = "normal"
    per_axle: bool = False
    per_group: bool = False
    slice_us: int = 0


@dataclass(frozen=True)
class GraphSpec:
    """A validated graph file."""

    name: str
    description: str
    processes: tuple[ProcessSpec, ...]
    path: Path | None = None

    def nodes(self) -> list[tuple[ProcessSpec, NodeSpec]]:
        """Every node with its process, in file order."""
        return [(p, n) for p in self.processes for n in p.nodes]

    def process_of(self, node_name: str) -> ProcessSpec:
        """The process hosting node ``node_name``."""
        for p, n in self.nodes():
            if n.name == node_name:
                return p
        raise KeyError(node_name)

    def single_axle(self) -> dict[str, NodeSpec]:
        """kind -> node, for a graph with exactly one node of every kind in the run's namespace (what
        ``traction run`` drives; the plant may be missing: an external drive, :attr:`external_drive`); otherwise a
        :class:`GraphFileError` says what is missing or doubled."""
        where = str(self.path or self.name)
        out: dict[str, NodeSpec] = {}
        if self.is_vehicle:
            raise GraphFileError(
                f"{where}: a vehicle graph (a vehicle node, per_axle nodes) runs a scenario with a vehicle: key"
            )
        for _, n in self.nodes():
            if n.kind in out:
                raise GraphFileError(
                    f"{where}: traction run drives one axle with one node of each kind, and this graph has "
                    f"two {n.kind} nodes ({out[n.kind].name}, {n.name}); a locomotive is a vehicle graph "
                    f"(vehicle_embedded, vehicle_onboard) with per_axle nodes"
                )
            out[n.kind] = n
        for n in out.values():
            if n.namespace is not None:
                raise GraphFileError(
                    f"{where}: node {n.name}: traction run places every node in its --namespace; "
                    f"namespace {n.namespace!r} is for a multi-axle run"
                )
            if n.name != n.kind:
                raise GraphFileError(
                    f"{where}: node {n.name}: traction run names each node of an axle by its kind ({n.kind})"
                )
        missing = sorted(set(KINDS) - set(out) - {"plant", "vehicle"})
        if missing:
            raise GraphFileError(
                f"{where}: traction run needs every node kind (the plant may be left to an external drive); "
                f"missing: {', '.join(missing)}"
            )
        return out

    @property
    def external_drive(self) -> bool:
        """No plant node: the graph is the control unit of an external drive (``control_unit``), not lockstep."""
        return all(n.kind not in ("plant", "vehicle") for _, n in self.nodes())

    @property
    def is_vehicle(self) -> bool:
        """A locomotive's graph: a ``vehicle`` node, or nodes and processes repeated ``per_axle``."""
        return any(
            n.kind == "vehicle" or n.per_axle or p.per_axle or n.per_group or p.per_group for p, n in self.nodes()
        )

    @property
    def group_control(self) -> bool:
        """A graph for a vehicle under group axle control: nodes or processes repeated ``per_group``."""
        return any(n.per_group or p.per_group for p, n in self.nodes())

    def for_vehicle(self, n_axles: int, n_groups: int = 0) -> GraphSpec:
        """The graph of a vehicle of ``n_axles`` axles (and ``n_groups`` inverter groups under group axle
        control, 0 under individual control): every ``per_axle`` process once per axle (named
        ``<name>_axle<i>``, its nodes in ``/axle<i>``), every ``per_axle`` node of a shared process once per
        axle in ``/axle<i>``, and ``per_group`` alike in ``/group<g>``; checked to hold one vehicle node, one
        recorder and each axle's estimator, controller and monitor exactly once - under group control each
        group's controller and each axle's monitor (a :class:`GraphFileError` says what is missing or doubled)."""
        where = str(self.path or self.name)
        if not self.is_vehicle:
            raise GraphFileError(
                f"{where}: a scenario with a vehicle needs a vehicle graph (vehicle_embedded, vehicle_onboard): "
                "one vehicle node and per_axle control units"
            )
        if self.group_control != bool(n_groups):
            have, use = ("group", "individual") if n_groups else ("individual", "group")
            shapes = (
                "vehicle_group_embedded, vehicle_group_onboard" if n_groups else "vehicle_embedded, vehicle_onboard"
            )
            raise GraphFileError(
                f"{where}: a graph for {use} axle control, and the vehicle has {have} axle control: use {shapes}"
            )

        def places(per_axle: bool, per_group: bool) -> list[str]:
            if per_axle:
                return [f"/axle{i}" for i in range(1, n_axles + 1)]
            return [f"/group{g}" for g in range(1, n_groups + 1)] if per_group else []

        procs: list[ProcessSpec] = []
        for p in self.processes:
            copies = [(ns, f"{p.name}_{ns.strip('/')}") for ns in places(p.per_axle, p.per_group)] or [("", p.name)]
            for place, name in copies:
                nodes: list[NodeSpec] = []
                for n in p.nodes:
                    spots: list[str | None] = [place] if place else [*places(n.per_axle, n.per_group)]
                    for ns in spots or [n.namespace]:
                        nodes.append(NodeSpec(n.kind, n.name, ns, dict(n.parameters), n.parameter_file))
                procs.append(
                    ProcessSpec(
                        name, tuple(nodes), p.nice, p.cpu_affinity, p.in_run, p.executor, p.policy, slice_us=p.slice_us
                    )
                )
        graph = GraphSpec(self.name, self.description, tuple(procs), self.path)
        kinds = [(n.kind, n.namespace or "") for _, n in graph.nodes()]
        want = {("vehicle", ""): 1, ("recorder", ""): 1}
        if n_groups:
            want.update({(k, f"/group{g}"): 1 for k in GROUP_KINDS for g in range(1, n_groups + 1)})
            want.update({(k, f"/axle{i}"): 1 for k in GROUP_AXLE_KINDS for i in range(1, n_axles + 1)})
        else:
            want.update({(k, f"/axle{i}"): 1 for k in AXLE_KINDS for i in range(1, n_axles + 1)})
        for key, count in sorted(want.items()):
            if (got := kinds.count(key)) != count:
                kind, ns = key
                at = f" in {ns}" if ns else ""
                raise GraphFileError(f"{where}: a vehicle of {n_axles} axles needs one {kind} node{at}, got {got}")
        extra = sorted({f"{k} in {ns or '/'}" for k, ns in kinds if (k, ns) not in want})
        if extra:
            raise GraphFileError(f"{where}: nodes a vehicle run does not drive: {', '.join(extra)}")
        return graph


def graph_dir() -> Path:
    """The folder of the shipped graph files."""
    return Path(str(resources.files("traction_bringup") / "graphs"))


def list_graphs() -> list[tuple[str, str]]:
    """``(name, description)`` of every shipped graph file."""
    return [
        (p.stem, str(yaml.safe_load(p.read_text()).get("description", ""))) for p in sorted(graph_dir().glob("*.yaml"))
    ]


def _refuse_unknown(where: str, index: str, raw: dict[str, Any], allowed: set[str]) -> None:
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise GraphFileError(
            f"{where}: {index}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}"
        )


def _node(where: str, raw: Any, index: str, base: Path) -> NodeSpec:
    if isinstance(raw, str):
        raw = {"node": raw}
    if not isinstance(raw, dict):
        raise GraphFileError(f"{where}: {index} must be a node kind or a mapping, got {type(raw).__name__}")
    unknown = sorted(set(raw) - NODE_KEYS)
    if unknown:
        raise GraphFileError(
            f"{where}: {index}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(NODE_KEYS))}"
        )
    kind = raw.get("node")
    if kind not in KINDS:
        raise GraphFileError(f"{where}: {index}.node must be one of {', '.join(KINDS)}, got {kind!r}")
    name = raw.get("name", "plant" if kind == "vehicle" else kind)  # a vehicle's drives are its plant node
    if not (isinstance(name, str) and name.isidentifier()):
        raise GraphFileError(f"{where}: {index}.name must be a ROS node name (letters, digits, _), got {name!r}")
    ns = raw.get("namespace")
    if ns is not None and not (isinstance(ns, str) and (ns == "" or ns.startswith("/"))):
        raise GraphFileError(f"{where}: {index}.namespace must be absolute (/axle1) or empty, got {ns!r}")
    params = raw.get("parameters", {}) or {}
    if not isinstance(params, dict) or not all(isinstance(k, str) for k in params):
        raise GraphFileError(f"{where}: {index}.parameters must be a mapping of parameter names, got {params!r}")
    pfile = raw.get("parameter_file")
    path = None
    if pfile is not None:
        path = (base / str(pfile)).resolve()
        if not path.is_file():
            raise GraphFileError(f"{where}: {index}.parameter_file {pfile!r}: no file {path}")
    per_axle, per_group = _repeated(where, index, raw)
    if (per_axle or per_group) and ns is not None:
        raise GraphFileError(
            f"{where}: {index}: a per_axle or per_group node is placed in /axle<i> or /group<g>; it takes no namespace"
        )
    return NodeSpec(str(kind), name, ns, dict(params), path, per_axle, per_group)


def _repeated(where: str, index: str, raw: dict[str, Any]) -> tuple[bool, bool]:
    """``per_axle`` and ``per_group`` of a node or process: booleans, not both."""
    flags = []
    for key in ("per_axle", "per_group"):
        value = raw.get(key, False)
        if not isinstance(value, bool):
            raise GraphFileError(f"{where}: {index}.{key} must be true or false, got {value!r}")
        flags.append(value)
    if all(flags):
        raise GraphFileError(f"{where}: {index}: per_axle and per_group exclude each other")
    return flags[0], flags[1]


def _process(where: str, raw: Any, index: str, base: Path) -> ProcessSpec:
    if not isinstance(raw, dict):
        raise GraphFileError(f"{where}: {index} must be a mapping, got {type(raw).__name__}")
    _refuse_unknown(where, index, raw, PROCESS_KEYS)
    name = raw.get("name")
    if not (isinstance(name, str) and name.isidentifier()):
        raise GraphFileError(f"{where}: {index}.name must be a name (letters, digits, _), got {name!r}")
    nodes_raw = raw.get("nodes")
    if not isinstance(nodes_raw, list) or not nodes_raw:
        raise GraphFileError(f"{where}: process {name}: nodes must list at least one node, got {nodes_raw!r}")
    nodes = tuple(_node(where, n, f"process {name}.nodes[{i}]", base) for i, n in enumerate(nodes_raw))
    nice = raw.get("nice", 0)
    if not (isinstance(nice, int) and not isinstance(nice, bool) and 0 <= nice <= 19):
        raise GraphFileError(f"{where}: process {name}.nice must be an integer in 0..19, got {nice!r}")
    policy = raw.get("policy", "normal")
    if policy not in POLICIES:
        raise GraphFileError(f"{where}: process {name}.policy must be one of {', '.join(POLICIES)}, got {policy!r}")
    slice_us = raw.get("slice_us", 0)
    if not (
        isinstance(slice_us, int)
        and not isinstance(slice_us, bool)
        and (slice_us == 0 or SLICE_US_RANGE[0] <= slice_us <= SLICE_US_RANGE[1])
    ):
        raise GraphFileError(
            f"{where}: process {name}.slice_us must be 0 or an integer in 100..100000 (us), got {slice_us!r}"
        )
    if slice_us and policy != "normal":
        raise GraphFileError(f"{where}: process {name}: slice_us is for policy normal, not {policy}")
    cpus = raw.get("cpu_affinity", [])
    if not (isinstance(cpus, list) and all(isinstance(c, int) and not isinstance(c, bool) and c >= 0 for c in cpus)):
        raise GraphFileError(f"{where}: process {name}.cpu_affinity must be a list of CPU numbers, got {cpus!r}")
    in_run = raw.get("in_run", False)
    if not isinstance(in_run, bool):
        raise GraphFileError(f"{where}: process {name}.in_run must be true or false, got {in_run!r}")
    executor = raw.get("executor", "shared")
    if executor not in EXECUTOR_MODES:
        raise GraphFileError(
            f"{where}: process {name}.executor must be one of {', '.join(EXECUTOR_MODES)}, got {executor!r}"
        )
    if in_run and executor != "shared":
        raise GraphFileError(f"{where}: process {name}: an in_run process has one shared executor")
    if in_run and (policy != "normal" or slice_us):
        raise GraphFileError(
            f"{where}: process {name}: an in_run process keeps the run's scheduling (policy, slice_us)"
        )
    per_axle, per_group = _repeated(where, f"process {name}", raw)
    if (per_axle or per_group) and in_run:
        raise GraphFileError(
            f"{where}: process {name}: an in_run process is one process; it cannot be per_axle or per_group"
        )
    return ProcessSpec(name, nodes, nice, tuple(cpus), in_run, executor, policy, per_axle, per_group, slice_us)


def load_graph(name_or_path: str | Path) -> GraphSpec:
    """A shipped graph by name (``onboard``) or a graph file by path, validated (module docstring)."""
    path, data = read_named_yaml(name_or_path, graph_dir(), "graph file", GraphFileError)
    where = str(path)
    if not isinstance(data, dict):
        raise GraphFileError(f"{where}: a graph file is a mapping, got {type(data).__name__}")
    unknown = sorted(set(data) - TOP_KEYS)
    if unknown:
        raise GraphFileError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(TOP_KEYS))}")
    if data.get("schema_version") != SCHEMA_VERSION:
        raise GraphFileError(f"{where}: schema_version must be {SCHEMA_VERSION}, got {data.get('schema_version')!r}")
    procs_raw = data.get("processes")
    if not isinstance(procs_raw, list) or not procs_raw:
        raise GraphFileError(f"{where}: processes must list at least one process, got {procs_raw!r}")
    base = path.resolve().parent
    procs = tuple(_process(where, p, f"processes[{i}]", base) for i, p in enumerate(procs_raw))
    seen: dict[str, str] = {}
    for p in procs:
        if p.name in seen:
            raise GraphFileError(f"{where}: process {p.name} is named twice")
        seen[p.name] = p.name
    placed: dict[tuple[str | None, str], str] = {}
    for p in procs:
        for n in p.nodes:
            key = (n.namespace, n.name)
            if key in placed:
                ns = n.namespace if n.namespace is not None else "the run's namespace"
                raise GraphFileError(
                    f"{where}: node {n.name} is named twice in {ns} (processes {placed[key]} and {p.name})"
                )
            placed[key] = p.name
    if sum(p.in_run for p in procs) > 1:
        raise GraphFileError(f"{where}: in_run: at most one process is hosted in the traction run process")
    return GraphSpec(str(data.get("name", path.stem)), str(data.get("description", "")), procs, path)
