"""Natural identification of the two slip-stick frequencies (seed Sec. 4.5, 8.1, Fig. 4.17-4.18).

With the speed controller's ``Kp`` lowered, the closed-loop poles move back to
the open-loop ones and both vibration modes arise from the wheel-rail contact
(no test signal). The frequencies come from the motor-speed signal by

1. **polynomial filtering** in time: a least-squares polynomial (default
   degree 3) is subtracted, removing the speed ramp and the slow slip
   variation that would otherwise bury the low mode under the DC leakage;
2. an FFT of the Hann-windowed residual, zero-padded (``pad_factor``);
3. **polynomial filtering** of the amplitude spectrum (Savitzky-Golay,
   ``scipy.signal.savgol_filter``), which removes the ripple of encoder
   quantisation and noise;
4. a **maxima search** (``scipy.signal.find_peaks``) for peaks that rise
   ``min_snr`` times above the spectrum's median inside the search band; the
   two most prominent are ``omega2 < omega3``, each refined by parabolic
   least-squares parabola through the log-amplitude over the smoothing
   width around the maximum (the vertex is the frequency).

Fewer than two such peaks raise :class:`IdentificationError` naming what was
found: the caller keeps its old model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.signal
from numpy.typing import NDArray

from traction_plant.errors import IdentificationError, ParameterError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class IdentificationSettings:
    """Settings of the natural identification.

    Parameters
    ----------
    band_hz
        Search band ``(f_min, f_max)``, Hz.
    detrend_degree
        Degree of the time-domain polynomial removed first.
    pad_factor
        Zero padding of the FFT (spectral interpolation), >= 1.
    smoothing_hz
        Width of the Savitzky-Golay window on the spectrum, Hz.
    min_snr
        A peak must exceed this multiple of the in-band median amplitude.
    min_separation_hz
        Two accepted peaks lie at least this far apart, Hz.
    """

    band_hz: tuple[float, float] = (8.0, 150.0)
    detrend_degree: int = 3
    pad_factor: int = 8
    smoothing_hz: float = 2.0
    min_snr: float = 4.0
    min_separation_hz: float = 10.0

    def __post_init__(self) -> None:
        lo, hi = self.band_hz
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise ParameterError(f"IdentificationSettings.band_hz must be 0 < f_min < f_max, got {self.band_hz!r}")
        if not (isinstance(self.detrend_degree, int) and 0 <= self.detrend_degree <= 8):
            raise ParameterError(
                f"IdentificationSettings.detrend_degree must be an int in [0, 8], got {self.detrend_degree!r}"
            )
        if not (isinstance(self.pad_factor, int) and 1 <= self.pad_factor <= 64):
            raise ParameterError(
                f"IdentificationSettings.pad_factor must be an int in [1, 64], got {self.pad_factor!r}"
            )
        for key in ("smoothing_hz", "min_snr", "min_separation_hz"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"IdentificationSettings.{key} must be finite and > 0, got {v!r}")


@dataclass(frozen=True)
class IdentificationResult:
    """Identified frequencies and the evidence for them."""

    omega2_rad_s: float
    omega3_rad_s: float
    snr: tuple[float, float]  # peak amplitude / in-band median
    samples: int
    duration_s: float

    def as_dict(self) -> dict[str, float | int]:
        """JSON-ready (``traction identify --json``)."""
        return {
            "omega2_rad_s": self.omega2_rad_s,
            "omega3_rad_s": self.omega3_rad_s,
            "f2_hz": self.omega2_rad_s / (2 * math.pi),
            "f3_hz": self.omega3_rad_s / (2 * math.pi),
            "snr2": self.snr[0],
            "snr3": self.snr[1],
            "samples": self.samples,
            "duration_s": self.duration_s,
        }


def amplitude_spectrum(
    signal: FloatArray, dt_s: float, settings: IdentificationSettings | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Steps 1-3: ``(f_hz, raw amplitude, smoothed amplitude)`` of the detrended signal."""
    st = IdentificationSettings() if settings is None else settings
    x = np.asarray(signal, dtype=float)
    if x.ndim != 1 or x.size < 64:
        raise IdentificationError(f"natural identification needs >= 64 samples of one signal, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        bad = int(np.flatnonzero(~np.isfinite(x))[0])
        raise IdentificationError(f"speed signal is not finite at sample {bad} (value {x[bad]!r})")
    if not (math.isfinite(dt_s) and dt_s > 0):
        raise ParameterError(f"dt_s must be finite and > 0, got {dt_s!r}")
    t = np.arange(x.size) * dt_s
    trend = np.polynomial.Polynomial.fit(t, x, st.detrend_degree)
    resid = (x - trend(t)) * np.hanning(x.size)
    n_fft = st.pad_factor * x.size
    amp = np.abs(np.fft.rfft(resid, n=n_fft)) * 2.0 / np.sum(np.hanning(x.size))
    f = np.fft.rfftfreq(n_fft, dt_s)
    df = f[1] - f[0]
    win = max(5, round(st.smoothing_hz / df) | 1)
    smooth = scipy.signal.savgol_filter(amp, win, 2, mode="interp") if win < amp.size else amp.copy()
    return np.asarray(f, dtype=float), np.asarray(amp, dtype=float), np.clip(np.asarray(smooth, dtype=float), 0.0, None)


def natural_identification(
    signal: FloatArray, dt_s: float, settings: IdentificationSettings | None = None
) -> IdentificationResult:
    """Identify ``omega2`` and ``omega3`` from a speed signal (Sec. 4.5); see the module docstring."""
    st = IdentificationSettings() if settings is None else settings
    f, amp, smooth = amplitude_spectrum(signal, dt_s, st)
    lo, hi = st.band_hz
    nyq = 0.5 / dt_s
    if hi >= nyq:
        raise ParameterError(f"search band up to {hi} Hz reaches the Nyquist frequency {nyq} Hz")
    band = (f >= lo) & (f <= hi)
    floor = float(np.median(smooth[band]))
    if not floor > 0:
        raise IdentificationError("speed signal has no spectral content in the search band (constant signal?)")
    df = f[1] - f[0]
    idx = np.flatnonzero(band)
    peaks, props = scipy.signal.find_peaks(
        smooth[idx], height=st.min_snr * floor, distance=max(1, int(st.min_separation_hz / df)), prominence=0.0
    )
    if peaks.size < 2:
        found = ", ".join(f"{f[idx[p]]:.1f} Hz (SNR {smooth[idx[p]] / floor:.1f})" for p in peaks) or "none"
        raise IdentificationError(
            f"fewer than two vibration modes excited in {lo:g}-{hi:g} Hz above {st.min_snr:g} x the median "
            f"spectrum: found {found}; lower Kp further or record during slip-stick"
        )
    best = peaks[np.argsort(props["prominences"])[-2:]]
    best = np.sort(best)
    out: list[float] = []
    snr: list[float] = []
    half = max(2, round(0.5 * st.smoothing_hz / df))
    for p in best:
        k = int(idx[p])
        lo_k, hi_k = max(k - half, 1), min(k + half, amp.size - 2)
        seg = amp[lo_k : hi_k + 1]
        if np.all(seg > 0) and seg.size >= 3:
            # polynomial filtering of the peak: least-squares parabola through the log-amplitude
            fx = f[lo_k : hi_k + 1] - f[k]
            c2, c1, _c0 = np.polyfit(fx, np.log(seg), 2)
            shift = -c1 / (2.0 * c2) if c2 < 0 else 0.0
            shift = float(np.clip(shift, fx[0], fx[-1]))
        else:
            shift = 0.0
        out.append(2 * math.pi * (f[k] + shift))
        snr.append(float(smooth[idx[p]] / floor))
    x = np.asarray(signal)
    return IdentificationResult(out[0], out[1], (snr[0], snr[1]), int(x.size), float(x.size * dt_s))
