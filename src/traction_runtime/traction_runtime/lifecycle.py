"""Managed (lifecycle) nodes: the base class of every traction node (its ``main()``: :mod:`traction_runtime.spin`).

Every node of the graph is an ``rclpy.lifecycle`` node (ROS 2 managed node,
docs/design.md, *Onboard behaviour*; ros2/demos ``lifecycle_py/talker.py`` is the model):

=============  ===================================================================================
transition     what a traction node does
=============  ===================================================================================
configure      read and validate the parameters, build the core, create publishers,
               subscriptions, timers and services (:meth:`ManagedNode.configure_node`).
               A bad parameter fails the transition (the node stays *unconfigured*) and
               :attr:`ManagedNode.last_error` / the log name the parameter and its value.
activate       start publishing and commanding (:meth:`ManagedNode.activate_node`).
deactivate     stop commanding; the drive ramps its torque to zero (:meth:`ManagedNode.deactivate_node`).
cleanup        release every entity created by *configure* (:meth:`ManagedNode.cleanup_node`).
shutdown       deactivate and clean up from any primary state; the recorder finishes its bag.
error          an exception escaping a callback (:meth:`ManagedNode.guard`) or :meth:`ManagedNode.fail`:
               the node's :meth:`ManagedNode.on_fault` reports it first (the controller publishes
               FAULT and the cause), then the node goes through *errorprocessing* to *unconfigured*.
=============  ===================================================================================

Data publishers are ``rclpy.lifecycle`` publishers (silent unless active), and
every timer and subscription callback made with :meth:`ManagedNode.timer` /
:meth:`ManagedNode.subscription` runs only while the node is active.

A node started by itself (``autostart`` true, the default of ``python -m traction_*.node``) configures and
activates itself and exits when it leaves *active* (a finished lockstep run, a fault). ``traction run``
starts the nodes with ``autostart:=false`` and drives them through the standard ``lifecycle_msgs`` services
(``<node>/change_state``, ``<node>/get_state``), as any external manager can.
"""

from __future__ import annotations

import gc
import traceback
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar, Generic, Protocol, TypeVar

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.lifecycle import LifecycleNode, LifecyclePublisher, LifecycleState, TransitionCallbackReturn
from rclpy.qos import QoSProfile

from traction_contract import CONTROL_QOS, DIAGNOSTICS, Topic, convert, message_class, writer_qos
from traction_contract.cdr import FlatDecoder
from traction_contract.errors import TractionError
from traction_runtime.findings import Finding, Level, axle_of
from traction_runtime.follow import Decode, Follower
from traction_runtime.logger import NodeLogger
from traction_runtime.parameters import ParameterTable


def settle_heap() -> None:
    """Collect the garbage of the start-up once, then freeze what survives (:func:`gc.freeze`): a node is
    configured before its run, and the full (generation 2) collections of its run then scan only what the run
    allocated, not the drive train, the designs and the modules loaded at start-up: a full collection over
    all of that takes longer than the real-time drive's watchdog allows. At the end of *configure*, not at
    *activate*: the collection itself takes some 50 ms, and an activated controller would answer the feedback
    that queued meanwhile that late (the first 50 commands of a real-time run, seen against an external drive)."""
    gc.collect()
    gc.freeze()


SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE
ERROR = TransitionCallbackReturn.ERROR


class Session(Protocol):
    """What a node's ROS-free core provides to :class:`ManagedNode`: its health and its summary."""

    def findings(self) -> Sequence[Finding]:
        """What ``/diagnostics`` says of it."""
        ...

    def summary(self) -> Mapping[str, object]:
        """Its JSON-ready account of the run (printed as the process's last stdout line)."""
        ...


N = TypeVar("N", bound="ManagedNode[Any]")
S = TypeVar("S", bound=Session)


class ManagedNode(LifecycleNode, ParameterTable, Generic[S]):
    """Lifecycle node with the project's transition semantics (module docstring).

    Subclasses implement :meth:`configure_node` and, where needed, the other ``*_node`` hooks, never the
    ``on_*`` callbacks. ``S`` is the type of the node's ROS-free core, :attr:`session` (built by *configure*).
    """

    #: the node's core, built by :meth:`configure_node` (``None`` before)
    session: S | None = None
    #: :meth:`summary` of a node never configured (plus ``error`` and ``exit_code``)
    UNCONFIGURED_SUMMARY: ClassVar[Mapping[str, object]] = {}

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self._node_logger = NodeLogger(super().get_logger().name)
        self.declare_parameter(
            "autostart",
            True,
            ParameterDescriptor(
                description="configure and activate at start-up (a node run by itself); "
                "traction run sets false and manages the lifecycle over lifecycle_msgs services",
                read_only=True,
            ),
        )
        self.autostart = bool(self.get_parameter("autostart").value)
        self.active = False
        self.configured = False
        #: the reason of the last failed transition or fault ("" if none)
        self.last_error = ""
        self.exit_code = 0
        self.earlier_configurations: list[dict[str, Any]] = []  # summaries of the sessions configured before
        self._error_pending = False
        self._followers: list[Follower] = []
        self.add_pre_set_parameters_callback(self._coerce_sets)  # run-time sets: an integer for a float
        self._base = self._entities()

    def get_logger(self) -> RcutilsLogger:
        """The node's logger: rclpy's, without its per-message source lookup (:class:`NodeLogger`: a log call
        in a control callback costs microseconds, not milliseconds)."""
        logger = self.__dict__.get("_node_logger")
        return logger if logger is not None else super().get_logger()

    @property
    def configured_session(self) -> S:
        """:attr:`session`, once configured."""
        assert self.session is not None, f"{self.get_name()} is not configured"
        return self.session

    # --- hooks of the subclasses ------------------------------------------------------------
    def configure_node(self) -> None:
        """Read parameters, build the core, create the entities; raise :class:`TractionError` if invalid."""

    def activate_node(self) -> None:
        """Start publishing (called after the lifecycle publishers are enabled)."""

    def deactivate_node(self) -> None:
        """Stop commanding (called while the publishers are still enabled: a last message can go out)."""

    def cleanup_node(self) -> None:
        """Release what :meth:`configure_node` built beyond ROS entities (files, cores)."""

    def on_fault(self, cause: str) -> None:
        """Report a fault before the error transition (while still active)."""

    def at_exit(self) -> None:
        """Last words of the process before :meth:`summary` is printed (finish files, final analyses)."""

    def draining(self) -> bool:
        """After a stop signal: True while messages already received are still being taken (the recorder:
        its count grew since the last call); :func:`~traction_runtime.spin.spin_managed` spins on, bounded by
        :data:`~traction_runtime.spin.DRAIN_S`."""
        return False

    # --- what the node reports ----------------------------------------------------------------
    def health(self) -> list[Finding]:
        """The findings of :attr:`session` (none before *configure*)."""
        return [] if self.session is None else list(self.session.findings())

    @property
    def axle(self) -> str:
        """The axle this node serves (``hardware_id`` of its diagnostics): its namespace's last segment."""
        return axle_of(self.get_namespace())

    def publish_health(self, stamp: Any) -> None:
        """:meth:`health` on ``/diagnostics`` (:meth:`publish_findings`), stamped ``stamp``."""
        self.publish_findings(self.health(), stamp)

    def summary(self) -> dict[str, Any]:
        """The current session's summary (or :attr:`UNCONFIGURED_SUMMARY`), its ``error`` or the last failed
        transition's, the exit code, and the earlier sessions' summaries (``earlier_configurations``, if any)."""
        out = dict(self.session.summary() if self.session is not None else self.UNCONFIGURED_SUMMARY)
        out.update({"earlier_configurations": self.earlier_configurations} if self.earlier_configurations else {})
        return {**out, "error": out.get("error") or self.last_error, "exit_code": self.exit_code}

    # --- entities -----------------------------------------------------------------------------
    def _entities(self) -> set[int]:
        return {
            id(e)
            for group in (self.publishers, self.subscriptions, self.timers, self.services, self.clients)
            for e in group
        }

    def _release(self) -> None:
        """Destroy every entity created since construction (the lifecycle services and parameters stay)."""
        self._followers = []
        keep = self._base
        for t in [t for t in self.timers if id(t) not in keep]:
            self.destroy_timer(t)
        for s in [s for s in self.subscriptions if id(s) not in keep]:
            self.destroy_subscription(s)
        for p in [p for p in self.publishers if id(p) not in keep]:
            if isinstance(p, LifecyclePublisher):
                self.destroy_lifecycle_publisher(p)
            else:
                self.destroy_publisher(p)
        for v in [v for v in self.services if id(v) not in keep]:
            self.destroy_service(v)
        for c in [c for c in self.clients if id(c) not in keep]:
            self.destroy_client(c)

    def guard(self, callback: Callable[..., object], active_only: bool = True) -> Callable[..., None]:
        """``callback`` that runs only while active (unless ``active_only`` is false) and faults on an exception."""

        def guarded(*args: Any) -> None:
            if active_only and not self.active:
                return
            try:
                callback(*args)
            except Exception as exc:
                self.fail(f"{type(exc).__name__} in {getattr(callback, '__name__', 'callback')}: {exc}", exc)

        return guarded

    def timer(self, period_s: float, callback: Callable[[], object], active_only: bool = True) -> Any:
        """A timer whose callback is guarded (:meth:`guard`)."""
        return self.create_timer(period_s, self.guard(callback, active_only))

    def subscription(self, msg_type: Any, topic: str, callback: Callable[..., None], qos: Any, **kw: Any) -> Any:
        """A subscription whose callback is guarded (:meth:`guard`); ``raw=True`` passes through."""
        return self.create_subscription(msg_type, topic, self.guard(callback), qos, **kw)

    def publisher(self, topic: Topic, qos: QoSProfile | None = None) -> LifecyclePublisher:
        """A lifecycle publisher (silent unless active) on a contract topic, of its message type, offering
        ``qos`` (default: :func:`traction_contract.writer_qos` of the topic)."""
        cls = message_class(topic.type_name)
        return self.create_lifecycle_publisher(cls, topic.name, qos or writer_qos(topic.latched))

    def follow(
        self,
        topic: Topic,
        callback: Callable[..., None],
        depth: int,
        history: bool = True,
        raw: bool = False,
        decode: Decode = Decode.RCLPY,
        wait_for_offer: bool = False,
    ) -> Follower:
        """A guarded subscription on a contract topic that follows what its publishers offer (:class:`Follower`):
        created once a publisher exists, re-created when a later one offers less. ``history``: transient local
        when every publisher is (a late reader still gets the samples it missed, the latched value); else always
        volatile (a critical-path reader that must not answer old samples). ``raw``: the callback takes the
        serialised CDR bytes. ``decode`` (a flat control-rate type): :attr:`Decode.CDR` the callback takes a
        message filled from the bytes by :class:`~traction_contract.cdr.FlatDecoder` (the same instance each
        time, its header fresh: keep ``m.header``, not ``m``), :attr:`Decode.SCALARS` the same without the
        header read; a malformed sample faults the node like any error of the callback. ``wait_for_offer``: no
        reader before a publisher is known, then one matching its offer (:class:`Follower`)."""
        if decode is not Decode.RCLPY:
            if raw:
                raise TypeError(
                    f"{topic.name}: raw=True (the bytes) and decode={decode.name} (a message) exclude each other"
                )
            callback, raw = self._decoding(topic, callback, header=decode is Decode.CDR), True
        follower = Follower(self, topic, self.guard(callback), depth, history, raw, wait_for_offer)
        if not self._followers:
            self.create_timer(0.05, self._poll_followers)
        self._followers.append(follower)
        if (note := follower.poll()) is not None:
            self.get_logger().warning(note)
        return follower

    def _decoding(self, topic: Topic, callback: Callable[[Any], None], header: bool) -> Callable[[bytes], None]:
        """``callback`` fed from the CDR bytes through a :class:`~traction_contract.cdr.FlatDecoder`."""
        decoder = FlatDecoder(message_class(topic.type_name), self.resolve_topic_name(topic.name), header)

        def decoded(data: bytes) -> None:
            callback(decoder(data))

        decoded.__name__ = getattr(callback, "__name__", "callback")  # what a fault names
        return decoded

    def _poll_followers(self) -> None:
        for f in self._followers:
            if (note := f.poll()) is not None:
                self.get_logger().warning(note)

    # --- parameters and diagnostics ------------------------------------------------------------
    def create_diagnostics(self, lifecycle: bool = False) -> None:
        """The ``/diagnostics`` publisher of :meth:`publish_findings` (``lifecycle``: silent unless active)."""
        create = self.create_lifecycle_publisher if lifecycle else self.create_publisher
        self._pub_diag = create(DiagnosticArray, DIAGNOSTICS.name, CONTROL_QOS)

    def publish_findings(self, findings: Sequence[Finding], stamp: Any) -> None:
        """One ``/diagnostics`` array: each finding named ``<fqn>: <name>``, with the value ``lifecycle``
        (``active`` / ``inactive``: what a supervisor waits for before it drains the recorder)."""
        prefix, lifecycle = self.get_fully_qualified_name(), "active" if self.active else "inactive"
        statuses = [
            convert.diagnostic_status(
                f"{prefix}: {f.name}",
                bytes([int(f.level)]),
                f.message,
                {**f.values, **({"component": f.hardware_id} if f.hardware_id else {}), "lifecycle": lifecycle},
                self.axle,
            )
            for f in findings
        ]
        self._pub_diag.publish(convert.diagnostic_array(statuses, stamp))

    def log_at(self, level: Level, text: str) -> None:
        """Log ``text`` at ``level`` (ERROR, WARN, else INFO), one call site per severity: rclpy refuses a
        logger call site whose severity changes between calls (a controller once faulted on it)."""
        if level is Level.ERROR:
            self.get_logger().error(text)
        elif level is Level.WARN:
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)

    # --- faults -------------------------------------------------------------------------------
    def fail(self, cause: str, exc: BaseException | None = None) -> None:
        """A fault at run time: report it (:meth:`on_fault`), then go through *errorprocessing*."""
        if self._error_pending:
            return
        self.last_error = cause
        self.exit_code = self.exit_code or 1
        if exc is not None and not isinstance(exc, TractionError):
            self.get_logger().error("".join(traceback.format_exception(exc)).rstrip())
        self.get_logger().error(f"FAULT: {cause}")
        try:
            self.on_fault(cause)
        except Exception as report_exc:
            self.get_logger().error(f"could not report the fault: {report_exc}")
        self._error_pending = True
        if self.lifecycle_label == "active":
            self.trigger_deactivate()  # on_deactivate returns ERROR -> errorprocessing -> on_error

    @property
    def lifecycle_label(self) -> str:
        """The primary (or transition) state's label: unconfigured, inactive, active, finalized, ..."""
        return str(self._state_machine.current_state[1])

    # --- the rclpy lifecycle callbacks --------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.session is not None:  # configured again: the summary keeps what the earlier session did
            self.earlier_configurations.append(dict(self.session.summary()))
        self._release()
        self._error_pending = False
        try:
            self.configure_node()
        except TractionError as exc:
            self.last_error = str(exc)
            self.get_logger().error(f"configure failed: {exc}")
            self._release()
            return FAILURE
        except Exception as exc:
            self.last_error = f"{type(exc).__name__}: {exc}"
            self.get_logger().error("".join(traceback.format_exception(exc)).rstrip())
            self._release()
            return ERROR
        self.configured = True
        self.last_error = ""
        settle_heap()
        return SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        ret = super().on_activate(state)  # enables the lifecycle publishers
        self.active = True
        try:
            self.activate_node()
        except TractionError as exc:
            self.last_error = str(exc)
            self.get_logger().error(f"activate failed: {exc}")
            self.active = False
            super().on_deactivate(state)
            return FAILURE
        return ret

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False  # guarded callbacks stop; the final diagnostics say "inactive"
        try:
            self.deactivate_node()
        finally:
            super().on_deactivate(state)
        return ERROR if self._error_pending else SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.cleanup_node()
        self._release()
        self.configured = False
        return SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.active:
            self.active = False
            self.deactivate_node()
            super().on_deactivate(state)
        if self.configured:
            self.cleanup_node()
            self.configured = False
        self._release()
        return SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        # entities stay until the next configure / cleanup / shutdown: this may run inside one of their callbacks
        self.active = False
        self._error_pending = False
        self.get_logger().error(f"error processing after {state.label}: {self.last_error or 'unknown cause'}")
        return SUCCESS
