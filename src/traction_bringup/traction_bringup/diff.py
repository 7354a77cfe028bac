"""Comparing two recordings of one scenario step by step (``traction diff BAG_A BAG_B``).

Two versions, two shapes, a vehicle run against its lab run: the bags are aligned by the header's ``step``,
not by log time, so that lockstep and real-time bags compare alike. For every signal of :data:`SIGNALS` on
every topic the two bags share (each axle of a vehicle's bag on its own), the difference is
:class:`~traction_bringup.resim.SignalDiff`'s: over the steps both hold, the largest and the RMS difference
and the first step beyond the tolerance, with the steps only one bag holds; and per controller, the state
transitions (step, target state, cause) of both. A topic only one bag holds is named, not compared.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from traction_bringup.resim import SignalDiff, aligned, compare_signal, state_at, status_changes
from traction_bringup.tolerance import DEFAULT, Tolerances
from traction_contract import (
    CONTROLLER_STATUS,
    DRIVE_FEEDBACK,
    PLANT_STATE,
    TORQUE_COMMAND,
    VEHICLE_TRACTION,
    VIRTUAL_SENSORS,
    Topic,
)
from traction_contract.errors import BagError

#: what is compared: (topic, field, unit)
SIGNALS: tuple[tuple[Topic, str, str], ...] = (
    (TORQUE_COMMAND, "torque_reference_nm", "N*m"),
    (DRIVE_FEEDBACK, "motor_speed_rad_s", "rad/s"),
    (VIRTUAL_SENSORS, "wheelset_shaft_torque_nm", "N*m"),
    (PLANT_STATE, "electromagnetic_torque_nm", "N*m"),
    (PLANT_STATE, "wheelset_shaft_torque_nm", "N*m"),
    (PLANT_STATE, "indirect_wheel_slip_m_s", "m/s"),
    (VEHICLE_TRACTION, "tractive_effort_applied_n", "N"),
)
#: the default tolerance, in each signal's unit: the same code reproduces its own bags bit for bit
DEFAULT_TOLERANCE = DEFAULT
#: the compared signals' names (what ``--tolerance SIGNAL=VALUE`` names the end of)
SIGNAL_NAMES = tuple(f"{t.name}.{name}" for t, name, _ in SIGNALS)


@dataclass(frozen=True)
class DiffResult:
    """What ``traction diff`` prints and decides."""

    bags: tuple[str, str]
    signals: list[tuple[str, str, SignalDiff]]
    #: per controller/status topic: (transitions of A, transitions of B)
    transitions: dict[str, tuple[list[dict[str, Any]], list[dict[str, Any]]]]
    only_in: dict[str, list[str]]
    #: per shared signal and per shared ``controller/status`` (its state): steps, A, B on the steps both hold
    #: (what ``--plot`` draws; not in :meth:`as_dict`)
    series: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)

    @property
    def within(self) -> bool:
        """Every shared signal within tolerance on every step, no step in one bag only, the same transitions,
        and no compared topic in one bag only."""
        same_transitions = all(a == b for a, b in self.transitions.values())
        return all(d.within for _, _, d in self.signals) and same_transitions and not any(self.only_in.values())

    def as_dict(self) -> dict[str, Any]:
        """For ``--json``."""
        return {
            "bags": list(self.bags),
            "signals": [
                {
                    "signal": name,
                    "unit": unit,
                    "steps_compared": d.steps_compared,
                    "max_abs": d.max_abs,
                    "rms": d.rms,
                    "tolerance": d.tolerance,
                    "first_step_beyond": d.first_step_beyond,
                    "only_in_a_steps": d.missing_steps,
                    "only_in_b_steps": d.extra_steps,
                }
                for name, unit, d in self.signals
            ],
            "transitions": {t: {"a": a, "b": b, "differ": a != b} for t, (a, b) in self.transitions.items()},
            "only_in": self.only_in,
            "verdict": "within tolerance" if self.within else "different",
        }


def _read(path: Path, recover: bool) -> tuple[dict[str, dict[int, float]], dict[str, list[tuple[int, int, str]]]]:
    """Every signal of :data:`SIGNALS` by ``topic.field`` and step, and every controller's statuses."""
    from traction_monitor.bag import decoded

    topics = {t for t, _, _ in SIGNALS} | {CONTROLLER_STATUS}
    values: dict[str, dict[int, float]] = {}
    statuses: dict[str, list[tuple[int, int, str]]] = {}
    for topic, raw, m in decoded(path, *topics, recover=recover):
        if topic is CONTROLLER_STATUS:
            statuses.setdefault(raw.topic, []).append((int(m.step), int(m.state), str(m.transition_cause)))
            continue
        for t, name, _ in SIGNALS:
            if t is topic:
                values.setdefault(f"{raw.topic}.{name}", {}).setdefault(int(m.step), float(getattr(m, name)))
    return values, statuses


def diff(
    a: str | Path, b: str | Path, tolerance: float | Tolerances = DEFAULT_TOLERANCE, recover: bool = False
) -> DiffResult:
    """Compare bag ``b`` with bag ``a`` by step (module docstring).

    Raises
    ------
    ParameterError
        A tolerance that is not a finite number >= 0.
    BagError
        A bag that cannot be read, or two bags that share none of the compared topics.
    """
    from traction_monitor.bag import resolve_bag

    tol = Tolerances.of_value(tolerance)
    pa, pb = resolve_bag(a), resolve_bag(b)
    (va, sa), (vb, sb) = _read(pa, recover), _read(pb, recover)
    shared = sorted(set(va) & set(vb))
    if not shared:
        names = ", ".join(sorted({t.name for t, _, _ in SIGNALS}))
        raise BagError(f"bags {pa} and {pb} share none of the compared topics ({names})")
    units = {f"{t.name}.{n}": u for t, n, u in SIGNALS}
    signals = []
    for key in shared:
        unit = next(u for suffix, u in units.items() if key.endswith(suffix))
        signals.append((key, unit, compare_signal(key, va[key], vb[key], tol.of(key))))
    transitions = {t: (status_changes(sa[t]), status_changes(sb[t])) for t in sorted(set(sa) & set(sb))}
    only_in = {
        "a": sorted({k.rsplit(".", 1)[0] for k in set(va) - set(vb)} | (set(sa) - set(sb))),
        "b": sorted({k.rsplit(".", 1)[0] for k in set(vb) - set(va)} | (set(sb) - set(sa))),
    }
    series = {key: aligned(va[key], vb[key]) for key in shared}
    for topic in transitions:
        series[f"{topic}.state"] = _states(sa[topic], sb[topic])
    return DiffResult((str(pa), str(pb)), signals, transitions, only_in, series)


def _states(a: list[tuple[int, int, str]], b: list[tuple[int, int, str]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    steps = np.array(sorted({k for k, _, _ in a} | {k for k, _, _ in b}), np.int64)
    return steps, state_at(a, steps), state_at(b, steps)


def overlays(result: DiffResult) -> list[Any]:
    """What ``traction diff --plot DIR`` draws: A against B for every shared signal and controller state."""
    from traction_bringup.overlay import Overlay
    from traction_controller.core import State

    units = {key: unit for key, unit, _ in result.signals}
    out = []
    for key, (steps, a, b) in result.series.items():
        state = key.endswith("/status.state")
        unit, levels = ("state", tuple(s.name for s in State)) if state else (units[key], ())
        out.append(Overlay(key, key, unit, steps, a, b, "A", "B", levels))
    return out
