"""Spinning managed nodes: a node process's ``main()``, composition on executors, delivery at shutdown."""

from __future__ import annotations

import signal
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from traction_contract.errors import TractionError
from traction_runtime.executor import make_executor
from traction_runtime.lifecycle import SUCCESS, ManagedNode, N
from traction_runtime.strict_json import dumps as json_dumps
from traction_runtime.supervision import StopSignals, die_with_parent

#: bound on taking the messages already queued after a stop signal (:meth:`ManagedNode.draining`)
DRAIN_S = 3.0
#: how long a node that finished by itself waits for its readers to acknowledge its last messages, s
DELIVER_S = 10.0


def spin_managed(
    factory: Callable[[], N],
    label: str,
    args: Sequence[str] | None = None,
    signal_exit_code: bool = False,
) -> int:
    """``main()`` of a managed node process; returns the exit code.

    With ``signal_exit_code`` a stop by SIGINT / SIGTERM exits 130 / 143 (a command such as
    ``traction record``); a node process of a graph exits 0 after a clean stop.

    Arms the parent-death signal (:func:`traction_runtime.supervision.die_with_parent`),
    starts the node, configures and activates it if ``autostart`` is set, and spins
    in ``spin_once`` steps (the EventsExecutor's ``spin()`` never returns to Python).
    SIGINT / SIGTERM, a ``shutdown`` transition, or (with ``autostart``) leaving
    *active* on its own end the loop; the node is then shut down (deactivate,
    cleanup: a recorder finishes its bag), its JSON summary printed as the last
    stdout line. A configure that fails exits 2 with the reason.
    """
    return spin_composed([factory], label, args, signal_exit_code)


#: prefix of a composed process's per-node summary line: ``TRACTION_SUMMARY <fully-qualified node> {json}``
SUMMARY_TAG = "TRACTION_SUMMARY"


def spin_for(executor: Any, timeout_s: float) -> None:
    """Turn ``executor`` for ``timeout_s``: every callback due in that time runs, one ``spin_once`` each, with
    nothing but the clock read between two: a caller checks its own conditions (the lifecycle states of
    every node, the plant's health) once per ``timeout_s``, not after every ``spin_once``, where they would
    cost as much per step as a node's work. (``spin_until_future_complete`` with a timeout is no
    replacement: the EventsExecutor's keeps going while events come, a lockstep run never gives it a pause.)"""
    end = time.monotonic() + timeout_s
    remaining = timeout_s
    while remaining > 0.0:
        executor.spin_once(timeout_sec=remaining)
        remaining = end - time.monotonic()


class _Spinner:
    """The executors of a composed process: one shared by every node (``spin`` turns it in this thread), or one
    per node, each turned by its own thread (``spin`` only waits): a node that blocks in a callback - a
    monitor slowed on purpose - then delays no other node of the process (the lossless recorder beside it)."""

    def __init__(self, nodes: Sequence[ManagedNode[Any]], per_node: bool) -> None:
        import threading

        self.per_node = per_node
        self.context = nodes[0].context if nodes else None
        self.executors = [make_executor(context=self.context) for _ in (nodes if per_node else nodes[:1])]
        for i, node in enumerate(nodes):
            self.executors[i if per_node else 0].add_node(node)
        self._halt = threading.Event()
        self._threads = [
            threading.Thread(target=self._turn, args=(ex,), name=f"executor-{n.get_name()}", daemon=True)
            for ex, n in zip(self.executors, nodes, strict=False)
            if per_node
        ]
        for t in self._threads:
            t.start()

    def _turn(self, executor: Any) -> None:
        while not self._halt.is_set() and rclpy.ok(context=self.context):
            spin_for(executor, 0.05)

    def spin(self, timeout_s: float) -> None:
        """Let the nodes work for ``timeout_s`` (every callback due in that time runs)."""
        if self.per_node:
            self._halt.wait(timeout_s)
        else:
            spin_for(self.executors[0], timeout_s)

    def halt(self) -> None:
        """Stop the executor threads (transitions and exit then run in this thread alone)."""
        self._halt.set()
        for t in self._threads:
            t.join(timeout=5.0)


def unacknowledged(nodes: Iterable[ManagedNode[Any]]) -> dict[str, list[str]]:
    """Per node, the topics of its publishers whose messages some matched reliable reader has not acknowledged
    yet (``wait_for_all_acked`` with a zero timeout: a check, not a wait; best-effort writers count as done)."""
    zero = Duration(seconds=0)
    found: dict[str, list[str]] = {}
    for node in nodes:
        if topics := sorted(p.topic_name for p in node.publishers if not p.wait_for_all_acked(zero)):
            found[node.get_name()] = topics
    return found


def deliver(
    nodes: Sequence[ManagedNode[Any]], spinner: _Spinner, timeout_s: float, stop: Callable[[], bool]
) -> dict[str, list[str]]:
    """Spin ``nodes`` for at least 0.3 s (a service answer on its way out) and on until every message they
    published is acknowledged by every matched reader, at most ``timeout_s`` or until ``stop()``; returns what
    is still unacknowledged then (:func:`unacknowledged`)."""
    start = time.monotonic()
    while True:
        spinner.spin(0.02)
        elapsed = time.monotonic() - start
        if stop() or elapsed >= timeout_s:
            return unacknowledged(nodes)
        if elapsed >= 0.3 and not (unacked := unacknowledged(nodes)):
            return unacked


def spin_composed(
    factories: Sequence[Callable[[], ManagedNode[Any]]],
    label: str,
    args: Sequence[str] | None = None,
    signal_exit_code: bool = False,
    tagged: bool = False,
    executor_per_node: bool = False,
) -> int:
    """Host several managed nodes in this process (composition, the onboard shape) with the life of
    :func:`spin_managed`: the loop ends on SIGINT / SIGTERM, when every node is finalized, or (with
    ``autostart``) when an autostarted node leaves *active* on its own; then every node still alive is shut
    down and its summary printed - with ``tagged`` as ``TRACTION_SUMMARY <fully-qualified name> {json}`` lines (one per
    node, :data:`SUMMARY_TAG`), else the bare JSON of a single node as the last stdout line. The nodes share
    one executor, or with ``executor_per_node`` each has its own in its own thread (:class:`_Spinner`)."""
    die_with_parent()
    rclpy.init(args=list(args) if args is not None else None, signal_handler_options=SignalHandlerOptions.NO)
    nodes: list[ManagedNode[Any]] = []
    spinner: _Spinner | None = None
    code = 0
    with StopSignals() as stop:
        try:
            for factory in factories:
                nodes.append(factory())
            was_active = False
            for node in nodes:
                if node.autostart and node.trigger_configure() != SUCCESS:
                    print(f"{label}: error: {node.last_error or 'configure failed'}", file=sys.stderr)
                    return 2
            for node in nodes:
                if node.autostart:
                    node.trigger_activate()
            spinner = _Spinner(nodes, executor_per_node)
            while not stop.requested and rclpy.ok():
                spinner.spin(0.1)
                states = [node.lifecycle_label for node in nodes]
                if all(s == "finalized" for s in states):
                    # shut down from outside: linger so that the shutdown's service answer reaches the manager
                    # before this process goes (else the manager sees the shutdown as failed)
                    end = time.monotonic() + 0.3
                    while time.monotonic() < end and not stop.requested:
                        spinner.spin(0.05)
                    break
                was_active = was_active or any(s == "active" for s in states)
                if any(n.autostart and was_active and s != "active" for n, s in zip(nodes, states, strict=True)):
                    # finished or faulted by itself: stay until every matched reader has acknowledged its last
                    # messages (a plant that went after a fixed 0.3 s lost the last ~80 steps of a run to a
                    # recorder slowed by CPU load: a reliable writer's history goes with its process)
                    unacked = deliver(nodes, spinner, DELIVER_S, lambda: stop.requested)
                    for node in nodes:
                        if topics := unacked.get(node.get_name()):
                            node.get_logger().warning(
                                f"exiting with messages not acknowledged after {DELIVER_S:.0f} s on {topics}"
                            )
                    break
            drain_end = time.monotonic() + DRAIN_S
            while stop.requested and any(n.active and n.draining() for n in nodes) and time.monotonic() < drain_end:
                spinner.spin(0.02)  # what the reader queues already hold, before the shutdown
            spinner.halt()
            for node in nodes:
                if node.lifecycle_label in ("unconfigured", "inactive", "active"):
                    node.trigger_shutdown()
            code = max((node.exit_code for node in nodes), default=0)
        except TractionError as exc:
            print(f"{label}: error: {exc}", file=sys.stderr)
            return 2
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            if spinner is not None:
                spinner.halt()
            for node in nodes:
                node.at_exit()
                summary = json_dumps(node.summary())
                print(f"{SUMMARY_TAG} {node.get_fully_qualified_name()} {summary}" if tagged else summary, flush=True)
                node.destroy_node()
            rclpy.try_shutdown()
    # exiting: a late stop signal must not interrupt the interpreter's teardown of rclpy (it aborted a node
    # in a C++ destructor, its summary buried under the crash report)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    if signal_exit_code and stop.requested and code == 0:
        return stop.exit_code
    return code
