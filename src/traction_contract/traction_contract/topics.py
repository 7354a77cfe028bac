"""Topic names and types of the contract, and how to resolve and recognise them."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Topic:
    """One topic of the contract.

    Parameters
    ----------
    name
        Relative (``plant/state``: under the axle's namespace) or absolute (``/clock``).
    type_name
        ``pkg/msg/Type`` as ROS 2 and MCAP name it.
    control_rate
        Published once per control step (checked for loss against the plant's steps).
    latched
        Reliable, transient local, depth 1 (the last value reaches a late reader).
    """

    name: str
    type_name: str
    control_rate: bool = False
    latched: bool = False

    def __post_init__(self) -> None:
        if not self.name or self.name.endswith("/") or "//" in self.name:
            raise ValueError(f"Topic.name must be a ROS topic name, got {self.name!r}")
        if self.type_name.count("/") != 2:
            raise ValueError(f"Topic.type_name must be pkg/msg/Type, got {self.type_name!r}")

    @property
    def relative(self) -> bool:
        """True for a name that lives under the graph's namespace."""
        return not self.name.startswith("/")

    def resolve(self, namespace: str = "") -> str:
        """The fully-qualified name under ``namespace`` (``/axle1``, ``axle1`` or ``""``)."""
        if not self.relative:
            return self.name
        ns = namespace.strip("/")
        return f"/{ns}/{self.name}" if ns else f"/{self.name}"

    def matches(self, resolved: str) -> bool:
        """Whether the fully-qualified ``resolved`` is this topic under some namespace (or exactly, if absolute)."""
        if not self.relative:
            return resolved == self.name
        return resolved == f"/{self.name}" or resolved.endswith(f"/{self.name}")


CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock", control_rate=True)
DRIVE_FEEDBACK = Topic("drive/feedback", "traction_msgs/msg/DriveFeedback", control_rate=True)
TORQUE_COMMAND = Topic("drive/torque_command", "traction_msgs/msg/TorqueCommand", control_rate=True)
VEHICLE_SPEED = Topic("vehicle/speed", "traction_msgs/msg/VehicleSpeed", control_rate=True)
PLANT_STATE = Topic("plant/state", "traction_msgs/msg/DriveTrainState", control_rate=True)
DRIVE_INFO = Topic("drive/info", "traction_msgs/msg/DriveTrainInfo", latched=True)
CONTROLLER_STATUS = Topic("controller/status", "traction_msgs/msg/ControllerStatus", latched=True)
VIRTUAL_SENSORS = Topic("estimator/virtual_sensors", "traction_msgs/msg/VirtualSensors", control_rate=True)
REDUCED_MODEL = Topic("estimator/reduced_model", "traction_msgs/msg/ReducedModel", latched=True)
LOAD_SPECTRUM = Topic("monitor/load_spectrum", "traction_msgs/msg/Histogram", latched=True)
GRADIENT_SPECTRUM = Topic("monitor/gradient_spectrum", "traction_msgs/msg/Histogram", latched=True)
LOAD_CYCLES = Topic("monitor/load_cycles", "traction_msgs/msg/Histogram", latched=True)
DIAGNOSTICS = Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
RECORDER_STATUS = Topic("recorder/status", "diagnostic_msgs/msg/DiagnosticStatus", latched=True)
#: a vehicle's (traction_plant.vehicle_node): one per vehicle, beside each axle's topics under /axle<i>/
VEHICLE_TRACTION = Topic("vehicle/traction", "traction_msgs/msg/VehicleTraction", control_rate=True)

#: every topic of the contract
TOPICS = (
    CLOCK,
    DRIVE_FEEDBACK,
    TORQUE_COMMAND,
    VEHICLE_SPEED,
    PLANT_STATE,
    DRIVE_INFO,
    CONTROLLER_STATUS,
    VIRTUAL_SENSORS,
    REDUCED_MODEL,
    LOAD_SPECTRUM,
    GRADIENT_SPECTRUM,
    LOAD_CYCLES,
    DIAGNOSTICS,
    RECORDER_STATUS,
)
#: the topics of a vehicle as a whole (one axle's graph has none of them)
VEHICLE_TOPICS = (VEHICLE_TRACTION,)
#: what ``traction run`` records (everything but the recorder's own status)
RECORDED_TOPICS = tuple(t for t in TOPICS if t is not RECORDER_STATUS)
#: one message per control step
CONTROL_TOPICS = tuple(t for t in TOPICS if t.control_rate)
#: what the plant itself publishes once per step (its own count is the reference for loss)
PLANT_TOPICS = (CLOCK, DRIVE_FEEDBACK, VEHICLE_SPEED, PLANT_STATE)
#: a group-controlled vehicle's topics per inverter group (its control unit's, under /group<g>/) and per axle
#: (under /axle<i>/)
GROUP_TOPICS = (DRIVE_FEEDBACK, VEHICLE_SPEED, DRIVE_INFO, TORQUE_COMMAND, CONTROLLER_STATUS)
GROUP_AXLE_TOPICS = (PLANT_STATE, LOAD_SPECTRUM, GRADIENT_SPECTRUM, LOAD_CYCLES)


def find(resolved: str) -> Topic | None:
    """The contract topic a fully-qualified name is (under any namespace), or ``None``."""
    for t in TOPICS + VEHICLE_TOPICS:
        if t.matches(resolved):
            return t
    return None
