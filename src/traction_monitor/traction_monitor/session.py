"""One axle's monitoring session without ROS: sample buffering, gap detection, analysis, health and damage.

The monitor node (:mod:`traction_monitor.node`) converts messages and
publishes; :class:`MonitorSession` decides. Samples are buffered as they
arrive (:meth:`MonitorSession.sample`) and analysed in chunks
(:meth:`MonitorSession.analyse`): the event detector and the rainflow
counters are chunk-independent, so a replay reproduces the histograms. A
step that is not the previous one + 1 is a gap. With ``source: virtual`` the
T67 / T45 come from ``estimator/virtual_sensors`` and the slip and gradient
labels from ``plant/state`` of the same step (:meth:`MonitorSession.label`).
Times are monotonic seconds passed in by the caller.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from traction_contract.errors import ParameterError
from traction_monitor.analysis import (
    EventDetectorConfig,
    VibrationEvent,
    VibrationEventDetector,
    amplitude_spectrum,
    gradient_spectrum,
)
from traction_monitor.fatigue import DamageState, LoadCycleCounter
from traction_monitor.maintenance import Finding, Level, assess
from traction_runtime.timebase import seconds_to_ns
from traction_runtime.validation import require_positive

#: labels kept for virtual samples not yet received (10 s at 1 kHz)
LABELS_KEPT = 10_000


class Source(enum.Enum):
    """Where the shaft torques come from."""

    PLANT = "plant"
    VIRTUAL = "virtual"

    @classmethod
    def parse(cls, text: str) -> Source:
        """``plant`` / ``virtual``; anything else is a :class:`ParameterError` naming the value."""
        try:
            return cls(text)
        except ValueError:
            raise ParameterError(f"parameter source must be 'plant' or 'virtual', got {text!r}") from None


def _floats(values: Any) -> list[float]:
    return [float(x) for x in np.ravel(values)]


@dataclass(frozen=True)
class HistogramData:
    """One ``traction_msgs/Histogram`` (its field names; the counts row-major for 2-D)."""

    quantity: str
    unit: str
    bin_edges: list[float]
    counts: list[float]
    events: int
    y_quantity: str = ""
    y_unit: str = ""
    y_bin_edges: list[float] = field(default_factory=list)
    #: 1-D: what lies below the first / above the last edge (the counts, underflow and overflow sum to events)
    underflow: float = 0.0
    overflow: float = 0.0


@dataclass(frozen=True)
class MonitorSettings:
    """Validated monitor parameters."""

    source: Source = Source.PLANT
    #: ``source: virtual`` in a simulation: the slip and gradient labels from ``plant/state`` too (a vehicle has
    #: no ``plant/state``: its labels come from ``vehicle/speed`` and ``drive/info``)
    simulation_labels: bool = False
    axle: str = "axle1"
    damage_state_file: str = ""
    publish_period_s: float = 1.0
    event_threshold_nm: float = 10_000.0
    reference_max_nm: float = 0.0
    stale_after_s: float = 2.0
    #: test option: a sleep in every input callback (a slowed diagnostics process: it must delay no other node)
    test_callback_delay_s: float = 0.0

    def __post_init__(self) -> None:
        if not 0.01 <= self.publish_period_s <= 3600:
            raise ParameterError(f"parameter publish_period_s must be in [0.01, 3600], got {self.publish_period_s!r}")
        for name in ("event_threshold_nm", "reference_max_nm", "stale_after_s", "test_callback_delay_s"):
            require_positive(f"parameter {name}", getattr(self, name), allow_zero=True)

    @property
    def input_topic(self) -> str:
        """The topic the shaft torques come from (for the health text)."""
        return "plant/state" if self.source is Source.PLANT else "estimator/virtual_sensors"


#: the monitor node's parameters: ``name: (default, description)`` (the defaults of :class:`MonitorSettings`;
#: ``axle`` '' = the last segment of the node's namespace, ``axle1`` without one)
PARAMETERS: dict[str, tuple[Any, str]] = {
    "source": (
        "plant",
        "where the shaft torques come from: plant (plant/state) or virtual (estimator/virtual_sensors)",
    ),
    "simulation_labels": (
        False,
        "source virtual: also read plant/state for a simulation's slip and gradient labels (false on a vehicle)",
    ),
    "axle": ("", "the axle's name in the damage state file and hardware_id ('' = from the namespace: /axle2 -> axle2)"),
    "damage_state_file": ("", "JSON file the run's Miner damage is added to, per axle, across runs ('' = none)"),
    "publish_period_s": (1.0, "period of the histograms and /diagnostics, s"),
    "event_threshold_nm": (10_000.0, "T67 envelope that starts a vibration event, N*m"),
    "reference_max_nm": (0.0, "normalisation of the load spectrum's amplitude axis, N*m (0 = the largest event)"),
    "stale_after_s": (2.0, "no input for this long is reported (WARN), s"),
    "test_callback_delay_s": (
        0.0,
        "test option: sleep this long in every input callback (a slowed diagnostics process), s; 0 on a vehicle",
    ),
}
#: the inclusive range of each numeric parameter
RANGES: dict[str, tuple[float, float]] = {
    "publish_period_s": (0.01, 3600.0),
    "event_threshold_nm": (0.0, 1e8),
    "reference_max_nm": (0.0, 1e8),
    "stale_after_s": (0.0, 1e5),
    "test_callback_delay_s": (0.0, 0.1),
}


def vehicle_label(
    indirect_wheel_speed_rad_s: float, wheel_radius_m: float, ground_speed_m_s: float, gradient_s_m: float
) -> tuple[float, float]:
    """The slip and gradient of a virtual sample on a vehicle (no ``plant/state``): the slip of the indirectly
    driven wheel, ``omega_i * r_w - v`` (the virtual sensor's wheel speed, ``drive/info``'s wheel radius and
    ``vehicle/speed``'s ground speed; Sec. 2.1, Eq. 2.17), and the controller's estimate of dmu/dDv
    (``controller/status``, Sec. 6.1). NaN where an input is missing."""
    return indirect_wheel_speed_rad_s * wheel_radius_m - ground_speed_m_s, gradient_s_m


class MonitorSession:
    """The state of one axle's monitor (module docstring)."""

    def __init__(self, settings: MonitorSettings, now_s: float) -> None:
        self.settings = settings
        s = settings
        self.damage = DamageState.load(s.damage_state_file, s.axle) if s.damage_state_file else None
        self.detector = VibrationEventDetector(EventDetectorConfig(start_threshold_nm=s.event_threshold_nm))
        #: the events of the last analysis (:meth:`events`), cleared by :meth:`analyse`
        self._events: list[VibrationEvent] | None = None
        self.t67 = LoadCycleCounter()
        self.t45 = LoadCycleCounter()
        self._buf: dict[str, list[float]] = {"t67": [], "t45": [], "slip": [], "grad": []}
        self._labels: dict[int, tuple[float, float]] = {}
        self.last_step = -1
        self.first_step = -1
        self.step_gaps = 0
        self.samples = 0
        self.last_sample_s = now_s
        self.stamp_ns = 0
        self._period_ns = max(1, seconds_to_ns(settings.publish_period_s))
        self._next_publish_ns = self._period_ns
        self.rubber_stiffness_ratio: float | None = None
        self.wheel_radius_ratio: float | None = None
        self.closed = False

    # --- inputs ---------------------------------------------------------------------------------
    def sample(
        self, step: int, stamp_ns: int, t67_nm: float, t45_nm: float, slip_m_s: float, grad_s_m: float, now_s: float
    ) -> None:
        """One sample of the shaft torques with its slip and gradient labels; a step gap is counted."""
        if self.last_step >= 0 and step != self.last_step + 1:
            self.step_gaps += 1
        if self.samples == 0:
            self.first_step = step
        self.last_step = step
        b = self._buf
        b["t67"].append(t67_nm)
        b["t45"].append(t45_nm)
        b["slip"].append(slip_m_s)
        b["grad"].append(grad_s_m)
        self.samples += 1
        self.stamp_ns, self.last_sample_s = stamp_ns, now_s

    def label(self, step: int, slip_m_s: float, grad_s_m: float) -> None:
        """``plant/state``'s slip and gradient of ``step``, waiting for the virtual sample of that step."""
        self._labels[step] = (slip_m_s, grad_s_m)
        if len(self._labels) > LABELS_KEPT:
            self._labels.pop(next(iter(self._labels)))

    def virtual(
        self,
        step: int,
        stamp_ns: int,
        t67_nm: float,
        t45_nm: float,
        now_s: float,
        vehicle: tuple[float, float] = (math.nan, math.nan),
    ) -> None:
        """A virtual-sensor sample; its labels are ``plant/state``'s of the same step (a simulation), else
        ``vehicle`` (:func:`vehicle_label`: on a vehicle there is no ``plant/state``), NaN if neither."""
        slip, grad = self._labels.pop(step, vehicle)
        self.sample(step, stamp_ns, t67_nm, t45_nm, slip, grad, now_s)

    def model(self, rubber_stiffness_ratio: float, wheel_radius_ratio: float) -> None:
        """The latest reduced model's wear estimate (``estimator/reduced_model``)."""
        self.rubber_stiffness_ratio, self.wheel_radius_ratio = rubber_stiffness_ratio, wheel_radius_ratio

    # --- analysis -------------------------------------------------------------------------------
    def analyse(self, final: bool = False) -> None:
        """Feed the buffered samples to the detector and the cycle counters (``final``: close open events)."""
        self._events = None  # the detector moves on: the event under way is analysed again when asked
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

    def spectra(self) -> dict[str, tuple[Any, Any, int, int, int]]:
        """``{name: (bin edges, counts, events, underflow, overflow)}`` of the amplitude and gradient spectra
        (Fig. 8.5); the counts, underflow and overflow sum to the events (an amplitude above the reference
        counts in the last bin, a gradient outside the bins below or above them)."""
        evs = self.events()
        amp = amplitude_spectrum(evs, self.settings.reference_max_nm or None)
        grad = gradient_spectrum(evs)
        return {
            "load_spectrum": (amp.bin_edges, np.round(amp.occurrence_percent * amp.events / 100.0), amp.events, 0, 0),
            "gradient_spectrum": (
                grad.bin_edges,
                np.round(grad.occurrence_percent * grad.events / 100.0),
                grad.events,
                grad.below,
                grad.above,
            ),
        }

    def due(self) -> bool:
        """A publication is due: the input's stamps passed the next multiple of ``publish_period_s``. The stamps
        are simulation time in a simulated run (lockstep or real time), so the histograms come every period of
        *simulation* time, whatever the run's or a replay's speed (they came every 2.3-2.6 s of a lockstep bag)."""
        if self.stamp_ns < self._next_publish_ns:
            return False
        self._next_publish_ns = (self.stamp_ns // self._period_ns + 1) * self._period_ns
        return True

    def stale(self, now_s: float) -> bool:
        """No input for a publication period (wall clock): the node then publishes by its timer (health)."""
        return now_s - self.last_sample_s > self.settings.publish_period_s

    def events(self) -> list[VibrationEvent]:
        """The vibration events so far, the one under way included (:meth:`VibrationEventDetector.open_event`,
        an FFT of it); computed once per analysis, whatever asks (histograms, findings, summary)."""
        if self._events is None:
            ongoing = self.detector.open_event()
            self._events = [*self.detector.events, *([ongoing] if ongoing is not None else [])]
        return list(self._events)

    def histograms(self) -> dict[str, HistogramData]:
        """The three histograms of the current state (``monitor/load_spectrum``, ``monitor/gradient_spectrum``:
        Fig. 8.5a-b; ``monitor/load_cycles``: rainflow cycles of T67 over the wheel slip, Fig. 8.4)."""
        units = {
            "load_spectrum": ("wheelset_shaft_torque_amplitude", "1"),
            "gradient_spectrum": ("adhesion_gradient", "s/m"),
        }
        out = {
            name: HistogramData(
                units[name][0],
                units[name][1],
                _floats(edges),
                _floats(counts),
                int(events),
                underflow=float(below),
                overflow=float(above),
            )
            for name, (edges, counts, events, below, above) in self.spectra().items()
        }
        t67 = self.t67
        out["load_cycles"] = HistogramData(
            "indirect_wheel_slip",
            "m/s",
            _floats(t67.slip_edges_m_s),
            _floats(t67.load_histogram),
            int(t67.cycles),
            "wheelset_shaft_torque_cycle_amplitude",
            "N*m",
            _floats(t67.amplitude_edges_nm),
        )
        return out

    def findings(self, now_s: float | None = None) -> list[Finding]:
        """Maintenance findings (wear, damage) and the monitor's own health (no input, stale, gaps) at monotonic
        ``now_s`` (default: now)."""
        now_s = time.monotonic() if now_s is None else now_s
        prior_ws = self.damage.wheelset_shaft_damage if self.damage else 0.0
        prior_hs = self.damage.hollow_shaft_damage if self.damage else 0.0
        out = assess(
            self.rubber_stiffness_ratio, self.wheel_radius_ratio, prior_ws + self.t67.damage, prior_hs + self.t45.damage
        )
        age, topic = now_s - self.last_sample_s, self.settings.input_topic
        if self.samples == 0:
            level, text = Level.WARN, f"no {topic} received yet"
        elif age > self.settings.stale_after_s:
            level, text = Level.WARN, f"no {topic} for {age:.1f} s (publisher missing?)"
        elif self.step_gaps:
            level, text = Level.WARN, f"{self.step_gaps} gaps in the step sequence"
        else:
            level, text = Level.OK, "receiving"
        evs = self.events()
        ongoing = len(evs) > len(self.detector.events)
        g = gradient_spectrum(evs)
        values = {
            "samples": str(self.samples),
            "events": str(len(evs)),
            "event_ongoing": str(ongoing).lower(),
            # events whose gradient lies outside the gradient spectrum's bins (counted, never clipped into one)
            "gradient_out_of_range": f"{g.below} below {g.bin_edges[0]:g}, {g.above} above {g.bin_edges[-1]:g} s/m",
        }
        return [Finding("monitor", level, text, values), *out]

    def close(self) -> bool:
        """The final analysis and the run's damage added to the axle's state file, once; False if done before."""
        if self.closed:
            return False
        self.closed = True
        self.analyse(final=True)
        if self.damage is not None:
            self.damage.wheelset_shaft_damage += self.t67.damage
            self.damage.hollow_shaft_damage += self.t45.damage
            self.damage.runs += 1
            self.damage.save(self.settings.damage_state_file)
        return True

    def summary(self, now_s: float | None = None) -> dict[str, Any]:
        """Events, spectra and damage as a JSON-ready dict (printed at exit)."""
        now_s = time.monotonic() if now_s is None else now_s
        evs = self.events()
        spectra = self.spectra()
        return {
            "samples": self.samples,
            "first_step": self.first_step,
            "last_step": self.last_step,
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
            "load_spectrum": [float(x) for x in np.ravel(spectra["load_spectrum"][1])],
            "gradient_spectrum": [float(x) for x in np.ravel(spectra["gradient_spectrum"][1])],
            "gradient_spectrum_bin_edges_s_m": [float(x) for x in spectra["gradient_spectrum"][0]],
            "gradient_spectrum_underflow": int(spectra["gradient_spectrum"][3]),
            "gradient_spectrum_overflow": int(spectra["gradient_spectrum"][4]),
            "t67_cycles": self.t67.cycles,
            "t67_damage": self.t67.damage,
            "t45_damage": self.t45.damage,
            "findings": [{"name": f.name, "level": f.level.name, "message": f.message} for f in self.findings(now_s)],
        }
