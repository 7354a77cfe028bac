"""Typed records read from a bag for the offline tools (on :func:`traction_monitor.bag.decoded`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from traction_contract.errors import BagError
from traction_monitor.bag import decoded
from traction_runtime.timebase import stamp_seconds


@dataclass(frozen=True)
class FeedbackRecord:
    """The drive's feedback of one topic, ordered by step (what :func:`feedback_record` returns)."""

    topic: str
    steps: NDArray[np.int64]
    motor_speed_rad_s: NDArray[np.float64]
    stamps_s: NDArray[np.float64]

    @property
    def dt_s(self) -> float:
        """The control period: the median stamp difference."""
        return float(np.median(np.diff(self.stamps_s)))

    @property
    def span_s(self) -> float:
        """From the first stamp to the last, s."""
        return float(self.stamps_s[-1] - self.stamps_s[0])


def feedback_record(path: str | Path, topic: str = "", recover: bool = False) -> FeedbackRecord:
    """``drive/feedback`` of a bag (``topic``, or the first one of any namespace), ordered by step.

    Raises
    ------
    BagError
        Fewer than two feedback messages on the topic, or stamps that do not increase (no control period).
    """
    from traction_contract import DRIVE_FEEDBACK, Topic

    wanted = Topic(topic, DRIVE_FEEDBACK.type_name) if topic else DRIVE_FEEDBACK
    steps: list[int] = []
    speed: list[float] = []
    stamps: list[float] = []
    for _, m, fb in decoded(path, wanted, recover=recover):
        topic = topic or m.topic
        if m.topic != topic:
            continue
        steps.append(int(fb.step))
        speed.append(float(fb.motor_speed_rad_s))
        stamps.append(stamp_seconds(fb.header.stamp.sec, fb.header.stamp.nanosec))
    if len(steps) < 2:
        raise BagError(f"{path}: no DriveFeedback on {topic or 'a topic ending in drive/feedback'}")
    order = np.argsort(steps, kind="stable")
    rec = FeedbackRecord(topic, np.asarray(steps)[order], np.asarray(speed)[order], np.asarray(stamps)[order])
    if not rec.dt_s > 0:
        raise BagError(f"{path}: feedback stamps do not increase; cannot infer the control period")
    return rec
