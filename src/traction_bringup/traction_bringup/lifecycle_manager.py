"""The lifecycle manager of ``traction run``: bring the graph up in order, take it down in reverse.

Bring-up: *configure* every node (recorder, monitor, estimator, controller, plant),
then *activate* them in the same order, the plant (the drive, the time owner)
last. Teardown, after the run or on SIGINT / SIGTERM: *deactivate* the plant
(a run still going ramps its torque to zero), wait (bounded) until the recorder
has written every message the plant published, *deactivate* the controller,
estimator and monitor (which publishes its final histograms), and *shut down*
all of them in reverse order (the recorder finishes its bag last).

Two kinds of members, one protocol: :class:`LocalMember` calls the
``trigger_*`` methods of a node in this process (the embedded shape);
:class:`RemoteMember` calls the standard ``lifecycle_msgs`` services
``<node>/change_state`` and ``<node>/get_state`` of a node in another process,
as any external manager can. Every transition is recorded with its wall-clock
time and duration (the run summary's ``lifecycle`` section).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any, Protocol

from traction_contract.errors import TractionError

#: bring-up order (configure, then activate); teardown runs it backwards
BRINGUP_ORDER = ("recorder", "monitor", "estimator", "controller", "plant")
#: nodes deactivated after the recorder has drained the plant's messages
AFTER_DRAIN = ("controller", "estimator", "monitor")
TRANSITIONS = ("configure", "activate", "deactivate", "cleanup", "shutdown")


def kind_of(label: str) -> str:
    """The node kind a member's label names: ``controller`` of ``axle2/controller`` (a vehicle's axle) or of
    ``controller`` (one axle's graph)."""
    return label.rsplit("/", 1)[-1]


def in_bringup_order(labels: Iterable[str]) -> list[str]:
    """The managed ``labels`` in :data:`BRINGUP_ORDER` of their kinds, a vehicle's axles in order within a
    kind (``axle2`` before ``axle10``); labels of no managed kind are left out."""

    def key(label: str) -> tuple[int, int, str]:
        head = label.rsplit("/", 1)[0] if "/" in label else ""
        digits = "".join(c for c in head if c.isdigit())
        return BRINGUP_ORDER.index(kind_of(label)), int(digits) if digits else 0, label

    return sorted((lb for lb in labels if kind_of(lb) in BRINGUP_ORDER), key=key)


class LifecycleError(TractionError, RuntimeError):
    """A lifecycle transition failed or timed out; the message names the node, the transition and why."""


class Member(Protocol):
    """One managed node of the graph, as the manager sees it."""

    name: str

    def change_state(self, transition: str) -> tuple[bool, str]:
        """Run ``transition`` (a label of :data:`TRANSITIONS`); returns (success, reason if not)."""
        ...

    def get_state(self) -> str:
        """The node's lifecycle state label (``unconfigured``, ``inactive``, ``active``, ``finalized``, ...)."""
        ...


@dataclass
class LocalMember:
    """A :class:`traction_runtime.lifecycle.ManagedNode` in this process."""

    name: str
    node: Any

    def change_state(self, transition: str) -> tuple[bool, str]:
        from traction_runtime.lifecycle import SUCCESS

        ok = getattr(self.node, f"trigger_{transition}")() == SUCCESS
        return ok, "" if ok else (self.node.last_error or f"{transition} failed")

    def get_state(self) -> str:
        return str(self.node.lifecycle_label)


@dataclass
class RemoteMember:
    """A managed node in another process, driven over its ``lifecycle_msgs`` services.

    Parameters
    ----------
    name
        Label of the node in the run (``plant``, ...).
    manager
        The manager's ``rclpy`` node (the clients are created on it).
    spin
        Spins the manager's executor once for at most the given seconds (while waiting for an answer).
    fqn
        The node's fully-qualified name, e.g. ``/axle1/plant``.
    alive
        Raises if the node's process has died (checked while waiting).
    timeout_s
        Bound on one service call.
    """

    name: str
    manager: Any
    spin: Callable[[float], None]
    fqn: str
    alive: Callable[[], None]
    timeout_s: float = 30.0
    _clients: dict[str, Any] = field(default_factory=dict, repr=False)

    def _client(self, srv: str) -> Any:
        if srv not in self._clients:
            from lifecycle_msgs.srv import ChangeState, GetState

            kind = ChangeState if srv == "change_state" else GetState
            self._clients[srv] = self.manager.create_client(kind, f"{self.fqn}/{srv}")
        return self._clients[srv]

    def wait_for_services(self, timeout_s: float) -> None:
        """Wait (bounded) until the node's lifecycle services are up; its process must stay alive."""
        deadline = time.monotonic() + timeout_s
        for srv in ("change_state", "get_state"):
            client = self._client(srv)
            while not client.wait_for_service(timeout_sec=0.1):
                self.alive()
                if time.monotonic() > deadline:
                    raise LifecycleError(f"{self.fqn}/{srv} not available within {timeout_s:.0f} s")

    def _call(self, srv: str, request: Any) -> Any:
        future = self._client(srv).call_async(request)
        deadline = time.monotonic() + self.timeout_s
        while not future.done():
            self.alive()
            if time.monotonic() > deadline:
                raise LifecycleError(f"{self.fqn}/{srv}: no answer within {self.timeout_s:.0f} s")
            self.spin(0.02)
        return future.result()

    def change_state(self, transition: str) -> tuple[bool, str]:
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState

        resp = self._call("change_state", ChangeState.Request(transition=Transition(label=transition)))
        ok = bool(resp.success)
        return ok, "" if ok else f"{transition} refused in state {self.get_state()} (see the node's log)"

    def get_state(self) -> str:
        from lifecycle_msgs.srv import GetState

        return str(self._call("get_state", GetState.Request()).current_state.label)


@dataclass
class TransitionRecord:
    """One transition of one node: when it started (UTC and seconds since the run began), how long, result."""

    node: str
    transition: str
    utc: str
    at_s: float
    duration_s: float
    success: bool
    reason: str = ""

    def as_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "node": self.node,
            "transition": self.transition,
            "utc": self.utc,
            "at_s": round(self.at_s, 6),
            "duration_s": round(self.duration_s, 6),
            "success": self.success,
        }
        if self.reason:
            d["reason"] = self.reason
        return d


class LifecycleManager:
    """Drive a set of :class:`Member` through their transitions, recording each.

    Parameters
    ----------
    members
        ``{label: member}``; the labels whose kind (:func:`kind_of`) is in :data:`BRINGUP_ORDER` are managed,
        in that order (:func:`in_bringup_order`).
    t0_monotonic
        The run's start (``time.monotonic()``), for ``at_s``.
    """

    def __init__(self, members: dict[str, Member], t0_monotonic: float | None = None) -> None:
        self.members = members
        self.t0 = time.monotonic() if t0_monotonic is None else t0_monotonic
        self.records: list[TransitionRecord] = []

    def change(self, name: str, transition: str, strict: bool = True) -> bool:
        """Run one transition; with ``strict`` a failure raises :class:`LifecycleError` naming node and reason."""
        if transition not in TRANSITIONS:
            raise LifecycleError(f"unknown transition {transition!r}; choose one of {', '.join(TRANSITIONS)}")
        member = self.members[name]
        utc = datetime.now(UTC).isoformat(timespec="milliseconds")
        start = time.monotonic()
        try:
            ok, reason = member.change_state(transition)
        except TractionError as exc:
            ok, reason = False, str(exc)
        self.records.append(
            TransitionRecord(name, transition, utc, start - self.t0, time.monotonic() - start, ok, reason)
        )
        if not ok and strict:
            raise LifecycleError(f"{name}: {transition} failed: {reason}")
        return ok

    def bring_up(self, should_stop: Callable[[], bool] = lambda: False) -> bool:
        """Configure all, then activate all (plant last). Returns False if ``should_stop`` interrupted it."""
        names = in_bringup_order(self.members)
        for transition in ("configure", "activate"):
            for name in names:
                if should_stop():
                    return False
                self.change(name, transition)
        return True

    def state(self, name: str) -> str:
        """A member's state label (``unknown`` if it cannot be asked any more)."""
        try:
            return self.members[name].get_state()
        except TractionError:
            return "unknown"

    def deactivate(self, name: str) -> None:
        """Deactivate ``name`` if it is active (recorded; a failure is recorded, not raised)."""
        active = name in self.members and self.state(name) == "active"
        if active and not self.change(name, "deactivate", strict=False):
            self._reached(name, "inactive", "the node deactivated itself first (a finished run)")

    def deactivate_kind(self, kind: str) -> None:
        """:meth:`deactivate` every member of ``kind`` (one axle's, or each axle's of a vehicle), in order."""
        for name in in_bringup_order(self.members):
            if kind_of(name) == kind:
                self.deactivate(name)

    def shutdown_all(self) -> None:
        """Shut every member down, in reverse bring-up order (the recorder last); failures are recorded."""
        for name in reversed(in_bringup_order(self.members)):
            up = self.state(name) in ("unconfigured", "inactive", "active")
            if up and not self.change(name, "shutdown", strict=False):
                self._reached(name, "finalized", "the node shut down by itself first")

    def _reached(self, name: str, target: str, why: str) -> None:
        """A refused transition whose target state the node reached by itself (a race, not a failure)."""
        if self.state(name) == target:
            last = self.records[-1]
            self.records[-1] = TransitionRecord(
                last.node, last.transition, last.utc, last.at_s, last.duration_s, True, f"{why}: {last.reason}"
            )

    def as_list(self) -> list[dict[str, Any]]:
        """The ``lifecycle`` section of the run summary."""
        return [r.as_dict() for r in self.records]
