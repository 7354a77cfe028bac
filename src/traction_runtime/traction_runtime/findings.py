"""Health reports of the cores, without ROS: what each node publishes on ``/diagnostics``.

A core says how it is (:class:`Finding`: a name, a :class:`Level`, a message
and key/value pairs); the node adapter (:meth:`traction_runtime.lifecycle.ManagedNode.publish_findings`)
turns the findings into one ``diagnostic_msgs/DiagnosticArray`` (REP-107), one
convention for every node:

* ``name``: ``<node fully qualified name>: <finding name>`` (``/axle1/plant: plant``,
  ``/axle2/monitor: wheels``; the ``diagnostic_aggregator`` groups by the prefix);
* ``hardware_id``: the axle, from the namespace (:func:`axle_of`: ``/axle2`` -> ``axle2``);
* values: the finding's, then ``component`` (what the finding's ``hardware_id`` names: the
  drive ``simulation``, the controller's scheme, the estimator's drive-train series) and
  ``lifecycle`` (``active`` / ``inactive``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import IntEnum


class Level(IntEnum):
    """Severity, numerically equal to ``diagnostic_msgs/DiagnosticStatus`` ``OK`` / ``WARN`` / ``ERROR``."""

    OK = 0
    WARN = 1
    ERROR = 2


def axle_of(namespace: str, axle: str = "") -> str:
    """The axle's name: ``axle`` if given, else the namespace's last segment (``/train/axle2`` -> ``axle2``),
    ``axle1`` at the root."""
    return axle or namespace.rstrip("/").rsplit("/", 1)[-1] or "axle1"


@dataclass(frozen=True)
class Finding:
    """One diagnostic entry of a core.

    Parameters
    ----------
    name
        What it is about (``plant``, ``controller``, ``monitor``, ``rubber_joints``, ...).
    level
        Its severity.
    message
        One line for an operator.
    values
        Key/value pairs (published as strings, in order).
    hardware_id
        What the finding is about within the axle (drive ``simulation``, the scheme, the drive-train series),
        published as the value ``component``; may be empty (the status's ``hardware_id`` is the axle).
    """

    name: str
    level: Level
    message: str
    values: Mapping[str, object] = field(default_factory=dict)
    hardware_id: str = ""
