"""Command authority of the drive interface: one publisher may command the motor (no ROS import).

SROS2 (DDS-Security) is not available in the ROS 2 wheels this project runs on,
so the isolation model rests on three things (README, "Isolation"): the domain
ID, localhost-only discovery where the graph is local, and this application
check. The drive accepts ``drive/torque_command`` only from the one publisher
it matched after activation; a second publisher, a replaced one, or two
different commands for one step is a fault (torque ramp to zero, ``/diagnostics``
ERROR naming the publishers, a lockstep run stops with that error). The
controller applies the same rule to ``drive/feedback``, and a lockstep plant
refuses to start beside another ``/clock`` publisher.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from traction_contract.errors import ParameterError


@dataclass(frozen=True)
class Endpoint:
    """One publisher on the graph: its node's fully-qualified name and its endpoint GID (hex)."""

    node: str
    gid: str

    def __post_init__(self) -> None:
        if not self.node:
            raise ParameterError("Endpoint.node must be a node name, got ''")

    @staticmethod
    def qualified_name(info: Any) -> str:
        """The fully-qualified node name of a graph endpoint (rclpy's ``TopicEndpointInfo``)."""
        return f"{info.node_namespace.rstrip('/')}/{info.node_name}"


#: how long a fault report waits for DDS discovery to name a new publisher's node (the fault itself does not wait)
NAME_WAIT_S = 3.0  # discovery of a node's name can take seconds on a loaded 2-core machine


def names_known(endpoints: Sequence[Endpoint]) -> bool:
    """False while DDS discovery has an endpoint but not yet its node (``_NODE_NAME_UNKNOWN_``)."""
    return not any("_UNKNOWN_" in e.node for e in endpoints)


def describe(endpoints: Sequence[Endpoint]) -> str:
    """``/axle1/controller, /intruder`` (node names, sorted)."""
    return ", ".join(sorted(e.node for e in endpoints)) or "none"


class CommandAuthority:
    """The rule "one authorised publisher" on one topic.

    Parameters
    ----------
    topic
        The topic's resolved name, used in the fault text.

    Examples
    --------
    >>> a = CommandAuthority("/drive/torque_command")
    >>> a.check([Endpoint("/controller", "01")]) is None
    True
    >>> a.check([Endpoint("/controller", "01"), Endpoint("/intruder", "02")])
    '/drive/torque_command has 2 publishers (/controller, /intruder); only one may command (authorised: /controller)'
    """

    def __init__(self, topic: str = "drive/torque_command") -> None:
        self.topic = topic
        self.authorised: Endpoint | None = None

    def check(self, endpoints: Sequence[Endpoint]) -> str | None:
        """``None`` if ``endpoints`` (the topic's publishers now) obey the rule, else the fault's text.

        The first single publisher seen is the authorised one from then on.
        """
        if len(endpoints) > 1:
            who = self.authorised.node if self.authorised is not None else "none yet"
            return (
                f"{self.topic} has {len(endpoints)} publishers ({describe(endpoints)}); only one may command "
                f"(authorised: {who})"
            )
        if len(endpoints) == 1:
            (only,) = endpoints
            if self.authorised is None:
                self.authorised = only
            elif only.gid != self.authorised.gid:
                return f"{self.topic}: publisher {only.node} replaced the authorised {self.authorised.node}"
        return None


def conflicting_command(step: int, applied_nm: float, received_nm: float) -> str | None:
    """A second, different command for a step already applied is a fault (``None`` for an equal duplicate)."""
    if received_nm == applied_nm:
        return None
    return f"two different drive/torque_command for step {step}: {applied_nm!r} N*m applied, then {received_nm!r} N*m"


def foreign_clocks(endpoints: Sequence[Endpoint], me: str, domain_id: int) -> str | None:
    """A lockstep plant owns ``/clock`` on its domain: another publisher there refuses the start (named)."""
    others = [e for e in endpoints if e.node != me]
    if not others:
        return None
    return (
        f"lockstep: refusing to start: another /clock publisher on ROS_DOMAIN_ID {domain_id}: "
        f"{describe(others)} (one time owner per domain)"
    )
