"""Converters between the cores' dataclasses and the contract's messages.

The cores never import ROS; the nodes never assemble a message field by
field. Each converter takes the core's object by its attributes (a
``Protocol``, so this package depends on no core) and a ready ``std_msgs/Header``
(stamped by the caller from integer nanoseconds, ``traction_runtime.timebase``).
"""

from __future__ import annotations

import array
import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rosgraph_msgs.msg import Clock
from traction_msgs.msg import (
    ControllerStatus,
    DriveFeedback,
    DriveTrainInfo,
    DriveTrainState,
    Histogram,
    ReducedModel,
    VehicleSpeed,
    VirtualSensors,
)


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


#: ``plant/state``'s scalar fields after its arrays, each named as the plant's sample names it
#: (:func:`drive_train_state` and :class:`DriveMessages` both copy exactly these)
STATE_SCALARS = (
    "electromagnetic_torque_nm",
    "hollow_shaft_torque_nm",
    "wheelset_shaft_torque_nm",
    "direct_wheel_slip_m_s",
    "indirect_wheel_slip_m_s",
    "direct_adhesion_coefficient",
    "indirect_adhesion_coefficient",
    "direct_adhesion_gradient_s_m",
    "indirect_adhesion_gradient_s_m",
    "train_speed_m_s",
    "adhesion_condition",
)


class DriveMessages:
    """The drive's per-step messages (``vehicle/speed``, ``drive/feedback``, ``plant/state`` and, in lockstep,
    ``/clock``), built once and filled in place every step (:meth:`fill`): no message, header, stamp or array
    is allocated per step (filling costs a fraction of constructing; rclpy serialises at
    ``publish``, so one object serves every step). Their fields equal those of :func:`vehicle_speed`,
    :func:`drive_feedback`, :func:`drive_train_state` and :func:`clock` of the same sample and stamp.

    Parameters
    ----------
    inertias, shafts
        Lengths of ``plant/state``'s ``inertia_speeds_rad_s`` and ``shaft_torques_nm``.
    """

    def __init__(self, inertias: int, shafts: int) -> None:
        self.speed, self.feedback, self.state = VehicleSpeed(), DriveFeedback(), DriveTrainState()
        self.clock = Clock()
        self._all = (self.speed, self.feedback, self.state)
        # the state's arrays are array.array('d') the message keeps (no copy); each step's values are copied
        # into them through memoryviews (from the simulator's float64 arrays: no Python float per element)
        self.state.inertia_speeds_rad_s = array.array("d", bytes(8 * inertias))
        self.state.shaft_torques_nm = array.array("d", bytes(8 * shafts))
        self._speeds = memoryview(self.state.inertia_speeds_rad_s)
        self._torques = memoryview(self.state.shaft_torques_nm)

    def fill(self, out: DriveOutputs, stamp_ns: int) -> None:
        """All three from the sample ``out`` of one step, stamped ``stamp_ns`` (integer nanoseconds >= 0)."""
        sec, nanosec = _sec_nanosec(stamp_ns)
        step = out.step
        for msg in self._all:
            msg.header.stamp.sec, msg.header.stamp.nanosec, msg.step = sec, nanosec, step
        self.clock.clock.sec, self.clock.clock.nanosec = sec, nanosec
        self.speed.speed_m_s, self.speed.acceleration_m_s2 = out.train_speed_m_s, out.train_acceleration_m_s2
        self.feedback.motor_speed_rad_s = out.measured_motor_speed_rad_s
        self.feedback.electromagnetic_torque_nm = out.estimated_torque_nm
        speeds, torques = memoryview(out.inertia_speeds_rad_s), memoryview(out.shaft_torques_nm)
        if speeds.shape != self._speeds.shape or torques.shape != self._torques.shape:
            raise ValueError(
                f"plant/state: {speeds.shape} inertia speeds and {torques.shape} shaft torques, "
                f"the messages hold {self._speeds.shape} and {self._torques.shape}"
            )
        self._speeds[:], self._torques[:] = speeds, torques
        state = self.state
        for name in STATE_SCALARS:
            setattr(state, name, getattr(out, name))


def _sec_nanosec(ns: int) -> tuple[int, int]:
    """Integer nanoseconds >= 0 as a stamp's ``(sec, nanosec)`` (exact: no float on the way)."""
    if ns < 0:
        raise ValueError(f"a stamp must be >= 0 ns, got {ns}")
    return divmod(int(ns), 1_000_000_000)


def stamp(ns: int) -> Time:
    """A ``builtin_interfaces/Time`` of integer nanoseconds >= 0 (exact: no float on the way)."""
    sec, nanosec = _sec_nanosec(ns)
    return Time(sec=sec, nanosec=nanosec)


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
        **{name: getattr(out, name) for name in STATE_SCALARS},
    )


class DriveTrainParameters(Protocol):
    """What ``traction_plant.drivetrain.DriveTrainParameters`` provides (the drive's description)."""

    @property
    def name(self) -> str: ...
    @property
    def inertia_names(self) -> Sequence[str]: ...
    @property
    def shaft_names(self) -> Sequence[str]: ...
    @property
    def wheel_radius_m(self) -> float: ...
    @property
    def wheel_radius_ratio(self) -> float: ...
    @property
    def rubber_stiffness_ratio(self) -> float: ...


def drive_train_info(
    p: DriveTrainParameters, control_period_s: float, gear_ratio: float, header: Any
) -> DriveTrainInfo:
    """``drive/info`` (latched): the drive-train series, its inertias and shafts, the wheel radius and gear ratio."""
    return DriveTrainInfo(
        header=header,
        drivetrain=p.name,
        control_period_s=control_period_s,
        gear_ratio=gear_ratio,
        inertia_names=[f"{i} {n}" for i, n in enumerate(p.inertia_names, start=1)],
        shaft_names=list(p.shaft_names),
        wheel_radius_m=p.wheel_radius_m,
        wheel_radius_ratio=p.wheel_radius_ratio,
        rubber_stiffness_ratio=p.rubber_stiffness_ratio,
    )


def controller_status(report: Any, stamp: Any) -> ControllerStatus:
    """``controller/status`` from a ``traction_controller.session.StatusReport`` (a dataclass with the
    message's field names), stamped ``stamp`` (``None``: zero, before the first feedback)."""
    msg = ControllerStatus(**dataclasses.asdict(report))
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def fill_virtual_sensors(msg: VirtualSensors, header: Any, step: int, status: int, revision: int, r: Any) -> None:
    """Fill a reused ``estimator/virtual_sensors`` message (no allocation per sample) from a
    ``traction_estimator.core.VirtualReading`` ``r`` of feedback ``step``."""
    msg.header, msg.step, msg.status, msg.model_revision = header, step, int(status), revision
    msg.motor_speed_rad_s = r.motor_speed_rad_s
    msg.direct_wheel_speed_rad_s = r.direct_wheel_speed_rad_s
    msg.indirect_wheel_speed_rad_s = r.indirect_wheel_speed_rad_s
    msg.hollow_shaft_torque_nm = r.hollow_shaft_torque_nm
    msg.wheelset_shaft_torque_nm = r.wheelset_shaft_torque_nm
    msg.adhesion_torque_nm = r.adhesion_torque_nm


def reduced_model(record: Any, phi33: float, stamp: Any) -> ReducedModel:
    """``estimator/reduced_model`` (latched) from a ``traction_estimator.core.ModelRecord``: the reduced
    three-inertia model (Eq. 3.1-3.8), its natural frequencies and the wear estimate (Eq. 4.36-4.37)."""
    m, e = record.model, record.estimate
    msg = ReducedModel(
        revision=record.revision,
        method=int(m.method),
        j1_kgm2=m.j1_kgm2,
        c1_nm_per_rad=m.c1_nm_per_rad,
        j2_kgm2=m.j2_kgm2,
        c2_nm_per_rad=m.c2_nm_per_rad,
        j3_kgm2=m.j3_kgm2,
        gear_ratio=m.gear_ratio,
        omega2_rad_s=record.omega2_rad_s,
        omega3_rad_s=record.omega3_rad_s,
        total_inertia_kgm2=e.total_inertia_kgm2,
        rubber_stiffness_ratio=e.cr_ratio,
        wheel_radius_ratio=e.rw_ratio,
        phi33=phi33,
    )
    msg.header.stamp = stamp
    return msg


def histogram(data: Any, stamp: Any) -> Histogram:
    """A ``traction_msgs/Histogram`` from a ``traction_monitor.session.HistogramData`` (the message's field
    names), stamped ``stamp``."""
    msg = Histogram(**dataclasses.asdict(data))
    msg.header.stamp = stamp
    return msg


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


def recorded_counts(status: DiagnosticStatus) -> dict[str, int]:
    """``recorder/status`` as ``{topic: messages written}`` (what a supervisor drains against)."""
    return {kv.key: int(kv.value) for kv in status.values}
