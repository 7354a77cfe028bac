"""The drive's command policy without ROS: lockstep step matching and the real-time watchdog ramp.

The plant node (:mod:`traction_plant.node`) only converts messages; what a
command *means* is decided here, deterministically and testable without DDS.

Lockstep (DESIGN.md section 3.4): at step ``k`` the drive applies exactly the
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

from traction_plant.authority import conflicting_command
from traction_plant.validation import require_fields_positive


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
    """One period of the torque ramp to zero: ``|T|`` falls by ``ramp_nm_per_s * dt_s``, never past zero."""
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
    """

    timeout_s: float
    ramp_nm_per_s: float
    dt_s: float
    latest_nm: float | None = None
    latest_time_s: float = -math.inf
    applied_nm: float = 0.0
    tripped: bool = False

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
        if late or fault or self.latest_nm is None:
            self.applied_nm = ramp_toward_zero(self.applied_nm, self.ramp_nm_per_s, self.dt_s)
        else:
            self.applied_nm = self.latest_nm
        return self.applied_nm, just_tripped
