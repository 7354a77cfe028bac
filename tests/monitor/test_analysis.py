"""Events, spectra, rainflow load cycles and Miner damage, against analytic cases and rainflow."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import rainflow

from traction_contract.errors import ParameterError
from traction_monitor.analysis import (
    EventDetectorConfig,
    VibrationEvent,
    VibrationEventDetector,
    amplitude_spectrum,
    gradient_spectrum,
)
from traction_monitor.fatigue import AXLE_SN_CURVE, DamageState, LoadCycleCounter

DT = 1e-3


def _burst(sigma: float = 8.0, f_hz: float = 65.0, amp: float = 80e3, seed: int = 0) -> np.ndarray:
    """Mean torque + an exponentially rising, saturating, then decaying sine (Fig. 3.8 shape)."""
    t = np.arange(6000) * DT
    t_sat = 2.0
    env = np.where(t < t_sat, amp * np.exp(sigma * (t - t_sat)), amp)
    env = np.where(t > 3.5, amp * np.exp(-20.0 * (t - 3.5)), env)
    rng = np.random.default_rng(seed)
    return 12e3 + env * np.sin(2 * np.pi * f_hz * t) + 500.0 * rng.standard_normal(t.size)


def test_event_detector_measures_rise_frequency_and_peak() -> None:
    x = _burst()
    det = VibrationEventDetector()
    det.feed(x, np.full(x.size, 0.8), np.full(x.size, -0.12))
    det.finish()
    assert len(det.events) == 1
    ev = det.events[0]
    assert ev.sigma_1_s == pytest.approx(8.0, rel=0.10)
    assert ev.frequency_hz == pytest.approx(65.0, rel=0.02)
    assert ev.peak_amplitude_nm == pytest.approx(80e3, rel=0.03)
    assert ev.gradient_s_m == pytest.approx(-0.12)
    assert 1.0 < ev.start_s < 2.0 and 3.5 < ev.end_s < 3.8


def test_event_detection_does_not_depend_on_chunking() -> None:
    x = np.concatenate([_burst(seed=1), _burst(sigma=15.0, amp=50e3, seed=2)])
    whole = VibrationEventDetector()
    whole.feed(x, np.zeros(x.size), np.zeros(x.size))
    chunked = VibrationEventDetector()
    for i in range(0, x.size, 997):
        chunked.feed(x[i : i + 997], np.zeros(x[i : i + 997].size), np.zeros(x[i : i + 997].size))
    assert len(whole.events) == 2
    assert chunked.events == whole.events


def test_no_event_below_threshold() -> None:
    det = VibrationEventDetector(EventDetectorConfig(start_threshold_nm=20e3))
    x = _burst(amp=8e3)
    det.feed(x, np.zeros(x.size), np.zeros(x.size))
    assert det.finish() == [] and det.events == []
    with pytest.raises(ParameterError, match="band_hz"):
        EventDetectorConfig(band_hz=(200.0, 900.0))


def test_spectra_are_occurrence_percentages() -> None:
    from traction_monitor.analysis import VibrationEvent

    evs = [
        VibrationEvent(0, 1, a, 5.0, 65.0, g, 0.8)
        for a, g in [(100e3, -0.061), (50e3, -0.065), (30e3, -0.121), (25e3, -0.064)]
    ]
    amp = amplitude_spectrum(evs)
    assert amp.occurrence_percent.sum() == pytest.approx(100.0)
    assert amp.maximum == 1.0 and amp.expected_value == pytest.approx((1 + 0.5 + 0.3 + 0.25) / 4)
    ref = amplitude_spectrum(evs, reference_max_nm=200e3)
    assert ref.maximum == pytest.approx(0.5)
    grad = gradient_spectrum(evs)
    assert grad.bin_edges[0] == pytest.approx(-0.25) and np.diff(grad.bin_edges) == pytest.approx(0.01)
    i = int(np.searchsorted(grad.bin_edges, -0.065, side="right") - 1)
    assert grad.occurrence_percent[i] == pytest.approx(75.0)
    assert grad.maximum == pytest.approx(-0.121)


def test_rainflow_matches_the_rainflow_package_and_is_chunk_independent() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(20000) * DT
    y = 60e3 * np.sin(2 * np.pi * 65 * t) * (1 + 0.5 * np.sin(2 * np.pi * 0.3 * t))
    y += 20e3 * rng.standard_normal(t.size) + 12e3
    whole = LoadCycleCounter()
    whole.feed(y)
    whole.finish()
    for n in (1000, 7, 2, 7919):
        chunked = LoadCycleCounter()
        for i in range(0, y.size, n):
            chunked.feed(y[i : i + n])
        chunked.finish()
        assert chunked.cycles == whole.cycles
        assert chunked.damage == pytest.approx(whole.damage, rel=1e-12)
        np.testing.assert_array_equal(chunked.range_histogram, whole.range_histogram)
    # ASTM E1049 full cycles of the same quantised signal by the independent `rainflow` package
    step = 2 * whole.range_nm / (whole.levels - 1)
    q = np.round((y + whole.range_nm) / step) * step - whole.range_nm
    full = sorted(r for r, _m, c, _i, _j in rainflow.extract_cycles(q) if c == 1.0)
    assert len(full) == pytest.approx(whole.cycles, rel=0.01)
    assert np.median(full) == pytest.approx(
        np.median([r for r, _m, c, _i, _j in rainflow.extract_cycles(q) if c == 1.0]), rel=1e-12
    )


def test_constant_amplitude_damage_is_analytic() -> None:
    """N cycles of range 2A: D = N / N_f(tau(2A)) (Miner, Basquin m = 5)."""
    a, n = 100e3, 2000
    t = np.arange(n * 20) / 20.0
    y = a * np.sin(2 * np.pi * t)
    c = LoadCycleCounter(levels=4001)
    c.feed(y)
    c.finish()
    s = AXLE_SN_CURVE.stress_range_mpa(np.array([2 * a]))[0]
    assert s == pytest.approx(16 * 2 * a / (math.pi * 0.2**3) / 1e6)
    expected = (n - 1) / (2e6 * (100.0 / s) ** 5)
    assert c.cycles == pytest.approx(n - 1, abs=1)
    assert c.damage == pytest.approx(expected, rel=0.01)


def test_sn_curve_agrees_with_fatpack_endurance_curve() -> None:
    curve = AXLE_SN_CURVE
    fp = curve.fatpack_curve()
    for s in (60.0, 100.0, 150.0, 300.0):
        assert curve.endurance(np.array([s]))[0] == pytest.approx(fp.get_endurance(s), rel=1e-9)
    assert curve.endurance(np.array([100.0]))[0] == pytest.approx(2e6)
    assert math.isinf(curve.endurance(np.array([30.0]))[0])  # below the cut-off


def test_damage_state_round_trip_and_errors(tmp_path: Path) -> None:
    path = tmp_path / "axle1.json"
    st = DamageState.load(path, "axle1")
    st.wheelset_shaft_damage += 0.25
    st.runs += 1
    st.save(path)
    again = DamageState.load(path, "axle1")
    assert again.wheelset_shaft_damage == 0.25 and again.runs == 1
    with pytest.raises(ParameterError, match="belongs to axle 'axle1', not 'axle2'"):
        DamageState.load(path, "axle2")
    path.write_text("{not json")
    with pytest.raises(ParameterError, match="malformed"):
        DamageState.load(path, "axle1")


def test_events_in_a_simulated_slip_stick_run() -> None:
    from tests._support.closed_loop import ramp_hold, run_pi
    from tests._support.plant import plant_config

    rec = run_pi(plant_config(), 3.0, ramp_hold(0.9))
    det = VibrationEventDetector()
    det.feed(rec["t67"], rec["dv_i"], rec["grad_i"])
    det.finish()
    assert len(det.events) >= 1
    ev = max(det.events, key=lambda e: e.peak_amplitude_nm)
    assert ev.frequency_hz == pytest.approx(65.0, rel=0.05)
    assert ev.sigma_1_s > 0 and ev.peak_amplitude_nm > 30e3
    assert -0.13 < ev.gradient_s_m < 0.0


def test_the_tagged_rainflow_equals_fatpacks() -> None:
    """``rainflow_cycles_with`` is fatpack's 4-point algorithm carrying a tag: the same cycles and residue."""
    import fatpack

    from traction_monitor.fatigue import rainflow_cycles_with

    rng = np.random.default_rng(7)
    for n in (3, 50, 5000):
        rev, _ = fatpack.find_reversals(rng.normal(size=n * 4) * 10.0, k=64)
        want_cycles, want_residue = fatpack.find_rainflow_cycles(rev)
        cycles, tags, residue, residue_tags = rainflow_cycles_with(rev, np.arange(rev.size, dtype=float))
        assert np.array_equal(cycles.reshape(-1, 2), np.asarray(want_cycles).reshape(-1, 2))
        assert np.array_equal(residue, want_residue) and residue_tags.size == residue.size
        assert tags.size == len(cycles) and np.all(np.diff(residue_tags) > 0)  # residue tags stay in order


def test_the_load_cycle_histogram_does_not_depend_on_chunking() -> None:
    """Each chunk's cycles got that chunk's mean slip (530 cycles all at 0.7 m/s in one
    chunk, spread over 0.4-0.9 m/s in chunks of 1000). Each cycle now takes the slip of its own reversals."""
    from traction_monitor.fatigue import LoadCycleCounter

    t = np.arange(20_000) * 1e-3
    torque = 40e3 + 30e3 * np.sin(2 * np.pi * 65.3 * t) * (1 + 0.5 * np.sin(2 * np.pi * 0.3 * t))
    slip = 0.4 + 0.5 * t / t[-1]  # 0.4 -> 0.9 m/s over the record
    ref = LoadCycleCounter()
    ref.feed(torque, slip)
    ref.finish()
    assert np.count_nonzero(ref.load_histogram.sum(axis=1)) >= 5  # spread over the slips it happened at
    for chunk in (1, 7, 333, 1000, 4096):
        c = LoadCycleCounter()
        for i in range(0, torque.size, chunk):
            c.feed(torque[i : i + chunk], slip[i : i + chunk])
        c.finish()
        assert c.cycles == ref.cycles and np.array_equal(c.load_histogram, ref.load_histogram), chunk
        assert c.damage == pytest.approx(ref.damage, rel=1e-12)


def test_out_of_range_gradients_are_counted_not_clipped_and_an_event_takes_the_median() -> None:
    """Fig3_5's curve-III event was +0.317 s/m (the mean over the rise, whose swing reaches
    the stick region where dmu/dDv > 0) and the spectrum clipped it silently into its -0.01..0 bin."""
    evs = [VibrationEvent(0.0, 1.0, 5e4, 1.0, 65.0, g, 0.7) for g in (-0.3, 0.05, -0.055, float("nan"))]
    s = gradient_spectrum(evs)
    assert (s.below, s.above, s.events) == (1, 1, 3)
    assert s.occurrence_percent.sum() == pytest.approx(100.0 / 3)  # only the in-range one is in a bin
    # an event's gradient: the median over its rise, not the mean a few saturated stick phases drag positive
    x = _burst()
    grad = np.full(x.size, -0.10)
    grad[::5] = 2.0  # a fifth of the samples in the stick region
    det = VibrationEventDetector()
    det.feed(x, np.full(x.size, 0.8), grad)
    det.finish()
    assert det.events[0].gradient_s_m == pytest.approx(-0.10)
