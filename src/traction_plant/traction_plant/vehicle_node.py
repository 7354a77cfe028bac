"""Vehicle plant node: the rclpy adapter of :class:`traction_plant.vehicle_drive.VehicleDriveSession`.

One node (``plant``) for a locomotive's simulated drives on one train. Under individual axle control each axle
``i`` (1 leading) speaks the per-axle contract under ``/axle<i>/`` - ``drive/feedback``, ``vehicle/speed``,
``plant/state``, ``drive/info`` out, ``drive/torque_command`` in - so that its control unit, simulated or a real
inverter's, is the one-axle graph's. Under group axle control each inverter group ``g`` speaks it under
``/group<g>/`` (``drive/feedback`` the mean of its machines', one ``drive/torque_command`` shared by their
torque-slip slope: :mod:`traction_plant.inverter_groups`) and each axle still publishes its
``/axle<i>/plant/state``. The vehicle adds one ``/clock`` (lockstep: step k advances when every channel's
command of step k has arrived) and ``vehicle/traction`` (the tractive effort demanded, applied and available,
the axle loads).
``python -m traction_plant.vehicle_node --ros-args -p vehicle:=bobo_eurosprinter``.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np
from std_msgs.msg import Header
from traction_msgs.msg import DriveFeedback, TorqueCommand, VehicleSpeed, VehicleTraction

import traction_contract as tc
from traction_contract import convert
from traction_contract.errors import ParameterError, TractionError
from traction_plant.config import (
    PLANT_PARAMETER_DEFAULTS,
    PLANT_PARAMETER_DESCRIPTIONS,
    PLANT_PARAMETER_RANGES,
    plant_config_from_parameters,
)
from traction_plant.drive import NO_RUN
from traction_plant.params_io import load_drivetrain
from traction_plant.vehicle import RailConditions, load_vehicle, starting_motor_torque_nm
from traction_plant.vehicle_drive import VehicleDriveSession, axle_namespace
from traction_runtime.follow import Decode, endpoints_of
from traction_runtime.lifecycle import ManagedNode
from traction_runtime.spin import spin_managed

#: the plant's parameters a vehicle takes from its vehicle file instead
FROM_VEHICLE = ("drivetrain", "train.n_axles", "train.locomotive_mass_kg", "actuator.torque_limit_nm")
#: the vehicle's own parameters: default and description
VEHICLE_PARAMETERS: dict[str, tuple[Any, str]] = {
    "vehicle": ("bobo_eurosprinter", "vehicle file: a name of traction_plant/data/vehicles or a path"),
    "rail.gradient_improvement_s_m_per_axle": (
        0.02,
        "how much less steep each following axle's falling-branch gradient is at 0.75 m/s, s/m (0: one rail)",
    ),
    "rail.axle_conditions": (
        "",
        "a set rail under given axles, AXLE=CONDITION, comma-separated (3=II, 4=gradient:-0.05; axle 2 or later): "
        "instead of the improvement per axle",
    ),
    "load_shift": (True, "whether the axle loads follow the quasi-static axle-load shift (plant README)"),
}


#: the ROS ranges of the vehicle node's numeric parameters
VEHICLE_PARAMETER_RANGES = {**PLANT_PARAMETER_RANGES, "rail.gradient_improvement_s_m_per_axle": (0.0, 0.1)}


def vehicle_parameter_table() -> dict[str, tuple[Any, str]]:
    """Every parameter of the vehicle node: ``name -> (default, description)`` (the plant's but
    :data:`FROM_VEHICLE`, and :data:`VEHICLE_PARAMETERS`)."""
    described = PLANT_PARAMETER_DESCRIPTIONS
    table = {n: (d, described[n]) for n, d in PLANT_PARAMETER_DEFAULTS.items() if n not in FROM_VEHICLE}
    return {**table, **VEHICLE_PARAMETERS}


def axle_topic(topic: tc.Topic, axle: int) -> tc.Topic:
    """The contract topic ``topic`` of axle ``axle``: ``/axle<i>/drive/feedback``, ..."""
    return namespaced(topic, axle_namespace(axle))


def namespaced(topic: tc.Topic, namespace: str) -> tc.Topic:
    """The contract topic ``topic`` under ``namespace``: ``/group1/drive/feedback``, ..."""
    return tc.Topic(topic.resolve(namespace), topic.type_name, topic.control_rate, topic.latched)


class VehiclePlantNode(ManagedNode[VehicleDriveSession]):
    """A locomotive's simulated drives (module docstring), managed as the one-axle plant node is: *configure*
    builds the session, *activate* starts the lockstep handshake, *deactivate* mid-run ramps every axle's
    torque to zero (every step published); a finished run deactivates itself."""

    UNCONFIGURED_SUMMARY = NO_RUN

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("plant", **kwargs)
        self.declare_table(vehicle_parameter_table(), VEHICLE_PARAMETER_RANGES)
        self._t_node = time.monotonic()

    def configure_node(self) -> None:
        values = self.values_of([n for n in PLANT_PARAMETER_DEFAULTS if n not in FROM_VEHICLE])
        vehicle = load_vehicle(str(self.get_parameter("vehicle").value))
        values.update(
            {"drivetrain": vehicle.drivetrains[0], "train.n_axles": vehicle.n_axles},
            **{"train.locomotive_mass_kg": vehicle.locomotive_mass_kg},
            **{"actuator.torque_limit_nm": starting_motor_torque_nm(vehicle, load_drivetrain(vehicle.drivetrains[0]))},
        )
        cfg, settings = plant_config_from_parameters(values)
        try:
            rail = RailConditions(float(self.get_parameter("rail.gradient_improvement_s_m_per_axle").value))
        except ParameterError as exc:
            raise ParameterError(f"rail.gradient_improvement_s_m_per_axle: {exc}") from exc
        text = str(self.get_parameter("rail.axle_conditions").value)
        rail = RailConditions(rail.gradient_improvement_s_m_per_axle, RailConditions.parse_axle_conditions(text))
        load_shift = self.get_parameter("load_shift").value
        if not isinstance(load_shift, bool):
            raise ParameterError(f"load_shift must be true or false, got {load_shift!r}")
        self.session = s = VehicleDriveSession(vehicle, cfg, settings, rail, load_shift, self._t_node)
        n_in, n_sh = len(s.cfg.drivetrain.inertia_names), len(s.cfg.drivetrain.shaft_names)
        axles = range(1, vehicle.n_axles + 1)
        self._msgs = [convert.DriveMessages(n_in, n_sh) for _ in axles]
        channels = s.namespaces
        #: unless channel i is axle i, each channel's own feedback and speed messages (filled in place every step)
        self._grouped = not s.inverters.identity
        self._group_msgs = [(DriveFeedback(), VehicleSpeed()) for _ in channels] if self._grouped else []
        #: the axles' measured speeds and torque estimates of this step, and their group means (filled in place)
        self._axle_inputs, self._group_inputs_of = np.zeros((2, vehicle.n_axles)), np.zeros((2, len(channels)))
        self.pub_clock = self.publisher(tc.CLOCK)
        self.pub_feedback = [self.publisher(namespaced(tc.DRIVE_FEEDBACK, ns)) for ns in channels]
        self.pub_speed = [self.publisher(namespaced(tc.VEHICLE_SPEED, ns)) for ns in channels]
        self.pub_state = [self.publisher(axle_topic(tc.PLANT_STATE, i)) for i in axles]
        self.pub_info = [self.publisher(namespaced(tc.DRIVE_INFO, ns)) for ns in channels]
        self.pub_traction = self.publisher(tc.VEHICLE_TRACTION)
        self._traction = VehicleTraction()
        self.create_diagnostics()
        self.sub_command = [
            self.follow(
                namespaced(tc.TORQUE_COMMAND, ns),
                self._on_command_of(c, ns),
                tc.COMMAND_SUB_QOS.depth,
                decode=Decode.SCALARS,
            )
            for c, ns in enumerate(channels, start=1)
        ]
        self.timer(0.02, self._watch)
        self.timer(1.0, self.report_health, active_only=False)

    def activate_node(self) -> None:
        s = self.configured_session
        s.activate(time.monotonic())
        gear_ratio = s.vehicle_sim.model.dt.gear_ratio()
        for pub in self.pub_info:
            pub.publish(convert.drive_train_info(s.cfg.drivetrain, s.cfg.dt_s, gear_ratio, self._header()))

    def deactivate_node(self) -> None:
        """The drives are switched off mid-run: every axle's torque ramps to zero (every step published)."""
        s = self.configured_session
        if not s.done and s.started:
            steps = s.ramp(self.publish_step)
            self.get_logger().info(f"deactivated at step {s.step}: torque ramped to zero in {steps} steps")
        s.done = True
        self.report_health()

    # --- the session's DriveIO ------------------------------------------------------------------------
    @property
    def logger(self) -> Any:
        return self.get_logger()

    def publish_step(self) -> None:
        s = self.configured_session
        sim, stamp_ns = s.vehicle_sim, s.stamp_ns
        for i, msgs in enumerate(self._msgs):  # reused: filled in place
            msgs.fill(sim.outputs(i + 1), stamp_ns)
        inputs = self._group_inputs() if self._grouped else [(m.feedback, m.speed) for m in self._msgs]
        for c, (feedback, speed) in enumerate(inputs):  # every control unit's inputs first, then the others'
            self.pub_speed[c].publish(speed)
            self.pub_feedback[c].publish(feedback)
        s.published(time.monotonic())
        self.pub_clock.publish(self._msgs[0].clock)
        for i, msgs in enumerate(self._msgs):
            self.pub_state[i].publish(msgs.state)
        t = self._traction
        t.header.stamp = self._msgs[0].clock.clock
        t.step = self._msgs[0].state.step
        t.tractive_effort_demanded_n, t.tractive_effort_applied_n, t.tractive_effort_available_n = s.traction()
        t.axle_loads_n = sim.axle_loads_n.tolist()
        t.axle_tractive_forces_n = sim.current_tractive_forces_n.tolist()
        self.pub_traction.publish(t)

    def _group_inputs(self) -> list[tuple[DriveFeedback, VehicleSpeed]]:
        """Each inverter group's feedback (the mean of its machines' measured speeds and torque estimates) and
        the train's speed, stamped as the axles' messages of this step."""
        first, inverters = self._msgs[0], self.configured_session.inverters
        axle, group = self._axle_inputs, self._group_inputs_of
        for i, msgs in enumerate(self._msgs):
            axle[0, i], axle[1, i] = msgs.feedback.motor_speed_rad_s, msgs.feedback.electromagnetic_torque_nm
        inverters.combine(axle[0], out=group[0])
        inverters.combine(axle[1], out=group[1])
        for g, (feedback, speed) in enumerate(self._group_msgs):
            feedback.header.stamp, feedback.step = first.feedback.header.stamp, first.feedback.step
            feedback.motor_speed_rad_s, feedback.electromagnetic_torque_nm = float(group[0, g]), float(group[1, g])
            speed.header.stamp, speed.step = first.speed.header.stamp, first.speed.step
            speed.speed_m_s, speed.acceleration_m_s2 = first.speed.speed_m_s, first.speed.acceleration_m_s2
        return self._group_msgs

    def report_health(self) -> None:
        self.publish_health(self._header().stamp)

    def end_run(self) -> None:
        self.exit_code = max(self.exit_code, self.configured_session.exit_code)
        if self.lifecycle_label == "active":
            self.trigger_deactivate()

    # --- callbacks ------------------------------------------------------------------------------------
    def _header(self) -> Header:
        return Header(stamp=convert.stamp(self.configured_session.stamp_ns))

    def _on_command_of(self, channel: int, namespace: str) -> Any:
        def on_command(msg: TorqueCommand) -> None:
            s = self.configured_session
            s.on_channel_command(channel, int(msg.step), float(msg.torque_reference_nm), time.monotonic(), self)

        on_command.__name__ = f"on_command_{namespace.strip('/')}"
        return on_command

    def _watch(self) -> None:
        """Every 20 ms: the authority rule on every axle, then the start handshake or the command timeout."""
        s, now = self.configured_session, time.monotonic()
        commanders = [endpoints_of(self, sub.topic_name) for sub in self.sub_command]
        if (message := s.check_authorities(commanders, now)) is not None:
            s.on_fault(message, self)
        if s.done or s.authority_fault_since_s is not None:
            return
        try:
            if s.started:
                return s.check_timeout(now)
            states = [pub.get_subscription_count() for pub in self.pub_state]
            per_channel = [
                (
                    self.pub_clock.get_subscription_count(),
                    self.pub_feedback[c].get_subscription_count(),
                    self.pub_speed[c].get_subscription_count(),
                    min(states[a - 1] for a in members),
                    self.sub_command[c].publisher_count,
                )
                for c, members in enumerate(s.inverters.groups)
            ]
            matched = all(s.readers_matched(*counts) for counts in per_channel)
            me, domain = self.get_fully_qualified_name(), self.context.get_domain_id()
            clocks = lambda: endpoints_of(self, self.pub_clock.topic_name)  # noqa: E731
            started = s.try_start(now, matched, clocks, me, domain)
        except TractionError as exc:
            return s.on_fault(str(exc), self)
        if started is not None:
            self.get_logger().info(
                f"{started} ({s.n_axles} axles of {s.vehicle.name}, {s.vehicle.control.value} control)"
            )
            self.publish_step()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m traction_plant.vehicle_node``; the last stdout line is the summary."""
    return spin_managed(VehiclePlantNode, "plant", args)


if __name__ == "__main__":
    sys.exit(main())
