"""Load cycles and fatigue damage of the wheelset shaft (seed Sec. 8.4).

Streaming, as :mod:`traction_monitor.analysis`: the state is carried between chunks and the result does not
depend on the chunking (checked in the tests).

* :class:`LoadCycleCounter`: rainflow counting (ASTM E1049, ``fatpack``) of T67 and T45 with the residue
  carried between chunks, the load-cycle histogram of T67 amplitude over wheel slip (Fig. 8.4), and Miner
  damage on a documented S-N curve (:data:`AXLE_SN_CURVE`);
* :class:`DamageState`: an axle's accumulated damage, kept in a JSON file across runs.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import fatpack
import numpy as np
from numpy.typing import NDArray

from traction_contract.errors import ParameterError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SNCurve:
    """Shear S-N curve of the wheelset shaft on the stress range.

    Parameters
    ----------
    detail_category_mpa
        Characteristic shear stress range at ``2e6`` cycles, MPa.
    slope
        Basquin slope ``m``.
    cutoff_cycles
        Ranges below the stress at this endurance do no damage.
    shaft_diameter_m
        Diameter of the solid wheelset shaft; ``tau = 16 T / (pi d^3)``.
    """

    detail_category_mpa: float = 100.0
    slope: float = 5.0
    cutoff_cycles: float = 1e8
    shaft_diameter_m: float = 0.20
    source: str = (
        "EN 1993-1-9 Tab. 8.1 shear detail category 100 (m = 5, cut-off at 1e8 cycles) applied to "
        "a solid 200 mm wheelset shaft; a conservative stand-in: EN 13103/13104 give permissible "
        "stresses for axle design but no S-N curve."
    )

    def stress_range_mpa(self, torque_range_nm: FloatArray) -> FloatArray:
        """Shear stress range of a torque range, MPa."""
        return np.asarray(16.0 * np.asarray(torque_range_nm) / (math.pi * self.shaft_diameter_m**3) / 1e6)

    def endurance(self, stress_range_mpa: FloatArray) -> FloatArray:
        """Cycles to failure at each stress range (inf below the cut-off)."""
        s = np.asarray(stress_range_mpa, dtype=float)
        cutoff_stress = self.detail_category_mpa * (2e6 / self.cutoff_cycles) ** (1.0 / self.slope)
        with np.errstate(divide="ignore"):
            n = 2e6 * (self.detail_category_mpa / s) ** self.slope
        return np.asarray(np.where(s > cutoff_stress, n, np.inf))

    def fatpack_curve(self) -> Any:
        """The same curve as a ``fatpack.BiLinearEnduranceCurve`` (cross-check)."""
        curve = fatpack.BiLinearEnduranceCurve(self.detail_category_mpa)
        curve.Nc = 2e6
        curve.m1 = self.slope
        curve.m2 = 1e12  # practically a cut-off
        curve.Nd = self.cutoff_cycles
        return curve


AXLE_SN_CURVE = SNCurve()


def rainflow_cycles_with(
    reversals: FloatArray, tags: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``fatpack.find_rainflow_cycles`` (the 4-point rainflow algorithm, ASTM E1049), carrying a tag per
    reversal: returns the cycles (N x 2 values), the mean tag of each cycle's two reversals, the residue and
    its tags. The same comparisons in the same order as fatpack's, so the cycles and residue are the same
    (``tests/monitor/test_analysis.py`` checks them against fatpack on random series)."""
    vals: list[float] = []
    tg: list[float] = []
    cycles: list[tuple[float, float]] = []
    cycle_tags: list[float] = []
    for v, g in zip(np.asarray(reversals, dtype=float).tolist(), np.asarray(tags, dtype=float).tolist(), strict=True):
        vals.append(v)
        tg.append(g)
        while len(vals) >= 4:
            s0, s1, s2, s3 = vals[-4], vals[-3], vals[-2], vals[-1]
            d2 = abs(s2 - s1)
            if d2 <= abs(s1 - s0) and d2 <= abs(s3 - s2):
                cycles.append((s1, s2))
                cycle_tags.append(0.5 * (tg[-3] + tg[-2]))
                del vals[-3:-1]
                del tg[-3:-1]
            else:
                break
    out = np.asarray(cycles, dtype=float).reshape(-1, 2)
    return out, np.asarray(cycle_tags, dtype=float), np.asarray(vals, dtype=float), np.asarray(tg, dtype=float)


@dataclass
class LoadCycleCounter:
    """Streaming rainflow counting of one torque signal with Miner damage.

    Reversals are found on a fixed grid of ``levels`` classes over
    ``[-range_nm, range_nm]`` (``fatpack.find_reversals``) and counted by
    ``fatpack.find_rainflow_cycles``; the rainflow residue and the raw samples
    after the last certain reversal are carried to the next chunk, so the
    cycles counted do not depend on the chunking.
    """

    range_nm: float = 400_000.0
    levels: int = 800
    curve: SNCurve = field(default_factory=SNCurve)
    slip_edges_m_s: FloatArray = field(default_factory=lambda: np.linspace(0.0, 2.0, 21))
    amplitude_edges_nm: FloatArray = field(default_factory=lambda: np.linspace(0.0, 150e3, 16))
    damage: float = 0.0
    cycles: float = 0.0
    max_carry: int = 20_000
    _residue: FloatArray = field(default_factory=lambda: np.zeros(0))
    _carry: FloatArray = field(default_factory=lambda: np.zeros(0))
    _carry_slip: FloatArray = field(default_factory=lambda: np.zeros(0))
    _residue_slip: FloatArray = field(default_factory=lambda: np.zeros(0))
    _started: bool = False
    load_histogram: FloatArray = field(init=False)
    range_histogram: FloatArray = field(init=False)

    def __post_init__(self) -> None:
        self.load_histogram = np.zeros((self.slip_edges_m_s.size - 1, self.amplitude_edges_nm.size - 1))
        self.range_edges_nm = np.linspace(0.0, 2 * self.range_nm, 41)
        self.range_histogram = np.zeros(self.range_edges_nm.size - 1)

    def feed(self, torque_nm: FloatArray, slip_m_s: FloatArray | None = None) -> None:
        """Count the full cycles closed by this chunk; damage and histograms accumulate.

        The raw samples after the last certain reversal are carried to the next
        chunk, so reversal detection sees the same signal whatever the chunking.
        Each reversal keeps the slip of its own sample, and each cycle is binned at
        the mean slip of its two reversals (Fig. 8.4): the load-cycle histogram
        does not depend on the chunking or on the rate a replay feeds it.
        """
        chunk = np.clip(np.asarray(torque_nm, dtype=float), -self.range_nm, self.range_nm)
        slip = np.zeros(chunk.size) if slip_m_s is None else np.asarray(slip_m_s, dtype=float)
        y = np.concatenate([self._carry, chunk]) if self._carry.size else chunk
        ys = np.concatenate([self._carry_slip, slip]) if self._carry_slip.size else slip
        if y.size < 8:
            self._carry, self._carry_slip = y, ys
            return
        try:
            rev, idx = fatpack.find_reversals(y, k=self.levels, ymin=-self.range_nm, ymax=self.range_nm)
        except IndexError:  # fatpack needs two class changes; a flat piece has none
            rev = idx = np.zeros(0)
        if rev.size < 3:
            self._carry, self._carry_slip = y[-self.max_carry :], ys[-self.max_carry :]
            return
        # the last reversal may still move: keep from the second-to-last one on
        first = 1 if self._started else 0
        rev_slip = ys[np.asarray(idx, dtype=int)]
        self._carry, self._carry_slip = y[int(idx[-2]) :][-self.max_carry :], ys[int(idx[-2]) :][-self.max_carry :]
        self._started = True
        self._count(rev[first:-1], rev_slip[first:-1])

    def finish(self) -> None:
        """End of the signal: the carried reversals are certain now; count what they close."""
        y, ys = self._carry, self._carry_slip
        self._carry, self._carry_slip = np.zeros(0), np.zeros(0)
        if y.size < 2:
            return
        try:
            rev, idx = fatpack.find_reversals(y, k=self.levels, ymin=-self.range_nm, ymax=self.range_nm)
        except IndexError:
            return
        rev_slip = ys[np.asarray(idx, dtype=int)]
        first = 1 if self._started else 0
        self._count(rev[first:], rev_slip[first:])
        self._started = True

    def _count(self, final: FloatArray, final_slip: FloatArray) -> None:
        seq = np.concatenate([self._residue, final]) if self._residue.size else np.asarray(final, dtype=float)
        seq_slip = np.concatenate([self._residue_slip, final_slip]) if self._residue_slip.size else final_slip
        if seq.size < 3:
            self._residue, self._residue_slip = seq, np.asarray(seq_slip, dtype=float)
            return
        cycles, cycle_slips, self._residue, self._residue_slip = rainflow_cycles_with(seq, seq_slip)
        if len(cycles) == 0:
            return
        ranges = np.abs(cycles[:, 1] - cycles[:, 0])
        stress = self.curve.stress_range_mpa(ranges)
        self.damage += float(np.sum(1.0 / self.curve.endurance(stress)))
        self.cycles += float(len(ranges))
        self.range_histogram += np.histogram(ranges, self.range_edges_nm)[0]
        amp = np.clip(ranges / 2.0, 0, self.amplitude_edges_nm[-1] - 1e-9)
        edges = self.slip_edges_m_s
        slip_c = np.clip(np.nan_to_num(cycle_slips, nan=edges[0]), edges[0], edges[-1] - 1e-12)
        self.load_histogram += np.histogram2d(slip_c, amp, [edges, self.amplitude_edges_nm])[0]

    def residue_damage(self) -> float:
        """Damage of the residue counted as half cycles (ASTM E1049 end treatment)."""
        if self._residue.size < 2:
            return 0.0
        ranges = np.abs(np.diff(self._residue))
        return float(0.5 * np.sum(1.0 / self.curve.endurance(self.curve.stress_range_mpa(ranges))))


@dataclass
class DamageState:
    """Accumulated Miner damage of one axle across runs, stored as JSON."""

    axle: str
    wheelset_shaft_damage: float = 0.0
    hollow_shaft_damage: float = 0.0
    runs: int = 0

    @classmethod
    def load(cls, path: str | Path, axle: str) -> DamageState:
        """Read the state (a missing file is a new axle)."""
        p = Path(path)
        if not p.exists():
            return cls(axle=axle)
        try:
            data = json.loads(p.read_text())
            state = cls(**data)
        except (ValueError, TypeError) as exc:
            raise ParameterError(f"damage state file {p} is malformed: {exc}") from exc
        if state.axle != axle:
            raise ParameterError(f"damage state file {p} belongs to axle {state.axle!r}, not {axle!r}")
        return state

    def save(self, path: str | Path) -> None:
        """Write atomically."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_suffix(p.suffix + ".tmp")
        tmp.write_text(json.dumps(asdict(self), indent=2))
        tmp.replace(p)
