"""Converters between the cores' dataclasses and the contract's messages.

The cores never import ROS; the nodes never assemble a message field by
field. Each converter takes the core's object by its attributes (a
``Protocol``, so this package depends on no core) and a ready ``std_msgs/Header``
(stamped by the caller from integer nanoseconds, ``traction_plant.timebase``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Protocol

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rosgraph_msgs.msg import Clock
from traction_msgs.msg import DriveFeedback, DriveTrainState, VehicleSpeed


class DriveOutputs(Protocol):
    """What ``traction_plant.simulation.PlantOutputs`` provides (the plant's sample of one step)."""

    step: int
    inertia_speeds_rad_s: Any
    shaft_torques_nm: Any
    electromagnetic_torque_nm: float
    hollow_shaft_torque_nm: float
    wheelset_shaft_torque_nm: float
    direct_wheel_slip_m_s: float
    indirect_wheel_slip_m_s: float
    direct_adhesion_coefficient: float
    indirect_adhesion_coefficient: float
    direct_adhesion_gradient_s_m: float
    indirect_adhesion_gradient_s_m: float
    train_speed_m_s: float
    train_acceleration_m_s2: float
    adhesion_condition: int
    measured_motor_speed_rad_s: float
    estimated_torque_nm: float


def drive_feedback(out: DriveOutputs, header: Any) -> DriveFeedback:
    """``drive/feedback``: the measured motor speed and the drive's torque estimate of step ``out.step``."""
    return DriveFeedback(
        header=header,
        step=out.step,
        motor_speed_rad_s=out.measured_motor_speed_rad_s,
        electromagnetic_torque_nm=out.estimated_torque_nm,
    )


def vehicle_speed(out: DriveOutputs, header: Any) -> VehicleSpeed:
    """``vehicle/speed``: the ground speed (never the wheel speed) and its acceleration."""
    return VehicleSpeed(
        header=header, step=out.step, speed_m_s=out.train_speed_m_s, acceleration_m_s2=out.train_acceleration_m_s2
    )


def clock(stamp: Any) -> Clock:
    """``/clock`` carrying ``stamp`` (a ``builtin_interfaces/Time``)."""
    return Clock(clock=stamp)


def drive_train_state(out: DriveOutputs, header: Any) -> DriveTrainState:
    """``plant/state``: the ground truth of one step."""
    return DriveTrainState(
        header=header,
        step=out.step,
        inertia_speeds_rad_s=out.inertia_speeds_rad_s.tolist(),
        shaft_torques_nm=out.shaft_torques_nm.tolist(),
        electromagnetic_torque_nm=out.electromagnetic_torque_nm,
        hollow_shaft_torque_nm=out.hollow_shaft_torque_nm,
        wheelset_shaft_torque_nm=out.wheelset_shaft_torque_nm,
        direct_wheel_slip_m_s=out.direct_wheel_slip_m_s,
        indirect_wheel_slip_m_s=out.indirect_wheel_slip_m_s,
        direct_adhesion_coefficient=out.direct_adhesion_coefficient,
        indirect_adhesion_coefficient=out.indirect_adhesion_coefficient,
        direct_adhesion_gradient_s_m=out.direct_adhesion_gradient_s_m,
        indirect_adhesion_gradient_s_m=out.indirect_adhesion_gradient_s_m,
        train_speed_m_s=out.train_speed_m_s,
        adhesion_condition=out.adhesion_condition,
    )


def diagnostic_status(
    name: str, level: bytes, message: str, values: Mapping[str, object], hardware_id: str = ""
) -> DiagnosticStatus:
    """One ``diagnostic_msgs/DiagnosticStatus``; ``values`` become ``KeyValue`` strings in order."""
    st = DiagnosticStatus(name=name, message=message, hardware_id=hardware_id)
    st.level = level
    st.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    return st


def diagnostic_array(statuses: Sequence[DiagnosticStatus], stamp: Any) -> DiagnosticArray:
    """``/diagnostics`` with ``statuses``, stamped ``stamp`` (simulation time in lockstep runs)."""
    arr = DiagnosticArray(status=list(statuses))
    arr.header.stamp = stamp
    return arr


def values_of(status: DiagnosticStatus) -> dict[str, str]:
    """A status's ``KeyValue`` list as a dict (what a supervisor reads)."""
    return {kv.key: kv.value for kv in status.values}
