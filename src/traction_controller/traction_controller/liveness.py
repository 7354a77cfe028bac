"""The controller's watch on ``drive/feedback``: the timeout that latches FAULT when the drive falls silent.

A silence is judged by the controller's own periodic check (the node's status timer), and only while the
controller itself was running. When its process was not (starved on a loaded machine, or one of its own
callbacks ran long: a ``reset_fault`` builds a new core), the samples that arrived meanwhile wait in its queue
behind the check's timer events (several, piled up by then): a check would see the last sample it *processed*
and call a drive that kept publishing silent. So a check that comes more than half the timeout after the
previous one (the process stalled) holds the verdict for a quarter of the timeout: the checks piled up with it
do not judge, the queued samples are processed, and the first check after the hold judges. A late check that
finds the hold over judges at once, so a controller slow throughout still latches the FAULT (every other
check). The drive's own watchdog (10 ms) guards the torque meanwhile.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class FeedbackWatch:
    """The feedback timeout (module docstring).

    Parameters
    ----------
    timeout_s
        No sample for longer than this latches FAULT; 0 turns the watch off.
    """

    timeout_s: float
    #: monotonic time the last sample was processed (``None``: not armed, no sample since activation)
    last_s: float | None = None
    #: monotonic time of the previous check
    checked_s: float | None = None
    #: monotonic time a late check began a hold (``None``: none, or the check after it has judged)
    hold_from_s: float | None = None

    def arm(self) -> None:
        """Activated: armed again at the next sample."""
        self.last_s = None

    def seen(self, now_s: float) -> None:
        """A sample was processed at monotonic ``now_s``."""
        self.last_s = now_s

    def flowing(self, now_s: float) -> bool:
        """A sample within ``timeout_s`` of ``now_s`` (always, with the watch off, once one came)."""
        return self.last_s is not None and (self.timeout_s <= 0 or now_s - self.last_s <= self.timeout_s)

    def silence_s(self, now_s: float) -> float | None:
        """The check at monotonic ``now_s``: how long the drive has been silent if that is beyond ``timeout_s``
        and the check judges (module docstring), else ``None``."""
        previous, self.checked_s = self.checked_s, now_s
        if self.hold_from_s is not None:
            if now_s - self.hold_from_s < 0.25 * self.timeout_s:
                return None  # the checks piled up behind a stall, and those of the hold
            self.hold_from_s = None  # the hold is over: this check judges, late or not
        elif previous is not None and now_s - previous > 0.5 * self.timeout_s:
            self.hold_from_s = now_s  # late: this process stalled, its queued samples first
            return None
        if self.timeout_s <= 0 or self.last_s is None or now_s - self.last_s <= self.timeout_s:
            return None
        return now_s - self.last_s
