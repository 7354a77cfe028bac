"""QoS profiles of the contract (README, "Topic contract").

Control-rate writers are reliable, transient-local and keep the last 10 000
samples (10 s at 1 kHz). The deep *writer* history matters: a reader that
falls behind (a recorder starved of CPU on a 2-core machine while the
lockstep loop runs) gets the samples retransmitted; with keep-last 10 they
would be gone after 10 ms, with 1000 after 1 s.
Transient-local: a reader whose side of discovery completes late (under
CPU load, after the writer already counted it) still gets the samples from
step 0. Volatile readers (a controller, a probe) are compatible with it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: writers of the control-rate topics (and ``/diagnostics``)
CONTROL_QOS = QoSProfile(
    depth=10_000,
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: readers on the critical path (plant on commands, controller on feedback): volatile, any reliable writer matches
COMMAND_SUB_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: latched topics (``drive/info``, ``estimator/reduced_model``, ``controller/status``, histograms)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: passive readers of the control-rate topics (monitor, estimator): deep queue, transient local (they get the
#: writer's history, so a late discovery loses nothing)
INPUT_QOS = QoSProfile(depth=5000, reliability=CONTROL_QOS.reliability, durability=CONTROL_QOS.durability)
#: readers of low-rate status topics (``/diagnostics`` in a supervisor): volatile, reliable
STATUS_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def writer_qos(latched: bool) -> QoSProfile:
    """The profile a node of the graph offers on a contract topic: :data:`LATCHED_QOS` or :data:`CONTROL_QOS`."""
    return LATCHED_QOS if latched else CONTROL_QOS


# --- the compatible-reader rule: a reader that matches whatever its writers offer -------------------------
@dataclass(frozen=True)
class Offer:
    """What one publisher offers (from ``get_publishers_info_by_topic``)."""

    reliable: bool
    transient_local: bool
    depth: int


@dataclass(frozen=True)
class ReaderProfile:
    """The recorder's reader on one topic, and the offer as the bag stores it (``offered_qos_profiles``)."""

    reliable: bool
    transient_local: bool
    depth: int
    offered_depth: int

    def asks_more_than(self, offered: ReaderProfile) -> bool:
        """This reader requires more than ``offered`` gives (reliable against a best-effort publisher, transient
        local against a volatile one): DDS never matches it, so it must be re-created to match."""
        return (self.reliable and not offered.reliable) or (self.transient_local and not offered.transient_local)


def reader_profile(offers: Sequence[Offer], depth: int) -> ReaderProfile:
    """The reader that matches every offer and loses nothing it can get: reliable unless a publisher is best
    effort, transient local only when every publisher is (a volatile one would not match), keep-all ``depth``."""
    reliable = all(o.reliable for o in offers)
    latched = bool(offers) and all(o.transient_local for o in offers)
    offered_depth = max((o.depth for o in offers), default=0)  # 0: not reported (discovery often says 0)
    return ReaderProfile(reliable, latched, depth, offered_depth)


def offers_of(infos: Iterable[Any]) -> list[Offer]:
    """The offers of ``rclpy`` ``TopicEndpointInfo`` s (``node.get_publishers_info_by_topic(topic)``)."""
    return [
        Offer(
            i.qos_profile.reliability == ReliabilityPolicy.RELIABLE,
            i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL,
            int(i.qos_profile.depth),
        )
        for i in infos
    ]


def reader_qos(profile: ReaderProfile, keep_all: bool = True) -> QoSProfile:
    """The ``QoSProfile`` of a :class:`ReaderProfile`: keep-all (the recorder: the queue never drops what is not
    yet written) or keep-last ``depth`` (a node's input)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if keep_all else HistoryPolicy.KEEP_LAST,
        depth=profile.depth,
        reliability=ReliabilityPolicy.RELIABLE if profile.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if profile.transient_local else DurabilityPolicy.VOLATILE,
    )
