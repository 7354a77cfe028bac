"""Vibration events, spectra and slip segments (seed Ch. 3.2, 8.5).

Everything here is streaming: samples arrive in chunks (one second of a 1 kHz
graph, or a whole bag), state is carried between chunks, memory is bounded
and the result is independent of the chunking (checked in the tests).

* :class:`VibrationEventDetector` finds slip-stick events in the wheelset-shaft
  torque T67 (measured or virtual): a band-pass around the vibration modes, a
  causal envelope, hysteresis thresholds; per event the peak amplitude, the
  exponential rise coefficient ``sigma`` of the envelope fit
  ``A e^{sigma t}`` (Fig. 3.8), the frequency and the mean adhesion gradient.
* :func:`amplitude_spectrum`, :func:`gradient_spectrum`: occurrence in % of the
  normalised peak amplitude (Fig. 3.10a, 8.5a) and of the gradient in
  0.01 s/m bins (Fig. 3.10b, 8.5b).
* :func:`slip_segments`: a run split where the adhesion condition changes or
  the slip moves to a new level, with each part's saturated vibration
  amplitude (:func:`torsion_envelope`; Fig. 3.5: it grows with the slip).

The load cycles and the fatigue damage are :mod:`traction_monitor.fatigue`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.ndimage
import scipy.signal
from numpy.typing import NDArray

from traction_contract.errors import ParameterError
from traction_runtime.validation import require_positive

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class VibrationEvent:
    """One slip-stick event in T67."""

    start_s: float
    end_s: float
    peak_amplitude_nm: float
    sigma_1_s: float
    frequency_hz: float
    gradient_s_m: float
    mean_slip_m_s: float

    @property
    def duration_s(self) -> float:
        """``end - start``, s."""
        return self.end_s - self.start_s


@dataclass(frozen=True)
class EventDetectorConfig:
    """Thresholds of the event detector.

    Parameters
    ----------
    dt_s
        Sample period, s.
    band_hz
        Pass band of the vibration (the seed's slip-stick: the 2nd mode, 30-110 Hz
        over the wear range), Hz.
    start_threshold_nm
        Envelope that starts an event, N*m (the seed's events reach 50-120 kN*m).
    release_ratio
        The event ends when the envelope stays below ``release_ratio * start``...
    release_hold_s
        ...for this long, s.
    min_duration_s
        Shorter bursts are not events, s.
    """

    dt_s: float = 1e-3
    band_hz: tuple[float, float] = (25.0, 150.0)
    start_threshold_nm: float = 10_000.0
    release_ratio: float = 0.5
    release_hold_s: float = 0.05
    min_duration_s: float = 0.05

    def __post_init__(self) -> None:
        lo, hi = self.band_hz
        nyq = 0.5 / self.dt_s
        if not (0 < lo < hi < nyq):
            raise ParameterError(f"band_hz must satisfy 0 < lo < hi < {nyq:g} Hz, got {self.band_hz!r}")
        require_positive("start_threshold_nm", self.start_threshold_nm)
        if not 0 < self.release_ratio <= 1:
            raise ParameterError(f"release_ratio must be in (0, 1], got {self.release_ratio!r}")


class VibrationEventDetector:
    """Streaming slip-stick event detector on T67 (plus slip and gradient for labelling)."""

    def __init__(self, config: EventDetectorConfig | None = None) -> None:
        self.config = cfg = config or EventDetectorConfig()
        fs = 1.0 / cfg.dt_s
        self._band = scipy.signal.butter(2, cfg.band_hz, btype="band", fs=fs, output="sos")
        self._smooth = scipy.signal.butter(2, cfg.band_hz[0] / 2.0, fs=fs, output="sos")
        self._zi_band = np.zeros((self._band.shape[0], 2))
        self._zi_smooth = np.zeros((self._smooth.shape[0], 2))
        self._n = 0  # samples seen
        self.events: list[VibrationEvent] = []
        self._active = False
        self._below = 0
        self._cur: dict[str, Any] = {}
        self._max_samples = round(20.0 / cfg.dt_s)  # the first 20 s of an event are analysed

    def feed(self, t67_nm: FloatArray, slip_m_s: FloatArray, gradient_s_m: FloatArray) -> list[VibrationEvent]:
        """Process one chunk; returns the events closed in it."""
        cfg = self.config
        x = np.asarray(t67_nm, dtype=float)
        bp, self._zi_band = scipy.signal.sosfilt(self._band, x, zi=self._zi_band)
        # causal envelope: low-passed rectified band signal, scaled by pi/2 (mean of |sin|)
        env, self._zi_smooth = scipy.signal.sosfilt(self._smooth, np.abs(bp), zi=self._zi_smooth)
        env = env * (math.pi / 2.0)
        closed: list[VibrationEvent] = []
        release = cfg.release_ratio * cfg.start_threshold_nm
        hold = round(cfg.release_hold_s / cfg.dt_s)
        for i in range(x.size):
            k = self._n + i
            if not self._active:
                if env[i] > cfg.start_threshold_nm:
                    self._active = True
                    self._below = 0
                    self._cur = {
                        "start": k,
                        "peak": 0.0,
                        "env": [],
                        "bp": [],
                        "grad": [],
                        "slip": [],
                    }
                else:
                    continue
            cur = self._cur
            cur["peak"] = max(cur["peak"], abs(bp[i]))
            if len(cur["env"]) < self._max_samples:  # bounded memory per event
                cur["env"].append(env[i])
                cur["bp"].append(bp[i])
                cur["grad"].append(gradient_s_m[i])
                cur["slip"].append(slip_m_s[i])
            self._below = self._below + 1 if env[i] < release else 0
            if self._below >= hold:
                ev = self._close(k - hold)
                self._active = False
                if ev is not None:
                    closed.append(ev)
        self._n += x.size
        self.events.extend(closed)
        return closed

    def _close(self, end: int) -> VibrationEvent | None:
        cfg = self.config
        cur = self._cur
        n = end - cur["start"] + 1
        if n * cfg.dt_s < cfg.min_duration_s:
            return None
        env = np.asarray(cur["env"][:n])
        ipk = int(np.argmax(env))
        rise = env[: ipk + 1]
        sel = (rise > 0.2 * env[ipk]) & (rise < 0.8 * env[ipk])
        sigma = float("nan")
        if sel.sum() >= 10:
            t = np.arange(rise.size)[sel] * cfg.dt_s
            sigma = float(np.polyfit(t, np.log(rise[sel]), 1)[0])  # Fig. 3.8: A e^{sigma t}
        # frequency: largest peak of the zero-padded spectrum of the band signal
        bp = np.asarray(cur["bp"][: env.size])
        nfft = 1 << max(14, int(bp.size - 1).bit_length())
        spec = np.abs(np.fft.rfft(bp * np.hanning(bp.size), n=nfft))
        freq = float(np.fft.rfftfreq(nfft, cfg.dt_s)[int(np.argmax(spec))])
        # the operating point's gradient: while the vibration arises (the slip still near its mean), not in the
        # saturated stick-slip cycle; the median, as the growing swing reaches the stick region where
        # dmu/dDv > 0 (the mean made fig3_5's curve-III event +0.317 s/m, the median -0.100 s/m)
        grad = np.asarray(cur["grad"][: env.size])
        rising = grad[: ipk + 1][rise < 0.8 * env[ipk]]
        slip = np.asarray(cur["slip"][: env.size])
        return VibrationEvent(
            start_s=cur["start"] * cfg.dt_s,
            end_s=end * cfg.dt_s,
            peak_amplitude_nm=float(cur["peak"]),
            sigma_1_s=sigma,
            frequency_hz=freq,
            gradient_s_m=float(np.median(rising if rising.size else grad)) if grad.size else float("nan"),
            mean_slip_m_s=float(np.mean(slip)) if slip.size else float("nan"),
        )

    def open_event(self) -> VibrationEvent | None:
        """The event under way, as if it closed at the last sample (``None`` if none, or still shorter than
        ``min_duration_s``): a growing vibration is an event while it lasts. The detector is not changed."""
        return self._close(self._n - 1) if self._active else None

    def finish(self) -> list[VibrationEvent]:
        """Close an event still open at the end of the data."""
        if not self._active:
            return []
        self._active = False
        ev = self._close(self._n - 1)
        if ev is None:
            return []
        self.events.append(ev)
        return [ev]


@dataclass(frozen=True)
class Spectrum:
    """A 1-D histogram as occurrence in % (Fig. 3.10, 8.5)."""

    quantity: str
    unit: str
    bin_edges: FloatArray
    occurrence_percent: FloatArray
    events: int
    expected_value: float
    maximum: float
    #: events outside the bins, below the first / above the last edge: counted, never clipped into an end bin
    below: int = 0
    above: int = 0


#: the gradient spectrum's lowest bin edge: the steepest falling branch a shipped scenario uses (-0.25 s/m)
GRADIENT_SPECTRUM_LOWEST_S_M = -0.25


def amplitude_spectrum(events: list[VibrationEvent], reference_max_nm: float | None = None) -> Spectrum:
    """The amplitude spectrum of Fig. 8.5a: each event's peak ``T67`` amplitude, normalised, in 10 % bins.

    Parameters
    ----------
    events
        The vibration events.
    reference_max_nm
        The amplitude normalised to 1, N·m (a campaign's standard-scheme maximum); default the largest of
        ``events``. Amplitudes above it count in the last bin.

    Returns
    -------
    Spectrum
        Ten bins from 0 to 1 with the share of events in each, %, the events, the expected value and the
        maximum of the normalised amplitude (Tab. 8.1's "expected value / maximum").
    """
    amps = np.array([e.peak_amplitude_nm for e in events], dtype=float)
    ref = float(amps.max()) if reference_max_nm is None and amps.size else (reference_max_nm or 1.0)
    norm = amps / ref if amps.size else amps
    edges = np.linspace(0.0, 1.0, 11)
    counts, _ = np.histogram(np.clip(norm, 0.0, 1.0), edges)
    occ = 100.0 * counts / max(1, amps.size)
    mean = float(norm.mean()) if amps.size else 0.0
    peak = float(norm.max()) if amps.size else 0.0
    return Spectrum("wheelset_shaft_torque_amplitude", "1", edges, occ, int(amps.size), mean, peak)


def gradient_spectrum(events: list[VibrationEvent], lowest_s_m: float = GRADIENT_SPECTRUM_LOWEST_S_M) -> Spectrum:
    """The gradient spectrum of Fig. 8.5b: each event's adhesion gradient in bins of 0.01 s/m.

    Parameters
    ----------
    events
        The vibration events; one whose gradient could not be fitted (non-finite) is left out.
    lowest_s_m
        The lowest bin edge, s/m; the bins run from it to 0.

    Returns
    -------
    Spectrum
        The share of events in each bin, %, the events, the mean and the steepest gradient, and the events
        below and above the bins (counted there, never clipped into the edge bins).
    """
    grads = np.array([e.gradient_s_m for e in events if math.isfinite(e.gradient_s_m)], dtype=float)
    edges = np.round(np.arange(lowest_s_m, 0.0 + 1e-9, 0.01), 4)
    inside = grads[(grads >= edges[0]) & (grads <= edges[-1])]
    counts, _ = np.histogram(inside, edges)  # out-of-range events are counted in below / above, not clipped
    occ = 100.0 * counts / max(1, grads.size)
    mean = float(grads.mean()) if grads.size else 0.0
    worst = float(grads.min()) if grads.size else 0.0
    below, above = int(np.count_nonzero(grads < edges[0])), int(np.count_nonzero(grads > edges[-1]))
    return Spectrum("adhesion_gradient", "s/m", edges, occ, int(grads.size), mean, worst, below, above)


@dataclass(frozen=True)
class SlipSegment:
    """A stretch of one adhesion condition at one slip level, and its vibration (a report row).

    ``amplitude_nm`` is the saturated vibration amplitude: the median of the T67 envelope over the
    segment's second half (Fig. 3.5: it grows with the slip); ``peak_nm`` the envelope's maximum.
    """

    start_s: float
    end_s: float
    condition: int
    mean_slip_m_s: float
    mean_t67_nm: float
    amplitude_nm: float
    peak_nm: float


def torsion_envelope(t67_nm: FloatArray, band_hz: tuple[float, float], dt_s: float) -> FloatArray:
    """Offline vibration envelope of a whole ``T67`` record (for reports and the campaign; the node's is
    causal, streaming).

    Parameters
    ----------
    t67_nm
        Wheelset-shaft torque, N·m, sampled every ``dt_s``.
    band_hz
        Pass band, Hz: the detector's (:attr:`EventDetectorConfig.band_hz`), or one around the mode.
    dt_s
        Sample period, s.

    Returns
    -------
    FloatArray
        The modulus of the analytic signal (Hilbert) of ``t67_nm`` band-passed by a 2nd-order Butterworth
        run forwards and backwards (zero phase; odd extension of 15 samples at each end); zeros for a record
        shorter than 30 samples.
    """
    x = np.asarray(t67_nm, dtype=float)
    sos = scipy.signal.butter(2, band_hz, btype="band", fs=1.0 / dt_s, output="sos")
    if x.size < 30:
        return np.zeros_like(x)
    return np.asarray(np.abs(scipy.signal.hilbert(scipy.signal.sosfiltfilt(sos, x, padlen=15))), dtype=float)


def slip_segments(
    t_s: FloatArray,
    slip_m_s: FloatArray,
    t67_nm: FloatArray,
    condition: NDArray[np.int64],
    config: EventDetectorConfig | None = None,
    window_s: float = 0.5,
    tolerance_m_s: float = 0.05,
    min_duration_s: float = 1.0,
) -> list[SlipSegment]:
    """Split a run where the adhesion condition changes or the slip moves to a new level, and give each
    part's vibration amplitude (Fig. 3.5's three slip levels are one vibration event but three segments).

    The slip level is the ``window_s`` moving mean of the slip (it averages the slip-stick oscillation
    out). A segment starts once the level is steady (it moved less than ``tolerance_m_s / 2`` over the last
    ``window_s``) and ends when the level leaves the segment's starting level by more than
    ``tolerance_m_s`` or the condition changes; segments shorter than ``min_duration_s`` are dropped (the
    ramps between levels).
    """
    cfg = config or EventDetectorConfig()
    t, dv = np.asarray(t_s, dtype=float), np.asarray(slip_m_s, dtype=float)
    n = max(1, round(window_s / cfg.dt_s))
    level = scipy.ndimage.uniform_filter1d(dv, n, mode="nearest")
    env = torsion_envelope(t67_nm, cfg.band_hz, cfg.dt_s)
    x67, cond = np.asarray(t67_nm, dtype=float), np.asarray(condition)
    out: list[SlipSegment] = []
    min_n = round(min_duration_s / cfg.dt_s)

    def close(a: int, b: int) -> None:
        if b - a < min_n:
            return
        half = env[(a + b) // 2 : b]
        out.append(
            SlipSegment(
                float(t[a]),
                float(t[b - 1]),
                int(cond[a]),
                float(dv[a:b].mean()),
                float(x67[a:b].mean()),
                float(np.median(half)),
                float(env[a:b].max()),
            )
        )

    start: int | None = None
    for i in range(n, t.size):
        if start is None:
            if abs(level[i] - level[i - n]) < 0.5 * tolerance_m_s and cond[i] == cond[i - n]:
                start = i
            continue
        if abs(level[i] - level[start]) > tolerance_m_s or cond[i] != cond[start]:
            close(start, i)
            start = None
    if start is not None:
        close(start, t.size)
    return out
