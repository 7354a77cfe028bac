"""Natural identification of the two slip-stick frequencies (seed Sec. 4.5, 8.1, Fig. 4.17-4.18).

With the speed controller's ``Kp`` lowered, the closed-loop poles move back to
the open-loop ones and both vibration modes arise from the wheel-rail contact
(no test signal). The frequencies come from the motor-speed signal by

1. **polynomial filtering** in time: a least-squares polynomial (default
   degree 3) is subtracted, removing the speed ramp and the slow slip
   variation that would otherwise bury the low mode under the DC leakage;
2. an FFT spectrum: Hann-windowed segments of ``segment_s`` with 75 %
   overlap, zero-padded ``pad_factor`` times and averaged (Welch,
   ``scipy.signal.welch``; one segment when the record is shorter);
3. **polynomial filtering** of the amplitude spectrum (Savitzky-Golay,
   ``scipy.signal.savgol_filter``), which removes the ripple of encoder
   quantisation and noise;
4. a **maxima search** (``scipy.signal.find_peaks``) for peaks that rise
   ``min_snr`` times above the spectrum's median inside the search band and
   stand out of their surroundings (prominence >= ``min_prominence`` times
   their height, so ripple on the skirt of one resonance is no second mode);
   the two most prominent are ``omega2 < omega3``;
5. each maximum refined by a least-squares fit of a second-order resonance
   ``A / ((f0^2 - f^2)^2 + (2 zeta f0 f)^2) + B`` to the power spectrum within
   ``+-fit_half_width_hz`` (``scipy.optimize.least_squares`` on the log): a
   broad, noisy peak of a well-damped mode (the 1st mode under slip-stick of
   the 2nd) is located by its whole shape, not by its noisiest bin.

Several records of separate vibration events (equal length) are identified
together: each is detrended on its own (step 1), their Welch spectra (step 2)
are averaged, and steps 3-5 run on the average; the frequencies' scatter
falls as one over the square root of the records (the
estimate of ``c_r'`` needs ``omega2`` within a few tenths of a percent, more
than one 16 s record holds), and the sigma below sums ``K_eff`` over them.

Fewer than two such peaks raise :class:`IdentificationError` naming what was
found: the caller keeps its old model.

**Uncertainty of each frequency** (one standard deviation, reported beside it).
The fit of step 5 is a least-squares fit of ``log P`` with residuals that are
neither independent nor of unit variance, so its own covariance is not the
frequency's. Its sandwich form is: with ``J`` the Jacobian of the log-model at
the solution and ``S`` the covariance of the log-spectrum bins,

    cov(p) = (J^T J)^-1 J^T S J (J^T J)^-1.

``S`` is known from how the spectrum was made. A Welch average of ``K``
Hann segments of ``N`` samples overlapping by ``N - R`` is, per bin, a scaled
chi-square with ``2 K_eff`` degrees of freedom, ``K_eff = K / (1 + 2 sum_l
(1 - l/K) rho(l R))`` with ``rho(s) = (sum_n w_n w_{n+s} / sum_n w_n^2)^2``
(Welch 1967, Eq. 12), so ``var(log P) = psi'(K_eff)`` (the trigamma function,
-> 1/K_eff for many segments). Zero padding and the window correlate
neighbouring bins: bins ``d`` padded steps apart correlate as ``|sum_n w_n^2
exp(-2 pi i d n / (pad N))|^2 / (sum_n w_n^2)^2``. A Monte-Carlo check over
records of two noise-driven resonances (``tests/estimator/test_identification.py``)
finds the root-mean-square error within 0.7-1.5 of this sigma and about 95 %
of the estimates within 2 sigma. A fit that fails or ends on its bounds
keeps the maximum's frequency with the conservative sigma of one unpadded
bin, ``1 / (N dt)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.signal
import scipy.special
from numpy.typing import NDArray

from traction_contract.errors import IdentificationError, ParameterError
from traction_runtime.validation import require_fields_positive, require_positive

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
    segment_s
        Length of the averaged FFT segments, s.
    pad_factor
        Zero padding of each segment's FFT (spectral interpolation), >= 1.
    smoothing_hz
        Width of the Savitzky-Golay window on the spectrum, Hz.
    min_snr
        A peak's amplitude must exceed this multiple of the in-band median amplitude.
    min_separation_hz
        Two accepted peaks lie at least this far apart, Hz.
    min_prominence
        A peak's prominence must be at least this fraction of its height, (0, 1].
    fit_half_width_hz
        Half-width of the resonance fit around each maximum, Hz.
    """

    band_hz: tuple[float, float] = (8.0, 150.0)
    detrend_degree: int = 3
    segment_s: float = 4.0
    pad_factor: int = 4
    smoothing_hz: float = 2.0
    min_snr: float = 3.0
    min_separation_hz: float = 10.0
    min_prominence: float = 0.5
    fit_half_width_hz: float = 4.0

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
        if not (math.isfinite(self.min_prominence) and 0.0 < self.min_prominence <= 1.0):
            raise ParameterError(
                f"IdentificationSettings.min_prominence must be in (0, 1], got {self.min_prominence!r}"
            )
        require_fields_positive(self, "segment_s", "smoothing_hz", "min_snr", "min_separation_hz", "fit_half_width_hz")


@dataclass(frozen=True)
class IdentificationResult:
    """Identified frequencies and the evidence for them."""

    omega2_rad_s: float
    omega3_rad_s: float
    snr: tuple[float, float]  # peak amplitude / in-band median
    samples: int
    duration_s: float
    #: one standard deviation of (omega2, omega3), rad/s (module docstring)
    sigma_rad_s: tuple[float, float] = (math.nan, math.nan)
    #: records of separate vibration events whose spectra were averaged (``samples`` counts them all)
    records: int = 1

    def as_dict(self) -> dict[str, float | int]:
        """JSON-ready (``traction identify --json``)."""
        return {
            "omega2_rad_s": self.omega2_rad_s,
            "omega3_rad_s": self.omega3_rad_s,
            "f2_hz": self.omega2_rad_s / (2 * math.pi),
            "f3_hz": self.omega3_rad_s / (2 * math.pi),
            "omega2_sigma_rad_s": self.sigma_rad_s[0],
            "omega3_sigma_rad_s": self.sigma_rad_s[1],
            "f2_sigma_hz": self.sigma_rad_s[0] / (2 * math.pi),
            "f3_sigma_hz": self.sigma_rad_s[1] / (2 * math.pi),
            "snr2": self.snr[0],
            "snr3": self.snr[1],
            "samples": self.samples,
            "duration_s": self.duration_s,
            "records": self.records,
        }


def power_spectrum(
    signal: FloatArray | Sequence[FloatArray], dt_s: float, settings: IdentificationSettings | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Steps 1-3: ``(f_hz, averaged power spectrum, smoothed amplitude spectrum)``.

    ``signal`` is one record, or several equal-length records of separate vibration events: each is
    detrended on its own (step 1), and their Welch spectra (step 2) are averaged before the smoothing.
    """
    st = IdentificationSettings() if settings is None else settings
    return _spectra(_records(signal), dt_s, st)


def _spectra(
    records: list[FloatArray], dt_s: float, st: IdentificationSettings
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`power_spectrum` of records already made one list by :func:`_records`."""
    f, pxx = _welch(records[0], dt_s, st, 0, len(records))
    for i, x in enumerate(records[1:], start=1):
        pxx = pxx + _welch(x, dt_s, st, i, len(records))[1]
    if len(records) > 1:
        pxx = pxx / len(records)
    amp = np.sqrt(pxx)
    df = f[1] - f[0]
    win = max(5, round(st.smoothing_hz / df) | 1)
    smooth = scipy.signal.savgol_filter(amp, win, 2, mode="interp") if win < amp.size else amp.copy()
    return np.asarray(f, dtype=float), np.asarray(pxx, dtype=float), np.clip(np.asarray(smooth, dtype=float), 0.0, None)


def _records(signal: FloatArray | Sequence[FloatArray]) -> list[FloatArray]:
    """One record (1-D) or several of one length (a sequence of them, or the rows of a 2-D array)."""
    try:
        arr = np.asarray(signal, dtype=float)
    except ValueError as exc:  # a ragged sequence
        lengths = sorted({len(x) for x in signal})
        raise IdentificationError(
            f"the records of several vibration events must have one length, got lengths {lengths}"
        ) from exc
    if arr.ndim == 2 and arr.shape[0] >= 1:
        return list(arr)
    return [arr]


def _welch(
    x: FloatArray, dt_s: float, st: IdentificationSettings, index: int, count: int
) -> tuple[FloatArray, FloatArray]:
    """Steps 1-2 of one record: the polynomial detrend and the averaged, zero-padded Welch spectrum."""
    where = f" in record {index}" if count > 1 else ""
    if x.ndim != 1 or x.size < 64:
        raise IdentificationError(
            f"natural identification needs >= 64 samples of one signal{where}, got shape {x.shape}"
        )
    if not np.all(np.isfinite(x)):
        bad = int(np.flatnonzero(~np.isfinite(x))[0])
        raise IdentificationError(f"speed signal{where} is not finite at sample {bad} (value {x[bad]!r})")
    require_positive("dt_s", dt_s)
    t = np.arange(x.size) * dt_s
    trend = np.polynomial.Polynomial.fit(t, x, st.detrend_degree)
    resid = x - trend(t)
    if float(np.ptp(resid)) <= 1e-9 * max(1.0, float(np.max(np.abs(x)))):
        raise IdentificationError(f"speed signal{where} has no spectral content beyond its trend (constant signal?)")
    nper = segment_samples(x.size, dt_s, st)
    f, pxx = scipy.signal.welch(
        resid, fs=1.0 / dt_s, window="hann", nperseg=nper, noverlap=(3 * nper) // 4, nfft=st.pad_factor * nper
    )
    return np.asarray(f, dtype=float), np.asarray(pxx, dtype=float)


def segment_samples(n: int, dt_s: float, settings: IdentificationSettings) -> int:
    """Samples per Welch segment of a record of ``n`` samples (``segment_s``, at least 64, at most ``n``)."""
    return min(n, max(64, round(settings.segment_s / dt_s)))


@dataclass(frozen=True)
class SpectrumStatistics:
    """How the averaged spectrum was made, for the covariance of its log bins (module docstring)."""

    nper: int
    segments: int  # per record
    pad_factor: int
    records: int = 1  # independent records averaged (separate vibration events)

    @classmethod
    def of(cls, n: int, dt_s: float, settings: IdentificationSettings, records: int = 1) -> SpectrumStatistics:
        """The Welch layout :func:`power_spectrum` uses for ``records`` records of ``n`` samples each."""
        nper = segment_samples(n, dt_s, settings)
        hop = nper - (3 * nper) // 4
        return cls(nper, 1 + (n - nper) // hop, settings.pad_factor, records)

    def effective_segments(self) -> float:
        """``K_eff`` of overlapping Hann segments (Welch 1967, Eq. 12), summed over independent records."""
        w = scipy.signal.get_window("hann", self.nper)
        hop, k, norm = self.nper - (3 * self.nper) // 4, self.segments, float(np.sum(w * w))
        lags = [
            (1.0 - lag / k) * (float(np.sum(w[: self.nper - lag * hop] * w[lag * hop :])) / norm) ** 2
            for lag in range(1, k)
            if lag * hop < self.nper
        ]
        return self.records * k / (1.0 + 2.0 * sum(lags))

    def log_bin_covariance(self, m: int) -> FloatArray:
        """Covariance of ``m`` consecutive bins of ``log P``: ``psi'(K_eff)`` times the bins' window correlation."""
        w2 = scipy.signal.get_window("hann", self.nper) ** 2
        n = np.arange(self.nper)
        d = np.arange(m)
        kernel = np.abs(np.exp(-2j * np.pi * np.outer(d, n) / (self.pad_factor * self.nper)) @ w2) ** 2
        corr = kernel / float(np.sum(w2)) ** 2
        lag = np.abs(np.subtract.outer(d, d))
        return np.asarray(float(scipy.special.polygamma(1, self.effective_segments())) * corr[lag], dtype=float)


def _resonance_fit(
    f: FloatArray, pxx: FloatArray, f_peak: float, half_width: float, stats: SpectrumStatistics, dt_s: float
) -> tuple[float, float]:
    """Step 5: centre frequency of a second-order resonance fitted around ``f_peak`` and its standard
    deviation, Hz (the sandwich covariance of the module docstring)."""
    fallback = (f_peak, 1.0 / (stats.nper * dt_s))  # one unpadded bin
    m = (f > f_peak - half_width) & (f < f_peak + half_width) & (pxx > 0)
    if np.count_nonzero(m) < 6:
        return fallback
    fx, py = f[m], pxx[m]
    peak = float(np.max(py))
    zeta0 = 0.05

    def res(p: FloatArray) -> FloatArray:
        f0, zeta, a, b = p
        model = a / ((f0**2 - fx**2) ** 2 + (2.0 * zeta * f0 * fx) ** 2) + b
        return np.asarray(np.log(model) - np.log(py))

    p0 = np.array([f_peak, zeta0, peak * (2 * zeta0 * f_peak**2) ** 2, float(np.min(py))])
    lo = np.array([f_peak - half_width, 1e-3, 0.0, 0.0])
    hi = np.array([f_peak + half_width, 0.5, np.inf, peak])
    try:
        sol = scipy.optimize.least_squares(res, p0, bounds=(lo, hi), x_scale="jac")
    except ValueError:
        return fallback
    f0 = float(sol.x[0])
    if not sol.success or not (lo[0] < f0 < hi[0]):
        return fallback
    jac = np.asarray(sol.jac, dtype=float)
    inv = np.linalg.pinv(jac.T @ jac)
    cov = inv @ jac.T @ stats.log_bin_covariance(fx.size) @ jac @ inv
    sigma = math.sqrt(max(float(cov[0, 0]), 0.0))
    return (f0, sigma) if math.isfinite(sigma) and sigma > 0 else fallback


def natural_identification(
    signal: FloatArray | Sequence[FloatArray], dt_s: float, settings: IdentificationSettings | None = None
) -> IdentificationResult:
    """Natural identification (Sec. 4.5, Sec. 8.1): ``omega2`` and ``omega3`` from a speed signal.

    Steps 1-5 of the module docstring: detrend, Welch spectrum, polynomial smoothing, the two most prominent
    maxima in the search band above the noise floor, and a resonance fit around each for the frequency
    and its uncertainty.

    Parameters
    ----------
    signal
        The motor speed, rad/s: one record, or several equal-length records of separate vibration events (a
        sequence, or the rows of a 2-D array), whose spectra are averaged (:func:`power_spectrum`): the
        frequency's scatter falls as one over the square root of the records.
    dt_s
        Sample period, s.
    settings
        The search band, noise-floor and prominence thresholds, smoothing and fit widths (default
        :class:`IdentificationSettings`).

    Returns
    -------
    IdentificationResult
        ``omega2``, ``omega3`` (rad/s), their signal-to-noise ratios and 1-sigma uncertainties (``K_eff``
        summed over the records), the samples and seconds used, the records averaged.

    Raises
    ------
    ParameterError
        A search band reaching the Nyquist frequency.
    IdentificationError
        No spectral content in the band, or fewer than two modes above the thresholds (what was found is
        named, with the advice that fits it).
    """
    st = IdentificationSettings() if settings is None else settings
    records = _records(signal)
    f, pxx, smooth = _spectra(records, dt_s, st)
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
    keep = props["prominences"] >= st.min_prominence * props["peak_heights"]
    peaks, props = peaks[keep], {k: v[keep] for k, v in props.items()}
    if peaks.size < 2:
        found = ", ".join(f"{f[idx[p]]:.1f} Hz (SNR {smooth[idx[p]] / floor:.1f})" for p in peaks) or "none"
        # the advice follows what was found: slip-stick excites the wheelset mode (omega3) alone, so a record
        # full of it cannot be the remedy (the old advice said "record during slip-stick" there too)
        only_high = peaks.size == 1 and f[idx[peaks[0]]] > 40.0
        advice = (
            "only the wheelset mode is excited, as slip-stick excites it alone: record with fluctuating adhesion "
            "and a lower Kp, not only slip-stick, so that omega2 shows too (Sec. 4.5)"
            if only_high
            else "lower Kp further, or record on rougher rail / with fluctuating adhesion (Sec. 4.5)"
        )
        raise IdentificationError(
            f"fewer than two vibration modes excited in {lo:g}-{hi:g} Hz above {st.min_snr:g} x the median "
            f"spectrum: found {found}; {advice}"
        )
    best = np.sort(peaks[np.argsort(props["prominences"])[-2:]])
    n = int(records[0].size)
    stats = SpectrumStatistics.of(n, dt_s, st, len(records))
    fits = [_resonance_fit(f, pxx, float(f[idx[p]]), st.fit_half_width_hz, stats, dt_s) for p in best]
    out = [2 * math.pi * f0 for f0, _ in fits]
    sig = [2 * math.pi * s0 for _, s0 in fits]
    snr = [float(smooth[idx[p]] / floor) for p in best]
    total = n * len(records)
    return IdentificationResult(
        out[0], out[1], (snr[0], snr[1]), total, float(total * dt_s), (sig[0], sig[1]), len(records)
    )
