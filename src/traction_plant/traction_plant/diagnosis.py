"""Health reports of the cores, without ROS: what each node publishes on ``/diagnostics``.

A core says how it is (:class:`Finding`: a name, a :class:`Level`, a message
and key/value pairs); the node adapter (:meth:`traction_plant.managed.ManagedNode.publish_findings`)
turns the findings into one ``diagnostic_msgs/DiagnosticArray``, each status
named ``<node fully qualified name>: <finding name>`` (the ``diagnostic_aggregator``
convention) and given the node's lifecycle state as the value ``lifecycle``.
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
        The ``hardware_id`` of the status (drive-train series, scheme, axle); may be empty.
    """

    name: str
    level: Level
    message: str
    values: Mapping[str, object] = field(default_factory=dict)
    hardware_id: str = ""
