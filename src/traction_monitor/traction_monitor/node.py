"""Monitor node: the thin rclpy adapter around :class:`traction_monitor.session.MonitorSession`.

Subscribes ``plant/state`` (or ``estimator/virtual_sensors`` with ``source: virtual``), ``estimator/reduced_model``
and ``controller/status``; publishes once per ``publish_period_s`` (latched) ``monitor/load_spectrum`` (Fig. 8.5a),
``monitor/gradient_spectrum`` (Fig. 8.5b), ``monitor/load_cycles`` (rainflow cycles of T67 over wheel slip,
Fig. 8.4) and ``/diagnostics`` (maintenance findings and the monitor's health). Samples are buffered in the
callbacks and analysed in the timer, so the control loop is never waited on. *Deactivate* runs the final analysis,
publishes the final histograms and adds the run's Miner damage to ``damage_state_file`` (per axle, across runs).
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from traction_msgs.msg import ControllerStatus, DriveTrainState, Histogram, ReducedModel, VirtualSensors

from traction_contract import (
    CONTROL_QOS,
    CONTROLLER_STATUS,
    DIAGNOSTICS,
    GRADIENT_SPECTRUM,
    INPUT_QOS,
    LATCHED_QOS,
    LOAD_CYCLES,
    LOAD_SPECTRUM,
    PLANT_STATE,
    REDUCED_MODEL,
    VIRTUAL_SENSORS,
    convert,
)
from traction_monitor.session import MonitorSession, MonitorSettings, Source
from traction_plant.managed import ManagedNode, spin_managed
from traction_plant.timebase import join_ns, split_ns

DEFAULTS = MonitorSettings()


class MonitorNode(ManagedNode):
    """Histogram and maintenance monitor of one axle (a managed node; module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("monitor", **kwargs)
        for name in MonitorSettings.__dataclass_fields__:
            default = getattr(DEFAULTS, name)
            self.declare_parameter(name, default.value if isinstance(default, Source) else default)
        self.session: MonitorSession | None = None
        self.status: ControllerStatus | None = None

    def configure_node(self) -> None:
        v = {n: self.get_parameter(n).value for n in MonitorSettings.__dataclass_fields__}
        numbers = ("publish_period_s", "event_threshold_nm", "reference_max_nm", "stale_after_s")
        settings = MonitorSettings(
            **{**v, "source": Source.parse(str(v["source"])), **{k: float(v[k]) for k in numbers}}
        )
        self.session = s = MonitorSession(settings, time.monotonic())
        if settings.source is Source.PLANT:
            self.subscription(DriveTrainState, PLANT_STATE.name, self._on_state, INPUT_QOS)
        else:
            self.subscription(VirtualSensors, VIRTUAL_SENSORS.name, self._on_virtual, INPUT_QOS)
            self.subscription(DriveTrainState, PLANT_STATE.name, self._on_label, INPUT_QOS)
        self.subscription(ReducedModel, REDUCED_MODEL.name, self._on_model, LATCHED_QOS)
        self.subscription(ControllerStatus, CONTROLLER_STATUS.name, self._on_status, LATCHED_QOS)
        self.pubs = {
            name: self.create_lifecycle_publisher(Histogram, topic.name, LATCHED_QOS)
            for name, topic in (
                ("load_spectrum", LOAD_SPECTRUM),
                ("gradient_spectrum", GRADIENT_SPECTRUM),
                ("load_cycles", LOAD_CYCLES),
            )
        }
        self.pub_diag = self.create_lifecycle_publisher(DiagnosticArray, DIAGNOSTICS.name, CONTROL_QOS)
        self.timer(s.settings.publish_period_s, self.tick)

    @property
    def s(self) -> MonitorSession:
        assert self.session is not None, "not configured"
        return self.session

    def deactivate_node(self) -> None:
        """The final analysis and histograms (published while still active), the damage saved, once per run."""
        if self.s.close():
            self._publish()

    # --- inputs ---------------------------------------------------------------------------------------
    def _on_state(self, m: DriveTrainState) -> None:
        self.s.sample(
            m.step,
            join_ns(m.header.stamp.sec, m.header.stamp.nanosec),
            m.wheelset_shaft_torque_nm,
            m.hollow_shaft_torque_nm,
            m.indirect_wheel_slip_m_s,
            m.indirect_adhesion_gradient_s_m,
            time.monotonic(),
        )

    def _on_label(self, m: DriveTrainState) -> None:
        self.s.label(m.step, m.indirect_wheel_slip_m_s, m.indirect_adhesion_gradient_s_m)

    def _on_virtual(self, m: VirtualSensors) -> None:
        stamp_ns = join_ns(m.header.stamp.sec, m.header.stamp.nanosec)
        self.s.virtual(m.step, stamp_ns, m.wheelset_shaft_torque_nm, m.hollow_shaft_torque_nm, time.monotonic())

    def _on_model(self, m: ReducedModel) -> None:
        self.s.model(float(m.rubber_stiffness_ratio), float(m.wheel_radius_ratio))

    def _on_status(self, m: ControllerStatus) -> None:
        self.status = m

    # --- outputs --------------------------------------------------------------------------------------
    def _stamp(self) -> Time:
        sec, nanosec = split_ns(self.s.stamp_ns)  # like its input: simulation time in lockstep runs
        return Time(sec=sec, nanosec=nanosec)

    def histograms(self) -> dict[str, Histogram]:
        """The three histogram messages of the current state."""
        s, out = self.s, {}
        units = {
            "load_spectrum": ("wheelset_shaft_torque_amplitude", "1"),
            "gradient_spectrum": ("adhesion_gradient", "s/m"),
        }
        for name, (edges, counts, events) in s.spectra().items():
            quantity, unit = units[name]
            out[name] = Histogram(
                quantity=quantity,
                unit=unit,
                events=int(events),
                bin_edges=[float(x) for x in edges],
                counts=[float(x) for x in np.ravel(counts)],
            )
        t67 = s.t67
        out["load_cycles"] = Histogram(
            quantity="indirect_wheel_slip",
            unit="m/s",
            events=int(t67.cycles),
            bin_edges=[float(x) for x in t67.slip_edges_m_s],
            counts=[float(x) for x in np.ravel(t67.load_histogram)],
            y_quantity="wheelset_shaft_torque_cycle_amplitude",
            y_unit="N*m",
            y_bin_edges=[float(x) for x in t67.amplitude_edges_nm],
        )
        for h in out.values():
            h.header.stamp = self._stamp()
        return out

    def _publish(self) -> None:
        for name, msg in self.histograms().items():
            self.pubs[name].publish(msg)
        prefix, axle = self.get_fully_qualified_name(), self.s.settings.axle
        statuses = [
            convert.diagnostic_status(f"{prefix}: {f.name}", bytes([int(f.level)]), f.message, f.values, axle)
            for f in self.s.findings(time.monotonic())
        ]
        self.pub_diag.publish(convert.diagnostic_array(statuses, self._stamp()))

    def tick(self) -> None:
        """Periodic analysis and publication."""
        self.s.analyse()
        self._publish()

    def summary(self) -> dict[str, Any]:
        """Events, spectra and damage as a JSON-ready dict (printed at exit)."""
        return self.s.summary(time.monotonic()) if self.session is not None else {"error": self.last_error}


def _finish(node: MonitorNode) -> dict[str, Any]:
    if node.session is not None:
        node.session.close()
    return node.summary()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m traction_monitor.node``."""
    return spin_managed(MonitorNode, "monitor", args, _finish)


if __name__ == "__main__":
    sys.exit(main())
