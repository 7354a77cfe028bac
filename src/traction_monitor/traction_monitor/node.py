"""Monitor node: spectra, load cycles and maintenance diagnostics from the graph's topics.

Subscribes ``plant/state`` (or ``estimator/virtual_sensors`` with
``source: virtual``), ``estimator/reduced_model`` and ``controller/status``;
publishes once per ``publish_period_s`` (latched)

* ``monitor/load_spectrum``: event counts of the normalised T67 peak amplitude (Fig. 8.5a),
* ``monitor/gradient_spectrum``: event counts per 0.01 s/m of adhesion gradient (Fig. 8.5b),
* ``monitor/load_cycles``: rainflow cycles of T67, amplitude over wheel slip (Fig. 8.4),

and ``/diagnostics`` with the maintenance findings and the monitor's health.
Samples are buffered in the callbacks and analysed in the timer, so the
control loop is never waited on; the analysis is chunk-independent, so a
replay reproduces the histograms exactly. The Miner damage is added to
``damage_state_file`` at shutdown (per axle, across runs).
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from traction_msgs.msg import (
    ControllerStatus,
    DriveTrainState,
    Histogram,
    ReducedModel,
    VirtualSensors,
)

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
)
from traction_monitor.analysis import (
    DamageState,
    EventDetectorConfig,
    LoadCycleCounter,
    VibrationEventDetector,
    amplitude_spectrum,
    gradient_spectrum,
)
from traction_monitor.maintenance import Finding, Level, assess
from traction_plant.errors import ParameterError
from traction_plant.managed import ManagedNode, spin_managed
from traction_plant.timebase import split_ns

#: transient-local like the plant's writers: a late side of discovery still gets step 0 on


class MonitorNode(ManagedNode):
    """Histogram and maintenance monitor of one axle (a managed node).

    *configure* reads the parameters and the damage state; *activate* starts the
    analysis; *deactivate* (and shutdown) runs the final analysis, publishes the final
    histograms and adds the run's damage to ``damage_state_file``.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("monitor", **kwargs)
        self.declare_parameter("source", "plant")
        self.declare_parameter("axle", "axle1")
        self.declare_parameter("damage_state_file", "")
        self.declare_parameter("publish_period_s", 1.0)
        self.declare_parameter("event_threshold_nm", 10_000.0)
        self.declare_parameter("reference_max_nm", 0.0)
        self.declare_parameter("stale_after_s", 2.0)
        self.closed = True

    def configure_node(self) -> None:
        self.source = str(self.get_parameter("source").value)
        if self.source not in ("plant", "virtual"):
            raise ParameterError(f"parameter source must be 'plant' or 'virtual', got {self.source!r}")
        self.axle = str(self.get_parameter("axle").value)
        self.damage_file = str(self.get_parameter("damage_state_file").value)
        period = float(self.get_parameter("publish_period_s").value)
        if not 0.01 <= period <= 3600:
            raise ParameterError(f"parameter publish_period_s must be in [0.01, 3600], got {period!r}")
        threshold = float(self.get_parameter("event_threshold_nm").value)
        self.reference_max = float(self.get_parameter("reference_max_nm").value) or None
        self.stale_after_s = float(self.get_parameter("stale_after_s").value)
        self.damage = DamageState.load(self.damage_file, self.axle) if self.damage_file else None
        self.detector = VibrationEventDetector(EventDetectorConfig(start_threshold_nm=threshold))
        self.t67 = LoadCycleCounter()
        self.t45 = LoadCycleCounter()
        self._buf: dict[str, list[float]] = {"t67": [], "t45": [], "slip": [], "grad": []}
        self._last_step = -1
        self.first_step = -1
        self.step_gaps = 0
        self.samples = 0
        self._last_sample_time = time.monotonic()
        self.model: ReducedModel | None = None
        self.status: ControllerStatus | None = None
        self._stamp_ns = 0
        self._labels: dict[int, tuple[float, float]] = {}
        if self.source == "plant":
            self.subscription(DriveTrainState, PLANT_STATE.name, self._on_state, INPUT_QOS)
        else:
            self.subscription(VirtualSensors, VIRTUAL_SENSORS.name, self._on_virtual, INPUT_QOS)
            self.subscription(DriveTrainState, PLANT_STATE.name, self._on_state_labels, INPUT_QOS)
        self.subscription(ReducedModel, REDUCED_MODEL.name, self._on_model, LATCHED_QOS)
        self.subscription(ControllerStatus, CONTROLLER_STATUS.name, self._on_status, LATCHED_QOS)
        self.pub_load = self.create_lifecycle_publisher(Histogram, LOAD_SPECTRUM.name, LATCHED_QOS)
        self.pub_grad = self.create_lifecycle_publisher(Histogram, GRADIENT_SPECTRUM.name, LATCHED_QOS)
        self.pub_cycles = self.create_lifecycle_publisher(Histogram, LOAD_CYCLES.name, LATCHED_QOS)
        self.pub_diag = self.create_lifecycle_publisher(DiagnosticArray, DIAGNOSTICS.name, CONTROL_QOS)
        self.timer(period, self.tick)
        self.closed = False

    def deactivate_node(self) -> None:
        """The final analysis and histograms (published while still active), the damage saved."""
        self.close(publish=True)

    # --- inputs ------------------------------------------------------------------------------
    def _sample(self, step: int, stamp: Any, t67: float, t45: float, slip: float, grad: float) -> None:
        if self._last_step >= 0 and step != self._last_step + 1:
            self.step_gaps += 1
        if self.samples == 0:
            self.first_step = step
        self._last_step = step
        self._buf["t67"].append(t67)
        self._buf["t45"].append(t45)
        self._buf["slip"].append(slip)
        self._buf["grad"].append(grad)
        self.samples += 1
        self._stamp_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        self._last_sample_time = time.monotonic()

    def _on_state(self, m: DriveTrainState) -> None:
        self._sample(
            m.step,
            m.header.stamp,
            m.wheelset_shaft_torque_nm,
            m.hollow_shaft_torque_nm,
            m.indirect_wheel_slip_m_s,
            m.indirect_adhesion_gradient_s_m,
        )

    def _on_state_labels(self, m: DriveTrainState) -> None:
        self._labels[m.step] = (m.indirect_wheel_slip_m_s, m.indirect_adhesion_gradient_s_m)
        if len(self._labels) > 10_000:
            self._labels.pop(next(iter(self._labels)))

    def _on_virtual(self, m: VirtualSensors) -> None:
        slip, grad = self._labels.pop(m.step, (float("nan"), float("nan")))
        self._sample(m.step, m.header.stamp, m.wheelset_shaft_torque_nm, m.hollow_shaft_torque_nm, slip, grad)

    def _on_model(self, m: ReducedModel) -> None:
        self.model = m

    def _on_status(self, m: ControllerStatus) -> None:
        self.status = m

    # --- analysis and outputs ----------------------------------------------------------------
    def analyse(self, final: bool = False) -> None:
        """Feed the buffered samples to the detector and the cycle counters."""
        buf = {k: np.asarray(v) for k, v in self._buf.items()}
        for v in self._buf.values():
            v.clear()
        if buf["t67"].size:
            self.detector.feed(buf["t67"], buf["slip"], buf["grad"])
            self.t67.feed(buf["t67"], buf["slip"])
            self.t45.feed(buf["t45"], buf["slip"])
        if final:
            self.detector.finish()
            self.t67.finish()
            self.t45.finish()

    def _histogram(self, quantity: str, unit: str, edges: Any, counts: Any, events: int) -> Histogram:
        h = Histogram(quantity=quantity, unit=unit, events=int(events))
        h.header.stamp.sec, h.header.stamp.nanosec = split_ns(self._stamp_ns)
        h.bin_edges = [float(x) for x in edges]
        h.counts = [float(x) for x in np.ravel(counts)]
        return h

    def histograms(self) -> tuple[Histogram, Histogram, Histogram]:
        """The three histogram messages of the current state."""
        evs = self.detector.events
        amp = amplitude_spectrum(evs, self.reference_max)
        grad = gradient_spectrum(evs)
        amp_counts = np.round(amp.occurrence_percent * amp.events / 100.0)
        grad_counts = np.round(grad.occurrence_percent * grad.events / 100.0)
        load = self._histogram("wheelset_shaft_torque_amplitude", "1", amp.bin_edges, amp_counts, amp.events)
        gr = self._histogram("adhesion_gradient", "s/m", grad.bin_edges, grad_counts, grad.events)
        t67 = self.t67
        cyc = self._histogram("indirect_wheel_slip", "m/s", t67.slip_edges_m_s, t67.load_histogram, int(t67.cycles))
        cyc.y_quantity, cyc.y_unit = "wheelset_shaft_torque_cycle_amplitude", "N*m"
        cyc.y_bin_edges = [float(x) for x in self.t67.amplitude_edges_nm]
        return load, gr, cyc

    def findings(self) -> list[Finding]:
        """Maintenance findings and the monitor's own health."""
        prior_ws = self.damage.wheelset_shaft_damage if self.damage else 0.0
        prior_hs = self.damage.hollow_shaft_damage if self.damage else 0.0
        cr = self.model.rubber_stiffness_ratio if self.model else None
        rw = self.model.wheel_radius_ratio if self.model else None
        out = assess(cr, rw, prior_ws + self.t67.damage, prior_hs + self.t45.damage)
        age = time.monotonic() - self._last_sample_time
        topic = PLANT_STATE.name if self.source == "plant" else VIRTUAL_SENSORS.name
        if self.samples == 0:
            health = Finding("monitor", Level.WARN, f"no {topic} received yet", {})
        elif age > self.stale_after_s:
            health = Finding("monitor", Level.WARN, f"no {topic} for {age:.1f} s (publisher missing?)", {})
        elif self.step_gaps:
            health = Finding("monitor", Level.WARN, f"{self.step_gaps} gaps in the step sequence", {})
        else:
            health = Finding("monitor", Level.OK, "receiving", {})
        health.values.update(samples=str(self.samples), events=str(len(self.detector.events)))
        return [health, *out]

    def tick(self) -> None:
        """Periodic analysis and publication."""
        self.analyse()
        for pub, msg in zip((self.pub_load, self.pub_grad, self.pub_cycles), self.histograms(), strict=True):
            pub.publish(msg)
        arr = DiagnosticArray()
        # stamped like its input: simulation time in lockstep runs
        arr.header.stamp.sec, arr.header.stamp.nanosec = split_ns(self._stamp_ns)
        prefix = self.get_fully_qualified_name()
        for f in self.findings():
            st = DiagnosticStatus(name=f"{prefix}: {f.name}", message=f.message, hardware_id=self.axle)
            st.level = bytes([int(f.level)])
            st.values = [KeyValue(key=k, value=v) for k, v in f.values.items()]
            arr.status.append(st)
        self.pub_diag.publish(arr)

    def summary(self) -> dict[str, Any]:
        """Events, spectra and damage as a JSON-ready dict (printed at exit)."""
        load, grad, _cycles = self.histograms()
        evs = self.detector.events
        return {
            "samples": self.samples,
            "first_step": self.first_step,
            "last_step": self._last_step,
            "step_gaps": self.step_gaps,
            "events": len(evs),
            "max_t67_amplitude_nm": max((e.peak_amplitude_nm for e in evs), default=0.0),
            "mean_t67_amplitude_nm": float(np.mean([e.peak_amplitude_nm for e in evs])) if evs else 0.0,
            "event_list": [
                {
                    "start_s": e.start_s,
                    "end_s": e.end_s,
                    "peak_amplitude_nm": e.peak_amplitude_nm,
                    "sigma_1_s": e.sigma_1_s,
                    "frequency_hz": e.frequency_hz,
                    "gradient_s_m": e.gradient_s_m,
                }
                for e in evs
            ],
            "load_spectrum": list(load.counts),
            "gradient_spectrum": list(grad.counts),
            "t67_cycles": self.t67.cycles,
            "t67_damage": self.t67.damage,
            "t45_damage": self.t45.damage,
            "findings": [{"name": f.name, "level": f.level.name, "message": f.message} for f in self.findings()],
        }

    def close(self, publish: bool = True) -> None:
        """Final analysis, a last publication, and the damage added to the axle's state file (once per run)."""
        if self.closed:
            return
        self.closed = True
        self.analyse(final=True)
        if publish:
            self.tick()
        if self.damage is not None:
            self.damage.wheelset_shaft_damage += self.t67.damage
            self.damage.hollow_shaft_damage += self.t45.damage
            self.damage.runs += 1
            self.damage.save(self.damage_file)


def _finish(node: MonitorNode) -> dict[str, Any] | None:
    if not hasattr(node, "detector"):
        return {"error": node.last_error}
    node.close(publish=False)
    return node.summary()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m traction_monitor.node``."""
    return spin_managed(MonitorNode, "monitor", args, _finish)


if __name__ == "__main__":
    sys.exit(main())
