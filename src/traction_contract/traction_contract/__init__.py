"""The topic contract of the traction graph: one place for topic names, types and QoS profiles.

Every node, the recorder, replay, watch, ``traction run`` and the tests take
the names and profiles from here (``msgs/`` holds the message definitions,
the source of truth for the fields). Topic names are relative, so a whole
graph runs under a namespace per axle; :meth:`Topic.resolve` and
:meth:`Topic.matches` turn them into, and recognise them among, fully
qualified names (``/axle1/plant/state`` matches ``plant/state``,
``/axle1/xplant/state`` does not).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from traction_contract.qos import COMMAND_SUB_QOS, CONTROL_QOS, INPUT_QOS, LATCHED_QOS, STATUS_QOS, writer_qos
    from traction_contract.topics import (
        CLOCK,
        CONTROL_TOPICS,
        CONTROLLER_STATUS,
        DIAGNOSTICS,
        DRIVE_FEEDBACK,
        DRIVE_INFO,
        GRADIENT_SPECTRUM,
        GROUP_AXLE_TOPICS,
        GROUP_TOPICS,
        LOAD_CYCLES,
        LOAD_SPECTRUM,
        PLANT_STATE,
        PLANT_TOPICS,
        RECORDED_TOPICS,
        RECORDER_STATUS,
        REDUCED_MODEL,
        TOPICS,
        TORQUE_COMMAND,
        VEHICLE_SPEED,
        VEHICLE_TOPICS,
        VEHICLE_TRACTION,
        VIRTUAL_SENSORS,
        Topic,
        find,
    )
    from traction_contract.types import UnknownMessageTypeError, message_class

#: where each name of :data:`__all__` is defined: loaded on first use (PEP 562), so that importing
#: :mod:`traction_contract.errors` from a numerical core does not import rclpy with the QoS profiles
_HOME = {
    **dict.fromkeys(("COMMAND_SUB_QOS", "CONTROL_QOS", "INPUT_QOS", "LATCHED_QOS", "STATUS_QOS", "writer_qos"), "qos"),
    "UnknownMessageTypeError": "errors",
    "message_class": "types",
}

__version__ = "0.1.0"

__all__ = [
    "CLOCK",
    "COMMAND_SUB_QOS",
    "CONTROLLER_STATUS",
    "CONTROL_QOS",
    "CONTROL_TOPICS",
    "DIAGNOSTICS",
    "DRIVE_FEEDBACK",
    "DRIVE_INFO",
    "GRADIENT_SPECTRUM",
    "GROUP_AXLE_TOPICS",
    "GROUP_TOPICS",
    "INPUT_QOS",
    "LATCHED_QOS",
    "LOAD_CYCLES",
    "LOAD_SPECTRUM",
    "PLANT_STATE",
    "PLANT_TOPICS",
    "RECORDED_TOPICS",
    "RECORDER_STATUS",
    "REDUCED_MODEL",
    "STATUS_QOS",
    "TOPICS",
    "TORQUE_COMMAND",
    "VEHICLE_SPEED",
    "VEHICLE_TOPICS",
    "VEHICLE_TRACTION",
    "VIRTUAL_SENSORS",
    "Topic",
    "UnknownMessageTypeError",
    "find",
    "message_class",
    "writer_qos",
]


def __getattr__(name: str) -> object:
    """The contract's names, each imported from its module on first use."""
    if name not in __all__:
        raise AttributeError(f"module 'traction_contract' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f"traction_contract.{_HOME.get(name, 'topics')}"), name)
    globals()[name] = value
    return value
