"""Monitor node: the rclpy adapter of :class:`traction_monitor.session.MonitorSession`.

Subscribes ``plant/state`` (or ``estimator/virtual_sensors`` with ``source: virtual``, and ``plant/state`` for
labels only with ``simulation_labels: true``), ``estimator/reduced_model``
and ``controller/status``; publishes once per ``publish_period_s`` (latched) ``monitor/load_spectrum`` (Fig. 8.5a),
``monitor/gradient_spectrum`` (Fig. 8.5b), ``monitor/load_cycles`` (rainflow cycles of T67 over wheel slip,
Fig. 8.4) and ``/diagnostics`` (maintenance findings and the monitor's health). Samples are buffered in the
callbacks and analysed in the timer, so the control loop is never waited on. *Deactivate* runs the final analysis,
publishes the final histograms and adds the run's Miner damage to ``damage_state_file`` (per axle, across runs).
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

from traction_msgs.msg import (
    ControllerStatus,
    DriveTrainInfo,
    ReducedModel,
    VehicleSpeed,
    VirtualSensors,
)

import traction_contract as tc
from traction_contract import convert
from traction_contract.cdr import drive_train_state_from_cdr
from traction_monitor.session import PARAMETERS, RANGES, MonitorSession, MonitorSettings, Source, vehicle_label
from traction_runtime.findings import axle_of
from traction_runtime.follow import Decode
from traction_runtime.lifecycle import ManagedNode
from traction_runtime.spin import spin_managed
from traction_runtime.timebase import join_ns

HISTOGRAMS = {
    "load_spectrum": tc.LOAD_SPECTRUM,
    "gradient_spectrum": tc.GRADIENT_SPECTRUM,
    "load_cycles": tc.LOAD_CYCLES,
}


class MonitorNode(ManagedNode[MonitorSession]):
    """Histogram and maintenance monitor of one axle (a managed node; module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("monitor", **kwargs)
        self.declare_table(PARAMETERS, RANGES)
        self.status: ControllerStatus | None = None

    def configure_node(self) -> None:
        v = self.values_of(PARAMETERS)
        v["source"], v["axle"] = Source.parse(str(v["source"])), axle_of(self.get_namespace(), str(v["axle"]))
        settings = MonitorSettings(**{**v, **{k: float(v[k]) for k in RANGES}})
        self.session = MonitorSession(settings, time.monotonic())
        if settings.source is Source.PLANT:
            # raw: the six fields it reads, taken from the CDR (rclpy would build the whole message)
            self.follow(tc.PLANT_STATE, self._on_state, tc.INPUT_QOS.depth, raw=True)
        else:
            self.follow(tc.VIRTUAL_SENSORS, self._on_virtual, tc.INPUT_QOS.depth, decode=Decode.CDR)
            if settings.simulation_labels:  # a vehicle has no plant/state: nothing subscribed it does not need
                self.follow(tc.PLANT_STATE, self._on_label, tc.INPUT_QOS.depth, raw=True)
            self.follow(
                tc.VEHICLE_SPEED, self._on_speed, tc.COMMAND_SUB_QOS.depth, history=False, decode=Decode.SCALARS
            )
            self.follow(tc.DRIVE_INFO, self._on_info, tc.LATCHED_QOS.depth)
        self._ground_m_s = self._wheel_radius_m = math.nan
        self.follow(tc.REDUCED_MODEL, self._on_model, tc.LATCHED_QOS.depth)
        self.follow(tc.CONTROLLER_STATUS, self._on_status, tc.LATCHED_QOS.depth)
        self.pubs = {name: self.publisher(topic) for name, topic in HISTOGRAMS.items()}
        self.create_diagnostics(lifecycle=True)
        # every publish_period_s of the input's (simulation) time; by the wall clock only while no input comes
        self.timer(
            settings.publish_period_s, lambda: self.tick() if self.configured_session.stale(time.monotonic()) else None
        )

    def deactivate_node(self) -> None:
        """The final analysis and histograms (published while still active), the damage saved, once per run."""
        if self.configured_session.close():
            self._publish()

    @property
    def axle(self) -> str:
        """The ``axle`` parameter, else the namespace's (:func:`traction_runtime.findings.axle_of`)."""
        return self.configured_session.settings.axle if self.session is not None else super().axle

    def at_exit(self) -> None:
        if self.session is not None:
            self.session.close()

    # --- inputs ---------------------------------------------------------------------------------------
    def _slowed(self) -> None:
        """The test option ``test_callback_delay_s``: a monitor slowed on purpose (a sleep, never a busy wait)."""
        delay = self.configured_session.settings.test_callback_delay_s
        if delay > 0:
            time.sleep(delay)

    def _on_state(self, data: bytes) -> None:
        self._slowed()
        m = drive_train_state_from_cdr(data)
        t67, t45 = m.wheelset_shaft_torque_nm, m.hollow_shaft_torque_nm
        slip, grad = m.indirect_wheel_slip_m_s, m.indirect_adhesion_gradient_s_m
        self.configured_session.sample(m.step, m.stamp_ns, t67, t45, slip, grad, time.monotonic())
        if self.configured_session.due():
            self.tick()

    def _on_label(self, data: bytes) -> None:
        m = drive_train_state_from_cdr(data)
        self.configured_session.label(m.step, m.indirect_wheel_slip_m_s, m.indirect_adhesion_gradient_s_m)

    def _on_virtual(self, m: VirtualSensors) -> None:
        self._slowed()
        stamp_ns = join_ns(m.header.stamp.sec, m.header.stamp.nanosec)
        grad = math.nan if self.status is None else float(self.status.adhesion_gradient_estimate_s_m)
        vehicle = vehicle_label(m.indirect_wheel_speed_rad_s, self._wheel_radius_m, self._ground_m_s, grad)
        t67, t45 = m.wheelset_shaft_torque_nm, m.hollow_shaft_torque_nm
        self.configured_session.virtual(m.step, stamp_ns, t67, t45, time.monotonic(), vehicle)
        if self.configured_session.due():
            self.tick()

    def _on_speed(self, m: VehicleSpeed) -> None:
        self._ground_m_s = float(m.speed_m_s)

    def _on_info(self, m: DriveTrainInfo) -> None:
        self._wheel_radius_m = float(m.wheel_radius_m)

    def _on_model(self, m: ReducedModel) -> None:
        self.configured_session.model(float(m.rubber_stiffness_ratio), float(m.wheel_radius_ratio))

    def _on_status(self, m: ControllerStatus) -> None:
        self.status = m

    # --- outputs --------------------------------------------------------------------------------------
    def _publish(self) -> None:
        stamp = convert.stamp(self.configured_session.stamp_ns)  # like its input: simulation time in lockstep runs
        for name, data in self.configured_session.histograms().items():
            self.pubs[name].publish(convert.histogram(data, stamp))
        self.publish_health(stamp)

    def tick(self) -> None:
        """Periodic analysis and publication."""
        self.configured_session.analyse()
        self._publish()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m traction_monitor.node``."""
    return spin_managed(MonitorNode, "monitor", args)


if __name__ == "__main__":
    sys.exit(main())
