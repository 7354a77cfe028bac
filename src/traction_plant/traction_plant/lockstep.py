"""The drive's command policy without ROS: lockstep step matching and the real-time watchdog ramp.

The plant node (:mod:`traction_plant.node`) only converts messages; what a
command *means* is decided here, deterministically and testable without DDS.

Lockstep (docs/design.md, *Lockstep and real time*): at step ``k`` the drive applies exactly the
command with ``step == k``. :meth:`Lockstep.decide` classifies each command:

* ``APPLY``: the command of the current step, finite;
* ``DUPLICATE``: a repeat of the step just applied with the same torque, or an older step (ignored, counted);
* ``CONFLICT``: a different torque for the step just applied (a second commander: a fault);
* ``FUTURE``: a step not reached yet (a protocol violation: a fault);
* ``NON_FINITE``: NaN or infinite torque (a fault).

Real time: :class:`Watchdog` applies the latest command while it is younger
than ``timeout_s``; a late command, none yet, or a fault ramps the applied
torque to zero at ``ramp_nm_per_s`` (the same ramp as a deactivation).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from traction_contract.errors import ParameterError
from traction_runtime.authority import conflicting_command
from traction_runtime.validation import require_fields_positive


class Decision(enum.Enum):
    """What the drive does with one lockstep command."""

    APPLY = "apply"
    #: an old or repeated step (counted; worth a warning while the run goes on)
    DUPLICATE = "duplicate"
    #: not applied, nothing to report: before the start, after the end or a fault, a stale real-time command
    IGNORED = "ignored"
    CONFLICT = "conflict"
    FUTURE = "future"
    NON_FINITE = "non_finite"

    @property
    def is_fault(self) -> bool:
        """True for the decisions that stop a lockstep run."""
        return self in (Decision.CONFLICT, Decision.FUTURE, Decision.NON_FINITE)


def ramp_toward_zero(applied_nm: float, ramp_nm_per_s: float, dt_s: float) -> float:
    """One period of the torque ramp to zero.

    Parameters
    ----------
    applied_nm
        The torque applied in the last period, N·m.
    ramp_nm_per_s
        The ramp's rate, N·m/s (``watchdog.ramp_nm_per_s``).
    dt_s
        The control period, s.

    Returns
    -------
    float
        ``applied_nm`` with ``|T|`` reduced by ``ramp_nm_per_s * dt_s``, its sign kept, never past zero.
    """
    return math.copysign(max(0.0, abs(applied_nm) - ramp_nm_per_s * dt_s), applied_nm)


def ramp_steps(applied_nm: float, ramp_nm_per_s: float, dt_s: float) -> int:
    """How many periods :func:`ramp_toward_zero` takes from ``applied_nm`` to zero (what a deactivation publishes)."""
    n, t = 0, applied_nm
    while t != 0.0:
        t = ramp_toward_zero(t, ramp_nm_per_s, dt_s)
        n += 1
    return n


@dataclass
class Lockstep:
    """Step matching of the lockstep drive.

    Attributes
    ----------
    applied_step
        The last step whose command was applied (-1 before the first).
    applied_nm
        Its torque, N·m.
    duplicates
        Commands ignored as duplicates or stale.
    """

    applied_step: int = -1
    applied_nm: float = 0.0
    duplicates: int = 0

    def decide(self, current_step: int, command_step: int, torque_nm: float) -> tuple[Decision, str]:
        """Classify a command received while the drive waits for ``current_step``; returns (decision, reason).

        ``APPLY`` records the command as applied; the caller then advances the plant.
        """
        if command_step < current_step:
            conflict = (
                conflicting_command(command_step, self.applied_nm, torque_nm)
                if command_step == self.applied_step
                else None
            )
            if conflict is not None:
                return Decision.CONFLICT, conflict
            self.duplicates += 1
            return Decision.DUPLICATE, f"duplicate drive/torque_command for step {command_step} (at {current_step})"
        if command_step > current_step:
            return (
                Decision.FUTURE,
                f"lockstep: drive/torque_command for step {command_step} while at step {current_step}",
            )
        if not math.isfinite(torque_nm):
            return Decision.NON_FINITE, (
                f"lockstep: drive/torque_command step {current_step}: torque_reference_nm = {torque_nm!r} is not finite"
            )
        self.applied_step, self.applied_nm = command_step, float(torque_nm)
        return Decision.APPLY, ""


@dataclass
class Watchdog:
    """The real-time drive's dead-man: apply the latest command while fresh, else ramp to zero.

    Parameters
    ----------
    timeout_s
        A command older than this is late.
    ramp_nm_per_s
        Ramp rate to zero when late, before the first command, or in a fault.
    dt_s
        Control period.

    Attributes
    ----------
    trips
        How often a command became late (a trip that recovers on the next fresh command still counts).
    late_periods
        Periods applied under a tripped watchdog (the torque ramping toward zero).
    """

    timeout_s: float
    ramp_nm_per_s: float
    dt_s: float
    latest_nm: float | None = None
    latest_time_s: float = -math.inf
    applied_nm: float = 0.0
    tripped: bool = False
    trips: int = 0
    late_periods: int = 0

    def __post_init__(self) -> None:
        require_fields_positive(self, "timeout_s", "ramp_nm_per_s", "dt_s")

    def command(self, torque_nm: float, now_s: float) -> None:
        """A fresh, finite command at ``now_s`` (monotonic seconds)."""
        self.latest_nm, self.latest_time_s = float(torque_nm), now_s

    def is_stale(self, current_step: int, command_step: int) -> bool:
        """A command whose step is older than the timeout allows (e.g. a transient-local history) is stale."""
        return (current_step - command_step) * self.dt_s > self.timeout_s

    def tick(self, now_s: float, fault: bool = False) -> tuple[float, bool]:
        """The torque to apply in this period and whether the watchdog just tripped (a late command)."""
        late = self.latest_nm is not None and now_s - self.latest_time_s > self.timeout_s
        just_tripped = late and not self.tripped
        self.tripped = late
        self.trips += just_tripped
        self.late_periods += late
        if late or fault or self.latest_nm is None:
            self.applied_nm = ramp_toward_zero(self.applied_nm, self.ramp_nm_per_s, self.dt_s)
        else:
            self.applied_nm = self.latest_nm
        return self.applied_nm, just_tripped


class CommandLatency:
    """The real-time drive's own measure of its controller: publish of step ``k`` -> arrival of step ``k``'s command.

    The drive stamps each step when it has published it (:meth:`sent`) and each command of a step it has
    sent when it arrives (:meth:`answered`, the first command of a step only). The latencies go into a
    histogram of fixed bins (``resolution_s`` wide up to ``range_s``, one overflow bin, its maximum kept
    exactly), so a run of any length costs no allocation per step; the percentiles are the bins' upper edges
    (an over-estimate by at most ``resolution_s``). The sent times live in a ring of ``ring`` steps: a command
    more than ``ring`` steps late counts as unanswered (the watchdog has tripped long before).

    Parameters
    ----------
    resolution_s, range_s
        Bin width and the histogram's range, s (defaults: 10 us up to 100 ms).
    ring
        Steps whose sent time is kept.
    """

    def __init__(self, resolution_s: float = 1e-5, range_s: float = 0.1, ring: int = 4096) -> None:
        if not (resolution_s > 0 and range_s > resolution_s and ring > 0):
            raise ParameterError(
                f"CommandLatency: resolution_s {resolution_s!r}, range_s {range_s!r}, ring {ring!r} "
                "must be positive, range_s > resolution_s"
            )
        self.resolution_s = float(resolution_s)
        self.bins = math.ceil(range_s / resolution_s)
        self.counts = np.zeros(self.bins + 1, dtype=np.int64)  # the last bin: at or beyond range_s
        self.ring = int(ring)
        self._sent_s = np.full(self.ring, math.nan)
        self._sent_step = np.full(self.ring, -1, dtype=np.int64)
        self.steps_sent = 0
        self.steps_answered = 0
        self.max_s = 0.0

    def sent(self, step: int, now_s: float) -> None:
        """Step ``step`` was published at ``now_s`` (monotonic seconds)."""
        i = step % self.ring
        self._sent_s[i], self._sent_step[i] = now_s, step
        self.steps_sent += 1

    def answered(self, step: int, now_s: float) -> float | None:
        """The command of ``step`` arrived at ``now_s``: its latency, s (``None`` if the step is not in the ring,
        or already answered)."""
        i = step % self.ring
        if self._sent_step[i] != step:
            return None
        latency = now_s - float(self._sent_s[i])
        self._sent_step[i] = -1  # the first command of a step counts
        self.counts[min(self.bins, max(0, int(latency / self.resolution_s)))] += 1
        self.steps_answered += 1
        self.max_s = max(self.max_s, latency)
        return latency

    def percentile_s(self, q: float) -> float:
        """The ``q``-th percentile (0..100) of the answered steps' latency, s (the bin's upper edge; the maximum
        for the overflow bin; NaN before any)."""
        if self.steps_answered == 0:
            return math.nan
        rank = q / 100.0 * self.steps_answered
        i = int(np.searchsorted(np.cumsum(self.counts), max(1.0, math.ceil(rank))))
        return self.max_s if i >= self.bins else min(self.max_s, (i + 1) * self.resolution_s)

    def within(self, limit_s: float) -> int:
        """Steps answered within ``limit_s`` (to the bin: a bin counts when its upper edge is within)."""
        return int(self.counts[: min(self.bins, round(limit_s / self.resolution_s))].sum())

    def summary(self, limit_s: float = 2e-3) -> dict[str, float | int]:
        """p50, p99, maximum (ms), the steps sent and answered, and the share of the sent steps answered within
        ``limit_s`` (percent)."""
        return {
            "p50_ms": 1e3 * self.percentile_s(50),
            "p99_ms": 1e3 * self.percentile_s(99),
            "max_ms": 1e3 * self.max_s,
            "steps_sent": self.steps_sent,
            "steps_answered": self.steps_answered,
            "limit_ms": 1e3 * limit_s,
            "within_limit_percent": 100.0 * self.within(limit_s) / self.steps_sent if self.steps_sent else math.nan,
        }
