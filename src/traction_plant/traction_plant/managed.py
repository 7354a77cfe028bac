"""Managed (lifecycle) nodes: the base class of every traction node and its ``main()``.

Every node of the graph is an ``rclpy.lifecycle`` node (ROS 2 managed node,
DESIGN.md section 3.5; ros2/demos ``lifecycle_py/talker.py`` is the model):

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

A node started by itself (``autostart`` true, the default of ``python -m traction_*.node``)
configures and activates itself and exits when it leaves *active* on its own (a
finished lockstep run, a fault). ``traction run`` starts the nodes with
``autostart:=false`` and drives them through the standard ``lifecycle_msgs``
services (``<node>/change_state``, ``<node>/get_state``), as any external
manager can.
"""

from __future__ import annotations

import gc
import signal
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from enum import Enum
from typing import Any, ClassVar, Generic, Protocol, TypeVar

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.lifecycle import LifecycleNode, LifecyclePublisher, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions

from traction_contract import CONTROL_QOS, DIAGNOSTICS, Topic, convert, message_class, writer_qos
from traction_contract.cdr import FlatDecoder, MalformedMessageError
from traction_contract.qos import ReaderProfile, offers_of, reader_profile, reader_qos
from traction_plant.authority import Endpoint
from traction_plant.diagnosis import Finding, Level, axle_of
from traction_plant.errors import MessageError, ParameterError, TractionError
from traction_plant.jsonout import dumps as json_dumps
from traction_plant.node_logger import NodeLogger
from traction_plant.node_runner import make_executor
from traction_plant.supervision import StopSignals, die_with_parent


def _as_kind(value: Any, kind: Parameter.Type) -> Any:
    """``value`` as a ``kind`` parameter value when it is an integer (list) for a double (list); else ``None``."""
    if kind is Parameter.Type.DOUBLE and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    ints = isinstance(value, (list, tuple)) and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    if kind is Parameter.Type.DOUBLE_ARRAY and value and ints:
        return [float(v) for v in value]
    return None


def endpoints_of(node: Any, topic: str) -> list[Endpoint]:
    """The publishers on ``topic`` as the graph knows them (node name may still be ``_NODE_NAME_UNKNOWN_``)."""
    return [
        Endpoint(f"{i.node_namespace.rstrip('/')}/{i.node_name}", bytes(i.endpoint_gid).hex())
        for i in node.get_publishers_info_by_topic(topic)
    ]


def settle_heap() -> None:
    """Collect the garbage of the start-up once, then freeze what survives (:func:`gc.freeze`): a node is
    activated before its run, and the full (generation 2) collections of its run then scan only what the run
    allocated, not the drive train, the designs and the modules loaded at start-up (one of 13.8 ms stalled
    the real-time drive and tripped its watchdog; issue 18)."""
    gc.collect()
    gc.freeze()


#: bound on taking the messages already queued after a stop signal (:meth:`ManagedNode.draining`)
DRAIN_S = 3.0
#: how long a node that finished by itself waits for its readers to acknowledge its last messages, s
DELIVER_S = 10.0


#: a reader that is re-created from a callback carries no QoS event handlers: the incompatible-QoS event of the
#: reader being replaced fires as the publisher that makes :meth:`Follower.poll` replace it appears, and when
#: both were ready in one executor turn, the executor took the event of the reader just destroyed
#: (``InvalidHandle: cannot use Destroyable``: an estimator died so beside a volatile drive, CI 2026-12-18).
#: The replacement itself is logged (:meth:`ManagedNode.follow`), which is what the default handler said.
NO_EVENT_HANDLERS = SubscriptionEventCallbacks(use_default_callbacks=False)


class Decode(Enum):
    """Who builds a :class:`Follower`'s messages (issue 18; ``benchmarks/decode.py``, per reader and message in
    the executor: rclpy 33.6 us, :class:`~traction_contract.cdr.FlatDecoder` 23.4, without the header 16.2,
    the raw bytes alone 12.9)."""

    RCLPY = "rclpy"  #: rclpy, a new message per sample
    CDR = "cdr"  #: FlatDecoder from the raw bytes: one reused message, its header fresh each sample
    SCALARS = "scalars"  #: FlatDecoder without the header (a reader of the scalar fields only)


class Follower:
    """A subscription that follows its publishers' offered QoS (the compatible-reader rule,
    :func:`traction_contract.qos.reader_profile`), so that a drive written with rclpy's defaults (volatile,
    best effort or reliable) connects as well as the simulated one (transient local, reliable).

    It subscribes at once as the contract's writers offer (reliable; transient local with ``history``), so the
    simulated graph connects without delay; :meth:`poll` (every 50 ms, :meth:`ManagedNode.follow`)
    re-subscribes, the new reader first, when a publisher offers less than the reader requires (best effort,
    volatile: a reader that asks for more than the writer offers is never matched).
    """

    def __init__(
        self, node: Any, topic: Topic, callback: Callable[..., None], depth: int, history: bool, raw: bool = False
    ) -> None:
        self.node, self.topic, self.callback, self.depth, self.history = node, topic, callback, depth, history
        self.raw = raw  # the callback takes the serialised bytes (no message built)
        self.topic_name: str = node.resolve_topic_name(topic.name)
        self.msg_type = message_class(topic.type_name)
        self.profile = ReaderProfile(True, history, depth, 0)
        self.sub: Any = self._create(self.profile)
        self._publishers = -1

    @property
    def publisher_count(self) -> int:
        """Publishers matched by the current reader."""
        return int(self.sub.get_publisher_count())

    def _create(self, p: ReaderProfile) -> Any:
        qos = reader_qos(p, keep_all=False)
        return self.node.create_subscription(
            self.msg_type, self.topic_name, self.callback, qos, raw=self.raw, event_callbacks=NO_EVENT_HANDLERS
        )

    def poll(self) -> str | None:
        """Re-subscribe when the publishers now offer less than the reader requires; returns a note if it did."""
        n = self.node.count_publishers(self.topic_name)
        if n == self._publishers:
            return None
        self._publishers = n
        offers = offers_of(self.node.get_publishers_info_by_topic(self.topic_name))
        if not offers:
            return None
        offered = reader_profile(offers, self.depth)
        if not self.profile.asks_more_than(offered):
            return None
        needed = ReaderProfile(offered.reliable, offered.transient_local and self.history, self.depth, 0)
        old, self.profile = self.sub, needed
        self.sub = self._create(needed)
        self.node.destroy_subscription(old)
        kind = "best effort" if not needed.reliable else "volatile"
        return f"{self.topic_name}: a {kind} publisher; re-subscribed to match it ({needed})"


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


class ManagedNode(LifecycleNode, Generic[S]):
    """Lifecycle node with the project's transition semantics (module docstring).

    Subclasses implement :meth:`configure_node` and, where needed, the other
    ``*_node`` hooks; they never override the ``on_*`` callbacks themselves.
    ``S`` is the type of the node's ROS-free core, :attr:`session` (built by *configure*).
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
        self._error_pending = False
        self._followers: list[Follower] = []
        self.add_pre_set_parameters_callback(self._coerce_sets)  # run-time sets: an integer for a float
        self._base = self._entities()

    def get_logger(self) -> RcutilsLogger:
        """The node's logger: rclpy's, without its per-message source lookup (:class:`NodeLogger`: a log call
        in a control callback costs microseconds, not the 0.4-55 ms that stalled the loop)."""
        logger = self.__dict__.get("_node_logger")
        return logger if logger is not None else super().get_logger()

    @property
    def s(self) -> S:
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
        its count grew since the last call); :func:`spin_managed` spins on, bounded by :data:`DRAIN_S`."""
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
        """The session's summary (or :attr:`UNCONFIGURED_SUMMARY`), its ``error`` or the last failed
        transition's, and the exit code."""
        out = dict(self.session.summary() if self.session is not None else self.UNCONFIGURED_SUMMARY)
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
    ) -> Follower:
        """A guarded subscription on a contract topic that follows what its publishers offer (:class:`Follower`):
        created once a publisher exists, re-created when a later one offers less. ``history``: transient local
        when every publisher is (a late reader still gets the samples it missed, the latched value); else always
        volatile (a critical-path reader that must not answer old samples). ``raw``: the callback takes the
        serialised CDR bytes. ``decode`` (a flat control-rate type): :attr:`Decode.CDR` the callback takes a
        message filled from the bytes by :class:`~traction_contract.cdr.FlatDecoder` (the same instance each
        time, its header fresh: keep ``m.header``, not ``m``), :attr:`Decode.SCALARS` the same without the
        header read; a malformed sample faults the node like any error of the callback."""
        if decode is not Decode.RCLPY:
            if raw:
                raise TypeError(
                    f"{topic.name}: raw=True (the bytes) and decode={decode.name} (a message) exclude each other"
                )
            callback, raw = self._decoding(topic, callback, header=decode is Decode.CDR), True
        follower = Follower(self, topic, self.guard(callback), depth, history, raw)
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
            try:
                message = decoder(data)
            except MalformedMessageError as exc:
                raise MessageError(str(exc)) from None
            callback(message)

        decoded.__name__ = getattr(callback, "__name__", "callback")  # what a fault names
        return decoded

    def _poll_followers(self) -> None:
        for f in self._followers:
            if (note := f.poll()) is not None:
                self.get_logger().warning(note)

    # --- parameters and diagnostics ------------------------------------------------------------
    def declare_table(
        self,
        table: Mapping[str, tuple[Any, str]],
        ranges: Mapping[str, tuple[float, float]] | None = None,
        runtime: Iterable[str] = (),
    ) -> None:
        """Declare every ``name: (default, description)`` of a core's parameter table.

        Each parameter is statically typed by its default (an integer given for a floating-point parameter,
        in a file or at run time, is taken as that float), carries its description and, from ``ranges``, its
        ``floating_point_range`` / ``integer_range``, and is ``read_only`` unless named in ``runtime``: a set
        at run time of a start-up parameter is refused by ROS with the reason, never accepted and ignored.
        A start-up value outside its range is declared without the range, so that *configure* fails naming
        the parameter and its value (the core validates everything again).
        """
        runtime, ranges = set(runtime), ranges or {}
        for name, (default, desc) in table.items():
            kind = Parameter.Type.from_parameter_value(default)
            self._coerce_override(name, kind)
            descriptor = ParameterDescriptor(description=desc, read_only=name not in runtime)
            bounds = ranges.get(name)
            if bounds is not None and kind is Parameter.Type.DOUBLE:
                descriptor.floating_point_range = [
                    FloatingPointRange(from_value=float(bounds[0]), to_value=float(bounds[1]))
                ]
            elif bounds is not None and kind is Parameter.Type.INTEGER:
                descriptor.integer_range = [IntegerRange(from_value=int(bounds[0]), to_value=int(bounds[1]), step=1)]
            try:
                try:
                    self.declare_parameter(name, default, descriptor)
                except InvalidParameterValueException:  # out of range: configure names it
                    descriptor.floating_point_range, descriptor.integer_range = [], []
                    self.declare_parameter(name, default, descriptor)
            except InvalidParameterTypeException:
                given = self._parameter_overrides[name].value
                raise ParameterError(
                    f"parameter {name} must be of type {kind.name.lower()} (as its default {default!r}), got {given!r}"
                ) from None

    def _coerce_override(self, name: str, kind: Parameter.Type) -> None:
        given = self._parameter_overrides.get(name)
        if given is not None and (value := _as_kind(given.value, kind)) is not None:
            self._parameter_overrides[name] = Parameter(name, value=value)

    def _coerce_sets(self, parameters: list[Parameter]) -> list[Parameter]:
        """Run-time sets: an integer for a floating-point parameter is that float (``kp_nms_per_rad := 2000``)."""
        out = []
        for p in parameters:
            declared = self._parameters.get(p.name)
            value = None if declared is None else _as_kind(p.value, declared.type_)
            out.append(p if value is None else Parameter(p.name, value=value))
        return out

    def values_of(self, names: Iterable[str]) -> dict[str, Any]:
        """The current values of ``names``."""
        return {name: self.get_parameter(name).value for name in names}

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
        return SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        ret = super().on_activate(state)  # enables the lifecycle publishers
        self.active = True
        settle_heap()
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


def spin_managed(
    factory: Callable[[], N],
    label: str,
    args: Sequence[str] | None = None,
    signal_exit_code: bool = False,
) -> int:
    """``main()`` of a managed node process; returns the exit code.

    With ``signal_exit_code`` a stop by SIGINT / SIGTERM exits 130 / 143 (a command such as
    ``traction record``); a node process of a graph exits 0 after a clean stop.

    Arms the parent-death signal (:func:`traction_plant.supervision.die_with_parent`),
    starts the node, configures and activates it if ``autostart`` is set, and spins
    in ``spin_once`` steps (the EventsExecutor's ``spin()`` never returns to Python).
    SIGINT / SIGTERM, a ``shutdown`` transition, or (with ``autostart``) leaving
    *active* on its own end the loop; the node is then shut down (deactivate,
    cleanup: a recorder finishes its bag), its JSON summary printed as the last
    stdout line. A configure that fails exits 2 with the reason.
    """
    return spin_composed([factory], label, args, signal_exit_code)


#: prefix of a composed process's per-node summary line: ``TRACTION_SUMMARY <node> {json}``
SUMMARY_TAG = "TRACTION_SUMMARY"


def spin_for(executor: Any, timeout_s: float) -> None:
    """Turn ``executor`` for ``timeout_s``: every callback due in that time runs, one ``spin_once`` each, with
    nothing but the clock read between two. A caller that checked its conditions after every ``spin_once``
    (the lifecycle states of every node, the plant's health) once spent as much per step on them as a node's
    work; now it checks once per ``timeout_s``. (``spin_until_future_complete`` with a timeout is no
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
    down and its summary printed - with ``tagged`` as ``TRACTION_SUMMARY <name> {json}`` lines (one per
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
                    # before this process goes (a run once recorded the recorder's shutdown as failed)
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
                print(f"{SUMMARY_TAG} {node.get_name()} {summary}" if tagged else summary, flush=True)
                node.destroy_node()
            rclpy.try_shutdown()
    # exiting: a late stop signal must not interrupt the interpreter's teardown of rclpy (it aborted a node
    # in a C++ destructor, its summary buried under the crash report)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    if signal_exit_code and stop.requested and code == 0:
        return stop.exit_code
    return code
