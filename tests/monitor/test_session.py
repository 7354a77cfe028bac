"""The monitor's session core without ROS (traction_monitor.session): buffering, gaps, labels, health, damage."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from traction_contract.errors import ParameterError
from traction_monitor.maintenance import Level
from traction_monitor.session import MonitorSession, MonitorSettings, Source


def _burst(n: int = 4000, dt: float = 1e-3) -> np.ndarray:
    """A growing then decaying 65 Hz slip-stick burst in T67 on a 40 kN*m mean."""
    t = np.arange(n) * dt
    env = 60e3 * np.exp(-(((t - 2.0) / 0.6) ** 2))
    return 40e3 + env * np.sin(2 * np.pi * 65.3 * t)


def _feed(s: MonitorSession, t67: np.ndarray, chunk: int) -> None:
    for k, x in enumerate(t67):
        s.sample(k, k * 1_000_000, float(x), 0.5 * float(x), 0.75, -0.08, now_s=k * 1e-3)
        if (k + 1) % chunk == 0:
            s.analyse()
    s.close()


@pytest.mark.parametrize("chunk", [1, 7, 250, 1000, 10_000])
def test_the_analysis_does_not_depend_on_chunking(chunk: int) -> None:
    ref = MonitorSession(MonitorSettings(), 0.0)
    _feed(ref, _burst(), 10**9)
    s = MonitorSession(MonitorSettings(), 0.0)
    _feed(s, _burst(), chunk)
    assert len(ref.detector.events) == len(s.detector.events) == 1
    assert s.detector.events[0].peak_amplitude_nm == ref.detector.events[0].peak_amplitude_nm
    assert s.t67.cycles == ref.t67.cycles
    assert s.t67.damage == pytest.approx(ref.t67.damage, rel=1e-12)  # the same cycles, summed in chunks


def test_step_gaps_are_counted_and_reported() -> None:
    s = MonitorSession(MonitorSettings(), 0.0)
    for k in (0, 1, 2, 5, 6, 9):
        s.sample(k, k, 0.0, 0.0, 0.0, 0.0, now_s=0.0)
    assert (s.first_step, s.last_step, s.step_gaps, s.samples) == (0, 9, 2, 6)
    health = s.findings(now_s=0.1)[0]
    assert health.level is Level.WARN and "2 gaps" in health.message


def test_health_no_input_stale_and_ok() -> None:
    s = MonitorSession(MonitorSettings(stale_after_s=2.0), 0.0)
    assert "no plant/state received yet" in s.findings(0.0)[0].message
    s.sample(0, 0, 1.0, 1.0, 0.0, 0.0, now_s=10.0)
    assert s.findings(11.0)[0].level is Level.OK
    stale = s.findings(12.5)[0]
    assert stale.level is Level.WARN and "no plant/state for 2.5 s" in stale.message


def test_virtual_samples_take_the_labels_of_their_own_step() -> None:
    s = MonitorSession(MonitorSettings(source=Source.VIRTUAL), 0.0)
    s.label(3, 0.7, -0.09)
    s.label(4, 0.8, -0.10)
    s.virtual(4, 4, 100.0, 50.0, now_s=0.0)
    s.virtual(5, 5, 100.0, 50.0, now_s=0.0)  # no label came: NaN, never another step's
    assert s._buf["slip"][0] == 0.8 and math.isnan(s._buf["slip"][1])
    assert "estimator/virtual_sensors" in s.findings(100.0)[0].message


def test_damage_is_added_to_the_state_file_once(tmp_path: Path) -> None:
    f = tmp_path / "axle1-damage.json"
    s = MonitorSession(MonitorSettings(damage_state_file=str(f)), 0.0)
    _feed(s, _burst(), 500)
    assert s.t67.damage > 0
    assert not s.close()  # a second close (deactivate, then shutdown) adds nothing
    again = MonitorSession(MonitorSettings(damage_state_file=str(f)), 0.0)
    assert again.damage is not None and again.damage.runs == 1
    assert again.damage.wheelset_shaft_damage == pytest.approx(s.t67.damage)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"publish_period_s": 0.0}, "publish_period_s must be in [0.01, 3600], got 0.0"),
        ({"stale_after_s": math.nan}, "stale_after_s must be finite and >= 0, got nan"),
        ({"event_threshold_nm": -1.0}, "event_threshold_nm"),
    ],
)
def test_bad_settings_name_the_field(kwargs: dict[str, float], message: str) -> None:
    with pytest.raises(ParameterError) as exc:
        MonitorSettings(**kwargs)  # type: ignore[arg-type]
    assert message in str(exc.value)
    with pytest.raises(ParameterError, match="'bogus'"):
        Source.parse("bogus")


def test_an_event_under_way_is_shown_live_and_counted_once_when_it_ends() -> None:
    """200 s of slip-stick showed ``events: 0`` live; the event appeared only at exit."""
    s = MonitorSession(MonitorSettings(), 0.0)
    t = np.arange(6000) * 1e-3
    growing = 40e3 + 60e3 * np.minimum(1.0, t / 2.0) * np.sin(2 * np.pi * 65.3 * t)  # still vibrating at 6 s
    for k, x in enumerate(growing):
        s.sample(k, k * 1_000_000, float(x), 0.5 * float(x), 0.75, -0.08, now_s=k * 1e-3)
    s.analyse()
    assert s.detector.events == []  # nothing has closed
    (live,) = s.events()
    assert live.peak_amplitude_nm > 50e3 and live.end_s == pytest.approx(5.999)
    assert s.histograms()["load_spectrum"].events == 1 == s.summary(6.0)["events"]
    health = s.findings(6.0)[0]
    assert health.values["events"] == "1" and health.values["event_ongoing"] == "true"
    s.close()  # the end of the data closes it: still one event
    assert (
        len(s.detector.events) == 1 and len(s.events()) == 1 and s.findings(6.0)[0].values["event_ongoing"] == "false"
    )


def test_on_a_vehicle_the_virtual_source_labels_from_the_wheel_speed_ground_speed_and_gradient_estimate() -> None:
    """``source: virtual`` read slip and gradient only from the simulator's ``plant/state``
    (NaN on a vehicle)."""
    from traction_monitor.session import vehicle_label

    slip, grad = vehicle_label(20.0, 0.575, 10.75, -0.09)
    assert slip == pytest.approx(20.0 * 0.575 - 10.75) and grad == -0.09
    s = MonitorSession(MonitorSettings(source=Source.VIRTUAL), 0.0)
    s.label(1, 0.5, -0.05)  # a simulation's plant/state label wins for its own step
    s.virtual(0, 0, 1e3, 5e2, 0.0, vehicle=(0.75, -0.09))
    s.virtual(1, 1_000_000, 1e3, 5e2, 0.001, vehicle=(0.75, -0.09))
    assert s._buf["slip"] == [0.75, 0.5] and s._buf["grad"] == [-0.09, -0.05]


def test_publications_are_due_every_period_of_the_inputs_time_whatever_the_chunking() -> None:
    """Histograms came every 2.3-2.6 s of a lockstep bag (the wall-clock timer)."""
    s = MonitorSession(MonitorSettings(publish_period_s=1.0), 0.0)
    due = []
    for k in range(3500):
        s.sample(k, k * 1_000_000, 4e4, 2e4, 0.75, -0.08, now_s=0.0)  # wall time stands still: a fast replay
        if s.due():
            due.append(k)
    assert due == [1000, 2000, 3000]
    assert s.stale(2.5) and not s.stale(0.5)


def test_the_event_under_way_is_analysed_once_per_analysis(monkeypatch: pytest.MonkeyPatch) -> None:
    """A publication (histograms + health) and the summary analysed the open event (an FFT) on every call;
    now once per analysis, and again after the detector has moved on."""
    s = MonitorSession(MonitorSettings(), 0.0)
    t = np.arange(3000) * 1e-3
    growing = 40e3 + 60e3 * np.minimum(1.0, t / 2.0) * np.sin(2 * np.pi * 65.3 * t)
    for k, x in enumerate(growing[:2000]):
        s.sample(k, k * 1_000_000, float(x), 0.5 * float(x), 0.75, -0.08, now_s=k * 1e-3)
    s.analyse()
    calls = [0]
    real = s.detector.open_event

    def counted() -> object:
        calls[0] += 1
        return real()

    monkeypatch.setattr(s.detector, "open_event", counted)
    first = s.histograms()["load_spectrum"], s.findings(2.0), s.summary(2.0)
    assert calls[0] == 1 and first[0].events == 1
    for k, x in enumerate(growing[2000:], start=2000):
        s.sample(k, k * 1_000_000, float(x), 0.5 * float(x), 0.75, -0.08, now_s=k * 1e-3)
    s.analyse()
    (later,) = s.events()
    assert calls[0] == 2 and later.end_s == pytest.approx(2.999)
    s.events().clear()  # a caller's list is its own
    assert len(s.events()) == 1


def test_the_gradient_spectrum_counts_every_event_and_its_range_covers_the_shipped_branches(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Fig. 6.9's bag said "events 6" but its gradient counts summed to 2: four events (-0.232, -0.229, -0.167
    and +0.833 s/m) appeared nowhere. Under- and overflow are explicit and the bins reach -0.25 s/m."""
    from traction_monitor.analysis import VibrationEvent

    s = MonitorSession(MonitorSettings(), 0.0)
    grads = (-0.232, -0.229, -0.167, 0.833, -0.09, -0.31)
    events = [VibrationEvent(0.0, 1.0, 5e4, 1.0, 65.0, g, 0.7) for g in grads]
    monkeypatch.setattr(s, "events", lambda: list(events))
    h = s.histograms()["gradient_spectrum"]
    assert h.bin_edges[0] == pytest.approx(-0.25) and h.bin_edges[-1] == pytest.approx(0.0)
    assert (h.underflow, h.overflow, h.events) == (1.0, 1.0, 6)
    assert sum(h.counts) + h.underflow + h.overflow == h.events
    summary = s.summary(1.0)
    assert (summary["gradient_spectrum_underflow"], summary["gradient_spectrum_overflow"]) == (1, 1)
    assert sum(summary["gradient_spectrum"]) == 4
    load = s.histograms()["load_spectrum"]
    assert sum(load.counts) + load.underflow + load.overflow == load.events == 6
