"""One process of a graph file: several managed nodes composed on one executor.

``python -m traction_bringup.host SPEC.json`` is what ``traction run --graph``
starts for every process that is not hosted in the run itself. ``SPEC.json``
(written by :func:`write_spec`) names the process, its scheduling and its nodes::

    {"process": "control_unit", "nice": 0, "policy": "normal", "slice_us": 400, "cpu_affinity": [],
     "executor": "shared", "realtime": false,
     "nodes": [{"kind": "estimator", "name": "estimator", "namespace": "/axle1",
                "parameters": {...}, "parameter_file": null}, ...]}

The process lowers its priority by ``nice`` (no privilege needed), asks for a
short scheduler slice (``slice_us``, :func:`set_own_slice`) and pins itself to
``cpu_affinity`` before rclpy starts, then hosts the nodes with
:func:`traction_runtime.spin.spin_composed`: one executor, the lifecycle of
each node driven from outside over its ``lifecycle_msgs`` services, one
``TRACTION_SUMMARY </namespace/node> {json}`` line per node at exit. A node's parameters:
its ``parameter_file`` (a ROS parameter file) first, ``parameters`` over it.
"""

from __future__ import annotations

import ctypes
import json
import os
import struct
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from traction_bringup.graph import KINDS, POLICIES, SLICE_US_RANGE, GraphFileError, NodeSpec, ProcessSpec


def node_parameters(node: NodeSpec, scenario: dict[str, Any], fixed: dict[str, Any]) -> dict[str, Any]:
    """A node's parameters, lowest precedence first: the scenario's, the graph file's ``parameters``, the
    run's own (``fixed``: the lifecycle left to the run, the recorder's bag); the ``parameter_file`` lies below
    all of them (node-local ``--params-file``, overridden by these)."""
    return {**scenario, **node.parameters, **fixed}


def write_spec(
    path: Path,
    process: ProcessSpec,
    scenario: dict[str, dict[str, Any]],
    fixed: dict[str, dict[str, Any]],
    namespace: str,
    realtime: bool = False,
) -> Path:
    """The host's spec for ``process``: each node's :func:`node_parameters` (``scenario`` and ``fixed`` by
    node kind), in ``namespace`` unless the graph file places the node itself; ``realtime``: a run paced by the
    wall clock (:func:`apply_scheduling`)."""
    nodes = [
        {
            "kind": n.kind,
            "name": n.name,
            "namespace": n.namespace if n.namespace is not None else namespace,
            "parameters": node_parameters(n, scenario.get(n.kind, {}), fixed.get(n.kind, {})),
            "parameter_file": str(n.parameter_file) if n.parameter_file else None,
        }
        for n in process.nodes
    ]
    spec = {
        "process": process.name,
        "nice": process.nice,
        "policy": process.policy,
        "slice_us": process.slice_us,
        "cpu_affinity": list(process.cpu_affinity),
        "executor": process.executor,
        "realtime": realtime,
        "nodes": nodes,
    }
    path.write_text(json.dumps(spec, indent=1))
    return path


#: where Linux shows and sets the nice value of this process's autogroup (``CONFIG_SCHED_AUTOGROUP``, sched(7))
AUTOGROUP = Path("/proc/self/autogroup")


def autogroup_nice() -> int | None:
    """This process's autogroup nice value (``/proc/self/autogroup`` reads ``/autogroup-<id> nice <n>``);
    ``None`` without autogroups (no file) or outside any (init's default group, a cgroup of its own: empty)."""
    if not AUTOGROUP.exists():
        return None
    shown = AUTOGROUP.read_text()
    return int(shown.split("nice", 1)[1]) if "nice" in shown else None


def renice_own_autogroup(nice: int) -> bool:
    """Lower the priority of this process's autogroup by ``nice`` too, if the process leads a session of its own;
    returns whether it did.

    With autogroups on (``/proc/sys/kernel/sched_autogroup_enabled``), the kernel shares the CPU between sessions
    first and by nice value only within one. A graph's process starts a session of its own (``setsid``: a
    Ctrl-C to the terminal reaches the supervisor only), so it is alone in its autogroup, where its own nice
    value weighs against nothing: a niced diagnostics process took as much CPU as the control unit beside it.
    The autogroup's nice value (sched(7)) is what weighs between the sessions. A process in a session it does
    not lead (a shell's) leaves that session's value alone. Without autogroups the file is absent; it is empty
    for a process outside any autogroup (init's default group, or a cgroup of its own), which is left alone."""
    if os.getsid(0) != os.getpid():
        return False
    try:
        current = autogroup_nice()
        if current is None:
            return False
        AUTOGROUP.write_text(str(min(19, current + nice)))
    except (OSError, ValueError):  # a kernel or container that refuses: the process's own nice stands
        return False
    return True


#: ``sched_setattr(2)``'s system call number by machine (glibc has no wrapper for it)
SCHED_SETATTR = {"x86_64": 314, "aarch64": 274}
#: ``struct sched_attr`` (its first version, 56 bytes): size, policy, flags, nice, priority, runtime, deadline,
#: period (ns), utilisation clamps
SCHED_ATTR = struct.Struct("IIQiIQQQII")
#: where Linux shows a thread's scheduler entity, its ``se.slice`` (ns) among it (``CONFIG_SCHED_DEBUG``)
SCHED_FILE = "/proc/self/task/{tid}/sched"


def own_slice_ns(tid: int = 0) -> int | None:
    """The scheduler slice of thread ``tid`` (0: the calling one), ns, as ``/proc`` shows it; ``None`` where the
    kernel shows none (no ``CONFIG_SCHED_DEBUG``, or no ``se.slice``: a kernel before EEVDF)."""
    path = Path(SCHED_FILE.format(tid=tid or threading.get_native_id()))
    try:
        lines = path.read_text().splitlines()
    except OSError:
        return None
    return next((int(x.split(":")[1]) for x in lines if x.split(":")[0].strip() == "se.slice"), None)


def set_own_slice(slice_us: int) -> int | None:
    """Ask for a scheduler slice of ``slice_us`` for the calling thread and every thread and process it starts
    after (they inherit it); returns the slice the kernel then shows (:func:`own_slice_ns`), ns.

    Linux's EEVDF scheduler (6.6 on) lets the task on a CPU run to the end of its slice before a task that
    wakes may take the CPU, whatever their nice values. The default slice is 0.7 ms times 1 + log2 of the
    CPUs: 1.4 ms on two, as ``se.slice`` shows. From 6.12 a task that asks for a shorter slice
    (``sched_setattr(2)``'s ``sched_runtime`` under ``SCHED_OTHER``, 0.1 to 100 ms) preempts a longer-sliced
    one at its wake-up. A control unit that answers each 1 ms step in 0.1-0.4 ms of CPU would otherwise wait
    behind a niced estimator's or recorder's slice for up to 1.4 ms a hop. A slice shorter than the bursts
    the task runs gets it preempted inside them once the slice is spent: choose one that covers a callback
    (0.4 ms for the control unit). The slice changes when a task runs, never its share of the CPU: not a
    real-time priority, nothing starves, no privilege needed. The nice value is kept. An older kernel
    accepts the call and ignores the runtime; what it shows tells (``None`` where it shows nothing)."""
    if not SLICE_US_RANGE[0] <= slice_us <= SLICE_US_RANGE[1]:
        raise GraphFileError(f"slice_us {slice_us}: the kernel takes 100..100000 us")
    number = SCHED_SETATTR.get(os.uname().machine)
    if number is None:
        raise GraphFileError(f"slice_us {slice_us}: sched_setattr is not known on {os.uname().machine}")
    attr = ctypes.create_string_buffer(
        SCHED_ATTR.pack(SCHED_ATTR.size, os.SCHED_OTHER, 0, os.nice(0), 0, slice_us * 1000, 0, 0, 0, 0),
        SCHED_ATTR.size,
    )
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.syscall(number, 0, attr, 0) != 0:
        errno = ctypes.get_errno()
        raise GraphFileError(f"slice_us {slice_us}: sched_setattr refused: {os.strerror(errno)}")
    return own_slice_ns()


def apply_scheduling(
    nice: int, cpu_affinity: list[int], policy: str = "normal", realtime: bool = False, slice_us: int = 0
) -> None:
    """Lower this process's priority by ``nice`` (with ``policy`` ``idle``: to ``SCHED_IDLE``) and pin it to
    ``cpu_affinity`` (a CPU this machine lacks is refused by name); under ``normal`` a ``slice_us`` other than
    0 asks for that scheduler slice (:func:`set_own_slice`). In a ``realtime`` run its autogroup too
    (:func:`renice_own_autogroup`), where the loop must not wait for a niced process; a lockstep run waits for
    nobody but the controller, and a niced recorder that really yields missed state changes on the latched
    ``controller/status`` (depth 1: a later status replaced the change before the recorder took it). Before
    rclpy starts: the threads it creates (the middleware's) inherit all of it."""
    if cpu_affinity:
        available = os.sched_getaffinity(0)
        missing = sorted(set(cpu_affinity) - available)
        if missing:
            raise GraphFileError(
                f"cpu_affinity {cpu_affinity}: CPU(s) {missing} not available here ({sorted(available)})"
            )
        os.sched_setaffinity(0, set(cpu_affinity))
    if nice:
        os.nice(nice)
        if realtime:
            renice_own_autogroup(nice)
    if policy == "idle":
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    elif policy not in POLICIES:
        raise GraphFileError(f"policy {policy!r}: not one of {', '.join(POLICIES)}")
    elif slice_us:
        set_own_slice(slice_us)


def node_factory(node: dict[str, Any]) -> Callable[[], Any]:
    """A factory of one node of the spec (its class by kind, namespace, name, parameters)."""
    from rclpy.parameter import Parameter

    spec = NodeSpec(node["kind"], node["name"])
    if spec.kind not in KINDS:
        raise GraphFileError(f"host spec: unknown node kind {spec.kind!r}")
    cls = spec.node_class()
    cli = ["--ros-args", "-r", f"__node:={spec.name}"]
    if node.get("parameter_file"):
        cli += ["--params-file", str(node["parameter_file"])]
    overrides = [Parameter(k, value=v) for k, v in node.get("parameters", {}).items()]
    ns = node.get("namespace") or None
    return lambda: cls(namespace=ns, parameter_overrides=overrides, cli_args=cli)


def main(argv: list[str] | None = None) -> int:
    """Entry point: ``python -m traction_bringup.host SPEC.json``."""
    from traction_runtime.spin import spin_composed

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m traction_bringup.host SPEC.json", file=sys.stderr)
        return 2
    spec = json.loads(Path(args[0]).read_text())
    label = f"host {spec['process']}"
    try:
        nice, cpus, policy = int(spec.get("nice", 0)), list(spec.get("cpu_affinity", [])), spec.get("policy", "normal")
        slice_us = int(spec.get("slice_us", 0))
        apply_scheduling(nice, cpus, policy, bool(spec.get("realtime", False)), slice_us)
        factories = [node_factory(n) for n in spec["nodes"]]
    except GraphFileError as exc:
        print(f"{label}: error: {exc}", file=sys.stderr)
        return 2
    per_node = spec.get("executor", "shared") == "per_node"
    return spin_composed(factories, label, ["traction_host"], tagged=True, executor_per_node=per_node)


if __name__ == "__main__":
    sys.exit(main())
