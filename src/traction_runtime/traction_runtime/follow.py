"""Following a topic: a subscription that matches what its publishers offer, and how its messages are built.

A :class:`Follower` is what :meth:`traction_runtime.lifecycle.ManagedNode.follow` creates.
"""

from __future__ import annotations

from collections.abc import Callable
from enum import Enum
from typing import Any

from rclpy.event_handler import SubscriptionEventCallbacks

from traction_contract import Topic, message_class
from traction_contract.qos import ReaderProfile, offers_of, reader_profile, reader_qos
from traction_runtime.authority import Endpoint


def endpoints_of(node: Any, topic: str) -> list[Endpoint]:
    """The publishers on ``topic`` as the graph knows them (node name may still be ``_NODE_NAME_UNKNOWN_``)."""
    return [
        Endpoint(Endpoint.qualified_name(i), bytes(i.endpoint_gid).hex())
        for i in node.get_publishers_info_by_topic(topic)
    ]


#: a reader that is re-created from a callback carries no QoS event handlers: the incompatible-QoS event of the
#: reader being replaced fires as the publisher that makes :meth:`Follower.poll` replace it appears, and when
#: both were ready in one executor turn, the executor would take the event of the reader just destroyed
#: (``InvalidHandle: cannot use Destroyable``, fatal to the node).
#: The replacement itself is logged (:meth:`ManagedNode.follow`), which is what the default handler said.
NO_EVENT_HANDLERS = SubscriptionEventCallbacks(use_default_callbacks=False)


class Decode(Enum):
    """Who builds a :class:`Follower`'s messages: rclpy (a new message per sample, the most costly per message),
    or :class:`~traction_contract.cdr.FlatDecoder` from the raw bytes (``benchmarks/decode.py`` measures
    the three against the raw bytes alone)."""

    RCLPY = "rclpy"  #: rclpy, a new message per sample
    CDR = "cdr"  #: FlatDecoder from the raw bytes: one reused message, its header fresh each sample
    SCALARS = "scalars"  #: FlatDecoder without the header (a reader of the scalar fields only)


class Follower:
    """A subscription that follows its publishers' offered QoS (the compatible-reader rule,
    :func:`traction_contract.qos.reader_profile`), so that a drive written with rclpy's defaults (volatile,
    best effort or reliable) connects as well as the simulated one (transient local, reliable).

    It subscribes at once as the contract's writers offer (reliable; transient local with ``history``), so the
    simulated graph connects without delay (or, ``wait_for_offer``, once a publisher is known, as it offers);
    :meth:`poll` (every 50 ms, :meth:`ManagedNode.follow`)
    re-subscribes, the new reader first, when a publisher offers less than the reader requires (best effort,
    volatile: a reader that asks for more than the writer offers is never matched).
    """

    def __init__(
        self,
        node: Any,
        topic: Topic,
        callback: Callable[..., None],
        depth: int,
        history: bool,
        raw: bool = False,
        wait_for_offer: bool = False,
    ) -> None:
        self.node, self.topic, self.callback, self.depth, self.history = node, topic, callback, depth, history
        self.raw = raw  # the callback takes the serialised bytes (no message built)
        self.topic_name: str = node.resolve_topic_name(topic.name)
        self.msg_type = message_class(topic.type_name)
        self.profile = ReaderProfile(True, history, depth, 0)
        # wait_for_offer: no reader until a publisher is known, then one that matches its offer at once (no
        # "incompatible QoS" on either side, nothing lost to a re-subscription: a real drive's feedback)
        self.sub: Any = None if wait_for_offer else self._create(self.profile)
        self._publishers = -1

    @property
    def publisher_count(self) -> int:
        """Publishers matched by the current reader (0 while it waits for an offer)."""
        return 0 if self.sub is None else int(self.sub.get_publisher_count())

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
        needed = ReaderProfile(offered.reliable, offered.transient_local and self.history, self.depth, 0)
        if self.sub is None:  # waited for the offer: matched as offered, nothing to say
            self.profile, self.sub = needed, self._create(needed)
            return None
        if not self.profile.asks_more_than(offered):
            return None
        old, self.profile = self.sub, needed
        self.sub = self._create(needed)
        self.node.destroy_subscription(old)
        kind = "best effort" if not needed.reliable else "volatile"
        return f"{self.topic_name}: a {kind} publisher; re-subscribed to match it ({needed})"
