"""The running graph of one ``traction run``, whatever its shape: the nodes hosted in the run's own process
and the host processes of the others, behind one interface the supervisor (:mod:`traction_bringup.run`)
drives.

A graph file's process with ``in_run: true`` (the ``embedded`` shape) has its nodes built here, on one
executor in this process, managed by direct transitions (:class:`~traction_bringup.lifecycle_manager.LocalMember`);
every other process is a :mod:`traction_bringup.host` child whose nodes are managed over their
``lifecycle_msgs`` services (:class:`~traction_bringup.lifecycle_manager.RemoteMember`) by this process's
``traction_run`` node, which also reads their ``/diagnostics`` and the recorder's ``recorder/status``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from traction_bringup import CLI_ARGS
from traction_bringup.graph import NodeSpec
from traction_bringup.lifecycle_manager import LifecycleManager, LocalMember, Member, RemoteMember, kind_of
from traction_bringup.processes import GraphTimeoutError, NodeProcess
from traction_contract import DIAGNOSTICS, LATCHED_QOS, RECORDER_STATUS, STATUS_QOS, convert
from traction_runtime.findings import Level

#: the order the run's own nodes are built in: the plant, the owner of time, last
LOCAL_ORDER = ("recorder", "monitor", "controller", "estimator", "plant")


def _local_order(label: str) -> tuple[int, str]:
    return LOCAL_ORDER.index(kind_of(label)), label


class RunGraph:
    """The nodes of one axle or of a vehicle, ``local`` ones (label -> its node spec and parameters) in this
    process and the others in ``procs`` (``host_of``: label -> process name), on ``env``'s ROS domain. A label is
    the node's kind for one axle (its nodes in ``namespace``), ``axle<i>/<kind>`` for a vehicle's axle
    (:attr:`~traction_bringup.graph.NodeSpec.label`).

    The run's own nodes share one executor with the supervisor's node (``$TRACTION_EXECUTOR``, by default
    rclpy's ``EventsExecutor``, :func:`traction_runtime.executor.make_executor`), turned for the whole of
    each :meth:`spin` so that the supervisor's checks come between two spins, not between two callbacks;
    with no node of its own the run spins its ``traction_run`` node on a ``SingleThreadedExecutor``, one
    callback at a time.
    """

    def __init__(
        self,
        local: Mapping[str, tuple[NodeSpec, list[Any]]],
        procs: Mapping[str, NodeProcess],
        host_of: Mapping[str, str],
        namespace: str,
        env: Mapping[str, str],
        t0: float,
    ) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        from traction_runtime.executor import make_executor
        from traction_runtime.spin import spin_for

        # the run's own nodes discover as its children do: the same domain, localhost only
        for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
            os.environ[key] = env[key]
        self.procs = dict(procs)
        self.ctx = Context()
        rclpy.init(args=CLI_ARGS, context=self.ctx, signal_handler_options=SignalHandlerOptions.NO)
        ns = namespace or None
        self.nodes: dict[str, Any] = {}
        try:
            for label in sorted(local, key=_local_order):
                spec, overrides = local[label]
                cli = ["--ros-args", "--params-file", str(spec.parameter_file)] if spec.parameter_file else None
                cls = spec.node_class()
                where = spec.namespace if spec.namespace is not None else ns
                self.nodes[label] = cls(context=self.ctx, namespace=where, parameter_overrides=overrides, cli_args=cli)
        except BaseException:
            for node in self.nodes.values():
                node.destroy_node()
            rclpy.try_shutdown(context=self.ctx)
            raise
        self.executor = make_executor(context=self.ctx) if self.nodes else SingleThreadedExecutor(context=self.ctx)
        for node in self.nodes.values():
            self.executor.add_node(node)
        self._spin_for = spin_for
        self._reports: dict[str, dict[str, str]] = {}
        self._counts: dict[str, int] = {}
        members: dict[str, Member] = {label: LocalMember(label, node) for label, node in self.nodes.items()}
        self.node: Any = None
        if self.procs:
            self.node = rclpy.create_node("traction_run", namespace=ns, context=self.ctx)
            self.executor.add_node(self.node)
            prefix = namespace.rstrip("/")
            fqn = {label: f"/{label}" if "/" in label else f"{prefix}/{label}" for label in host_of}
            self._follow_diagnostics(fqn)
            for label, host in host_of.items():
                members[label] = RemoteMember(label, self.node, self.spin, fqn[label], self.procs[host].check_alive)
        self.manager = LifecycleManager(members, t0)

    def _follow_diagnostics(self, fqn: Mapping[str, str]) -> None:
        """What the other processes' nodes report (``fqn``: label -> fully-qualified node name): their
        ``/diagnostics``, the recorder's counts."""
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

        reporting = ("plant", "controller", "estimator")
        names = {f"{name}: {kind_of(label)}": label for label, name in fqn.items() if kind_of(label) in reporting}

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

    def wait_for_services(self, timeout_s: float) -> None:
        """Until every node in another process offers its lifecycle services (bounded)."""
        for m in self.manager.members.values():
            if isinstance(m, RemoteMember):
                m.wait_for_services(timeout_s)

    def spin(self, timeout_s: float) -> None:
        """Let the graph work for up to ``timeout_s``."""
        if self.nodes:
            self._spin_for(self.executor, timeout_s)
        else:
            self.executor.spin_once(timeout_sec=timeout_s)

    def check_alive(self) -> None:
        """Raise :class:`GraphTimeoutError` with its output if a host process has exited during the run."""
        for name, p in self.procs.items():
            if p.returncode is not None:
                raise GraphTimeoutError(f"process {name} exited with code {p.returncode} during the run:\n{p.output()}")

    def report(self, name: str) -> dict[str, str]:
        """What node ``name``'s ``/diagnostics`` status says (plant: ``done``, ``published_steps``, ``error``;
        controller and estimator: ``published``, ``lifecycle``; empty before the first): read from the node
        itself when it is the run's own, else as the last status that reached this process."""
        node = self.nodes.get(name)
        if node is None:
            return self._reports.get(name, {})
        findings = node.health()
        if not findings:
            return {}
        f = findings[0]
        values = {k: str(v) for k, v in f.values.items()}
        values["lifecycle"] = "active" if node.active else "inactive"
        values["error"] = f.message if f.level >= Level.ERROR else ""
        return values

    def recorder_counts(self) -> dict[str, int]:
        """Messages the recorder has written, per topic."""
        recorder = self.nodes.get("recorder")
        if recorder is None:
            return self._counts
        return {} if recorder.session is None else dict(recorder.session.bag.counts)

    def local_summaries(self) -> dict[str, dict[str, Any]]:
        """The run's own nodes' summaries (a monitor never configured has none)."""
        out: dict[str, dict[str, Any]] = {}
        for label, node in self.nodes.items():
            kind = kind_of(label)
            if kind in ("monitor", "controller", "estimator", "plant"):
                out[label] = node.summary() if (kind != "monitor" or node.session is not None) else {}
        return out

    def close(self) -> None:
        """Finish the run's own recorder's bag, destroy every node of this process, end its ROS context."""
        import rclpy

        if not self.nodes:
            self.executor.shutdown()
        for label, node in self.nodes.items():
            if kind_of(label) == "recorder":
                node.at_exit()  # the bag finished
            node.destroy_node()
        if self.node is not None:
            self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
