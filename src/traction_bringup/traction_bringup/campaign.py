"""Test-run campaign of Tab. 8.1: many slip-stick events per control scheme, the same events for every scheme.

Pure numerics (no rclpy): each event runs the plant core
(:class:`traction_plant.simulation.Simulator`) closed by the controller core
(:class:`traction_controller.core.TractionControllerCore`, the code the
controller node runs) for one scheme.

The events (seed Sec. 3.2.3, Fig. 3.10, Sec. 8.5)
-----------------------------------------------
Event ``i`` of a campaign with seed ``s`` draws its conditions from
``numpy.random.default_rng([s, i])``, so an event is the same whatever runs it,
in whatever order:

* **falling-branch gradient** ``g``: the test-run distribution of Fig. 3.10b
  has no event above -0.04 s/m (the standard controller damps those), its mode
  near -0.06 s/m, a tail to the worst value ever measured, -0.13 s/m, and an
  expected value of -0.071 s/m (Tab. 8.1, standard). We take
  ``g = -0.04 - X`` with ``X`` gamma-distributed, shape ``k`` and scale
  ``theta`` such that the mode ``(k - 1) theta = 0.02`` and the mean
  ``k theta = 0.031`` s/m (``k = 2.82``, ``theta = 0.011``), truncated to
  ``g >= -0.13`` by redrawing;
* **slip** ``Dv`` at which the indirect wheel sits on the falling branch:
  uniform in [0.6, 0.9] m/s (the three levels of Fig. 3.5);
* **adhesion fluctuation**: the plant's Ornstein-Uhlenbeck noise on the
  adhesion force, relative standard deviation uniform in [0.005, 0.02],
  correlation time 50 ms;
* **trigger**: the disturbance that starts the event, a burst of four periods
  of the wheelset-torsion frequency on ``T*``, amplitude uniform in
  [2, 6] kN*m, 2 s after the start-up (as
  :func:`traction_controller.limits.event_growth_rate_1_s` starts its events).

The adhesion curve is :meth:`AdhesionCurve.from_falling_gradient` with exactly
``g`` at ``Dv``; the encoder is the plant's documented model; the noise seed
is the event's.

What is measured
----------------
The wheelset-shaft torque ``T67`` is band-passed around the torsion mode
(0.75-1.25 ``f``) and its envelope taken (Hilbert). The event's **amplitude**
is the envelope's maximum from ``settle_s`` (1 s, the start-up over the peak
of the curve excluded) to the end: an event may start from the noise and the
adhesion fluctuation before the trigger. It **vibrated** (a slip-stick
vibration occurred) when that amplitude reached ``vibration_threshold_nm``
(15 kN*m, about a quarter of the largest standard-scheme amplitude of about
57 kN*m; the background that noise and adhesion fluctuation drive in a damped
loop stays below 10 kN*m down to -0.125 s/m with modal state control), or when the passive readhesion had
to act (state STOP). The table (:func:`summarise`) scales
amplitudes by the largest standard-scheme amplitude of the campaign, as the
seed scales by ``max(T67)``.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import hashlib
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from traction_contract.errors import ParameterError
from traction_runtime.validation import require_fields_positive

FloatArray = NDArray[np.float64]


class CampaignScheme(enum.Enum):
    """Control schemes of the campaign (the columns of Tab. 8.1).

    The seed's table fixes the columns; which controller scheme each runs is the registry's
    (:attr:`traction_controller.schemes.SchemeEntry.campaign_column`; a test holds the two equal).
    """

    STANDARD = "standard"
    STANDARD_PASSIVE = "standard_passive"
    MODAL_STATE_PASSIVE = "modal_state_passive"
    VIRTUAL_ABSORBER_PASSIVE = "virtual_absorber_passive"
    VIRTUAL_FILTERS_PASSIVE = "virtual_filters_passive"


#: Tab. 8.1 of the seed (highly-stiff drive), keyed like :class:`CampaignScheme`.
SEED_TABLE_8_1: dict[str, dict[str, float]] = {
    "standard": {
        "amplitude_expected": 0.44,
        "amplitude_maximum": 1.0,
        "amplitude_maximum_occurrence": 0.35,
        "gradient_expected_s_m": -0.071,
        "damping_limit_s_m": -0.04,
        "vibration_occurrence_pct": 100.0,
    },
    "standard_passive": {
        "amplitude_expected": 0.33,
        "amplitude_maximum": 0.95,
        "amplitude_maximum_occurrence": 0.25,
        "gradient_expected_s_m": -0.070,
        "damping_limit_s_m": -0.04,
        "vibration_occurrence_pct": 100.0,
    },
    "modal_state_passive": {
        "amplitude_expected": 0.47,
        "amplitude_maximum": 0.75,
        "amplitude_maximum_occurrence": 0.45,
        "gradient_expected_s_m": -0.109,
        "damping_limit_s_m": -0.10,
        "vibration_occurrence_pct": 10.0,
    },
    "virtual_absorber_passive": {
        "amplitude_expected": 0.66,
        "amplitude_maximum": 0.66,
        "amplitude_maximum_occurrence": 0.66,
        "gradient_expected_s_m": -0.124,
        "damping_limit_s_m": -0.12,
        "vibration_occurrence_pct": 1.0,
    },
}


def _interval(name: str, lo: float, hi: float, low: float, high: float) -> None:
    for v in (lo, hi):
        if not (math.isfinite(v) and low <= v <= high):
            raise ParameterError(f"EventDistribution.{name} must lie in [{low}, {high}], got {v!r}")
    if lo > hi:
        raise ParameterError(f"EventDistribution.{name}: lower bound {lo} above upper bound {hi}")


@dataclass(frozen=True)
class EventDistribution:
    """Distributions the events are drawn from (module docstring)."""

    gradient_onset_s_m: float = -0.04
    gradient_shape: float = 2.82
    gradient_scale_s_m: float = 0.011
    gradient_worst_s_m: float = -0.13
    slip_m_s: tuple[float, float] = (0.6, 0.9)
    fluctuation_std: tuple[float, float] = (0.005, 0.02)
    kick_nm: tuple[float, float] = (2000.0, 6000.0)
    excursion_median_s: float = 1.0
    excursion_sigma: float = 0.5
    excursion_s: tuple[float, float] = (0.3, 3.0)
    recovered_gradient_s_m: float = -0.02

    def __post_init__(self) -> None:
        if not (math.isfinite(self.gradient_onset_s_m) and -0.1 < self.gradient_onset_s_m < 0):
            raise ParameterError(
                f"EventDistribution.gradient_onset_s_m must be in (-0.1, 0), got {self.gradient_onset_s_m!r}"
            )
        if not (math.isfinite(self.gradient_worst_s_m) and -0.2 <= self.gradient_worst_s_m < self.gradient_onset_s_m):
            raise ParameterError(
                "EventDistribution.gradient_worst_s_m must be in [-0.2, gradient_onset_s_m), "
                f"got {self.gradient_worst_s_m!r}"
            )
        require_fields_positive(self, "gradient_shape", "gradient_scale_s_m")
        _interval("slip_m_s", *self.slip_m_s, 0.05, 3.0)
        _interval("fluctuation_std", *self.fluctuation_std, 0.0, 0.2)
        _interval("kick_nm", *self.kick_nm, 0.0, 20_000.0)
        _interval("excursion_s", *self.excursion_s, 0.05, 30.0)
        if not (
            math.isfinite(self.excursion_median_s)
            and self.excursion_s[0] <= self.excursion_median_s <= self.excursion_s[1]
        ):
            raise ParameterError(
                f"EventDistribution.excursion_median_s must lie in excursion_s, got {self.excursion_median_s!r}"
            )
        if not (math.isfinite(self.excursion_sigma) and 0 <= self.excursion_sigma <= 3):
            raise ParameterError(f"EventDistribution.excursion_sigma must be in [0, 3], got {self.excursion_sigma!r}")
        if not (
            math.isfinite(self.recovered_gradient_s_m) and self.gradient_onset_s_m < self.recovered_gradient_s_m < 0
        ):
            raise ParameterError(
                "EventDistribution.recovered_gradient_s_m must be in (gradient_onset_s_m, 0), "
                f"got {self.recovered_gradient_s_m!r}"
            )

    @property
    def gradient_mode_s_m(self) -> float:
        """Most frequent gradient, ``onset - (k - 1) theta``."""
        return self.gradient_onset_s_m - (self.gradient_shape - 1.0) * self.gradient_scale_s_m


@dataclass(frozen=True)
class EventSpec:
    """One event's conditions."""

    index: int
    gradient_s_m: float
    slip_m_s: float
    fluctuation_std: float
    kick_nm: float
    excursion_s: float
    noise_seed: int


def draw_event(seed: int, index: int, dist: EventDistribution | None = None) -> EventSpec:
    """Event ``index`` of the campaign ``seed``: the same for every scheme, engine and order."""
    if index < 0:
        raise ParameterError(f"event index must be >= 0, got {index}")
    d = EventDistribution() if dist is None else dist
    rng = np.random.default_rng([seed, index])
    while True:
        g = d.gradient_onset_s_m - float(rng.gamma(d.gradient_shape, d.gradient_scale_s_m))
        if g >= d.gradient_worst_s_m:
            break
    return EventSpec(
        index=index,
        gradient_s_m=g,
        slip_m_s=float(rng.uniform(*d.slip_m_s)),
        fluctuation_std=float(rng.uniform(*d.fluctuation_std)),
        kick_nm=float(rng.uniform(*d.kick_nm)),
        excursion_s=float(
            np.clip(d.excursion_median_s * math.exp(d.excursion_sigma * rng.standard_normal()), *d.excursion_s)
        ),
        noise_seed=int(rng.integers(0, 2**31 - 1)),
    )


@dataclass(frozen=True)
class EventSettings:
    """Timing of one event and the vibration criterion (module docstring)."""

    kick_at_s: float = 2.0
    kick_cycles: int = 4
    observe_s: float = 1.0
    settle_s: float = 1.0
    vibration_threshold_nm: float = 15_000.0

    def __post_init__(self) -> None:
        require_fields_positive(self, "kick_at_s", "observe_s", "settle_s", "vibration_threshold_nm")
        if self.kick_at_s < 0.5 or self.observe_s < 0.5:
            raise ParameterError("EventSettings: kick_at_s and observe_s must be >= 0.5 s (start-up, envelope)")
        if self.settle_s >= self.kick_at_s:
            raise ParameterError(f"EventSettings.settle_s must be < kick_at_s, got {self.settle_s!r}")
        if not (isinstance(self.kick_cycles, int) and 1 <= self.kick_cycles <= 20):
            raise ParameterError(f"EventSettings.kick_cycles must be an int in [1, 20], got {self.kick_cycles!r}")


@dataclass(frozen=True)
class EventResult:
    """What one event did under one scheme (one line of the results file)."""

    scheme: str
    index: int
    gradient_s_m: float
    slip_m_s: float
    amplitude_nm: float
    amplitude_before_trigger_nm: float
    vibrated: bool
    passive_intervened: bool
    torque_lost_nms: float
    mean_tractive_torque_nm: float

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return dataclasses.asdict(self)

    @staticmethod
    def from_dict(data: dict[str, Any]) -> EventResult:
        """Inverse of :meth:`as_dict`; raises :class:`ParameterError` naming a missing or extra field."""
        fields = {f.name for f in dataclasses.fields(EventResult)}
        if set(data) != fields:
            raise ParameterError(
                f"event result fields differ: unknown {sorted(set(data) - fields)}, "
                f"missing {sorted(fields - set(data))}"
            )
        return EventResult(**data)


def run_event(
    drivetrain: str,
    scheme: CampaignScheme | str,
    spec: EventSpec,
    settings: EventSettings | None = None,
    recovered_gradient_s_m: float = EventDistribution.recovered_gradient_s_m,
) -> EventResult:
    """Simulate one event under one scheme (plant core + controller core at 1 kHz)."""
    from traction_controller.controller_design import build_core
    from traction_controller.core import State
    from traction_controller.design import SlipLoop, ramp
    from traction_controller.schemes import REGISTRY
    from traction_controller.speed import PIParameters
    from traction_monitor.analysis import torsion_envelope  # scipy.signal: imported here, not by the CLI's parser
    from traction_plant.adhesion import AdhesionCurve
    from traction_plant.components import AdhesionProfile, AdhesionSegment, SensorParameters
    from traction_plant.params_io import load_drivetrain
    from traction_plant.simulation import PlantConfig

    sch = CampaignScheme(scheme)
    st = EventSettings() if settings is None else settings
    params = load_drivetrain(drivetrain)
    curve = AdhesionCurve.from_falling_gradient(spec.gradient_s_m, at_slip_m_s=spec.slip_m_s)
    good = AdhesionCurve.from_falling_gradient(recovered_gradient_s_m, at_slip_m_s=spec.slip_m_s)
    end_s = st.kick_at_s + spec.excursion_s
    segments = (
        AdhesionSegment(0.0, good, good),
        AdhesionSegment(st.kick_at_s, curve, curve),
        AdhesionSegment(end_s, good, good),
    )
    profile = AdhesionProfile(segments=segments, fluctuation_std=spec.fluctuation_std)
    cfg = PlantConfig(params, adhesion=profile, sensor=SensorParameters(), seed=spec.noise_seed)
    core_scheme = _core_scheme(sch)
    core_entry = REGISTRY[core_scheme]
    core = build_core(core_scheme, PIParameters(), drivetrain)
    loop = SlipLoop(cfg, ramp(spec.slip_m_s, 0.3))
    f3 = loop.wheelset_mode_hz
    dt = cfg.dt_s
    burst_s = st.kick_cycles / f3
    steps = round((end_s + st.observe_s) / dt)
    kick_lo, kick_hi = round(st.kick_at_s / dt), round((st.kick_at_s + burst_s) / dt)
    t67 = np.empty(steps)
    te = np.empty(steps)
    k = 0

    def control(omega1_ref_rad_s: float, motor_speed_rad_s: float, torque_nm: float) -> float:
        # the core at the loop's current step k (read from the loop below: no callable built per step)
        return core.step(k, omega1_ref_rad_s, motor_speed_rad_s, torque_nm)

    for k in range(steps):
        burst = loop.burst_nm(k * dt, st.kick_at_s, spec.kick_nm) if kick_lo <= k < kick_hi else 0.0
        o = loop.step(k, control, burst)
        t67[k] = o.wheelset_shaft_torque_nm
        te[k] = o.electromagnetic_torque_nm
    env = torsion_envelope(t67, (0.75 * f3, 1.25 * f3), dt)  # the wheelset mode's band
    before = float(np.max(env[round(st.settle_s / dt) : kick_lo]))
    amplitude = max(before, float(np.max(env[kick_hi:])))
    passive = core_entry.passive_readhesion and any(tr.target is State.STOP for tr in core.transitions)
    return EventResult(
        scheme=sch.value,
        index=spec.index,
        gradient_s_m=spec.gradient_s_m,
        slip_m_s=spec.slip_m_s,
        amplitude_nm=amplitude,
        amplitude_before_trigger_nm=before,
        vibrated=bool(passive or amplitude >= st.vibration_threshold_nm),
        passive_intervened=bool(passive),
        torque_lost_nms=float(core.torque_lost_nms),
        mean_tractive_torque_nm=float(np.mean(te[kick_lo:])),
    )


def _core_scheme(scheme: CampaignScheme) -> Any:
    """The controller core's scheme behind a campaign column (the registry's ``campaign_column``).

    Every active scheme of Tab. 8.1 runs coupled with passive readhesion (the core's default).
    """
    from traction_controller.schemes import by_campaign_column

    return by_campaign_column(scheme.value).scheme


def prepare(drivetrain: str, schemes: Sequence[CampaignScheme | str]) -> None:
    """Run the design stage of every scheme in this process (cached; a worker does it once, not per event)."""
    from traction_controller.controller_design import controller_design
    from traction_controller.speed import PIParameters

    for sch in schemes:
        controller_design(_core_scheme(CampaignScheme(sch)), PIParameters(), drivetrain)


# --- the table ------------------------------------------------------------------------------------------
AMPLITUDE_BINS = np.linspace(0.0, 1.0, 21)  # Fig. 8.5a: 0.05 wide
GRADIENT_BINS = np.linspace(-0.14, -0.04, 11)  # Fig. 8.5b: 0.01 s/m wide


def summarise(results: Iterable[EventResult]) -> dict[str, dict[str, Any]]:
    """Tab. 8.1 per scheme from event results (order-independent: sorted by scheme and index first).

    Amplitudes are scaled by the largest standard-scheme amplitude (the largest
    of all schemes when the campaign has no standard run). Per scheme:
    ``amplitude_expected`` / ``amplitude_maximum`` over the vibrating events,
    ``amplitude_maximum_occurrence`` (centre of the fullest 0.05 bin),
    ``gradient_expected_s_m`` over the vibrating events, ``damping_limit_s_m``
    (the least negative gradient at which an event vibrated: every event above
    it was damped; when none vibrated, the steepest drawn gradient and
    ``damping_limit_is_bound`` true: the limit lies at or beyond it),
    ``vibration_occurrence_pct``, events, passive interventions, the torque
    lost to passive readhesion and both histograms.
    """
    order = {s.value: k for k, s in enumerate(CampaignScheme)}
    rows = sorted(results, key=lambda r: (order.get(r.scheme, len(order)), r.scheme, r.index))
    if not rows:
        raise ParameterError("no event results to summarise")
    by_scheme: dict[str, list[EventResult]] = {}
    for r in rows:
        by_scheme.setdefault(r.scheme, []).append(r)
    ref = by_scheme.get(CampaignScheme.STANDARD.value, rows)
    scale = max(r.amplitude_nm for r in ref)
    out: dict[str, dict[str, Any]] = {}
    for name, rs in by_scheme.items():
        vib = [r for r in rs if r.vibrated]
        amps = np.array([r.amplitude_nm / scale for r in vib])
        grads = np.array([r.gradient_s_m for r in vib])
        amp_hist = np.histogram(np.clip(amps, 0.0, 1.0), AMPLITUDE_BINS)[0] if vib else np.zeros(20, int)
        grad_hist = np.histogram(grads, GRADIENT_BINS)[0] if vib else np.zeros(10, int)
        centres = 0.5 * (AMPLITUDE_BINS[1:] + AMPLITUDE_BINS[:-1])
        out[name] = {
            "events": len(rs),
            "vibrating_events": len(vib),
            "vibration_occurrence_pct": 100.0 * len(vib) / len(rs),
            "amplitude_expected": float(np.mean(amps)) if vib else None,
            "amplitude_maximum": float(np.max(amps)) if vib else None,
            "amplitude_maximum_occurrence": float(centres[int(np.argmax(amp_hist))]) if vib else None,
            "gradient_expected_s_m": float(np.mean(grads)) if vib else None,
            "damping_limit_s_m": float(np.max(grads)) if vib else float(min(r.gradient_s_m for r in rs)),
            "damping_limit_is_bound": not vib,
            "passive_interventions": sum(r.passive_intervened for r in rs),
            "torque_lost_nms": float(sum(r.torque_lost_nms for r in rs)),
            "amplitude_scale_nm": scale,
            "amplitude_histogram_pct": [100.0 * c / len(rs) for c in amp_hist.tolist()],
            "gradient_histogram_pct": [100.0 * c / len(rs) for c in grad_hist.tolist()],
        }
    return out


#: The packages whose code and data decide an event's outcome (the plant, every controller design file, and
#: the monitor's offline envelope, :func:`traction_monitor.analysis.torsion_envelope`).
DECIDING_PACKAGES = ("traction_plant", "traction_estimator", "traction_controller", "traction_monitor")


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """SHA-256 over the sources and data files (``*.py``, ``*.yaml``) of :data:`DECIDING_PACKAGES`.

    Part of :func:`config_digest`: a re-tuned controller or a changed plant makes
    earlier results another campaign's, so a resume refuses them instead of
    mixing them in.
    """
    import importlib

    h = hashlib.sha256()
    for pkg in DECIDING_PACKAGES:
        root = Path(importlib.import_module(pkg).__file__ or "").parent
        for f in sorted(p for p in root.rglob("*") if p.suffix in (".py", ".yaml") and "__pycache__" not in p.parts):
            h.update(f.relative_to(root.parent).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def config_digest(drivetrain: str, seed: int, dist: EventDistribution, settings: EventSettings) -> str:
    """Identity of a campaign's conditions and code: a results file is resumed only under the same digest."""
    blob = json.dumps(
        {
            "drivetrain": drivetrain,
            "seed": seed,
            "distribution": dataclasses.asdict(dist),
            "settings": dataclasses.asdict(settings),
            "code": code_digest(),
        },
        sort_keys=True,
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def schemes_from(names: Sequence[str]) -> list[CampaignScheme]:
    """Parse scheme names; an unknown one raises naming it and the known ones."""
    out = []
    for n in names:
        try:
            out.append(CampaignScheme(n))
        except ValueError:
            known = ", ".join(s.value for s in CampaignScheme)
            raise ParameterError(f"unknown campaign scheme {n!r}; known: {known}") from None
    return out
