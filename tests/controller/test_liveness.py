"""The feedback timeout judged only while the controller ran (traction_controller.liveness), on event sequences
written out by hand: the node's checks every 0.1 s, samples every 1 ms."""

from __future__ import annotations

import pytest

from traction_controller.liveness import FeedbackWatch


def _checks(watch: FeedbackWatch, times_s: list[float]) -> list[float | None]:
    return [watch.silence_s(t) for t in times_s]


def test_a_drive_that_falls_silent_is_judged_at_the_first_check_beyond_the_timeout() -> None:
    w = FeedbackWatch(0.5)
    assert w.silence_s(0.05) is None  # not armed before the first sample
    for k in range(1000):
        w.seen(k * 1e-3)
    got = _checks(w, [1.0 + 0.1 * i for i in range(1, 8)])  # the last sample at 0.999
    assert got[:4] == [None] * 4  # 1.1 .. 1.4: within 0.5 s
    assert got[4] == pytest.approx(0.501)  # 1.5: silent for 0.501 s
    assert not w.flowing(1.5) and w.flowing(1.49)


def test_a_stall_of_the_controller_itself_is_no_silence_of_the_drive() -> None:
    """The process slept from 1.0 to 1.7 s while the drive kept publishing: at 1.7 the timer events piled up
    behind the stall run before the 700 samples queued behind them; none judges, the samples come, the checks
    after the hold find them."""
    w = FeedbackWatch(0.5)
    for k in range(1000):
        w.seen(k * 1e-3)
    assert w.silence_s(1.0) is None
    assert _checks(w, [1.7, 1.700001, 1.700002]) == [None] * 3  # late, then piled up: held
    for k in range(1000, 1700):  # the queue, processed now
        w.seen(1.7 + (k - 1000) * 1e-6)
    assert _checks(w, [1.8, 1.9]) == [None, None] and w.flowing(1.9)
    # the same stall, but the drive had really gone at 1.0: the first check after the hold judges
    w2 = FeedbackWatch(0.5)
    w2.seen(0.999)
    assert _checks(w2, [1.0, 1.7, 1.700001, 1.8, 1.9]) == [None, None, None, None, pytest.approx(0.901)]


def test_a_controller_slow_throughout_still_latches_every_other_check() -> None:
    w = FeedbackWatch(0.5)
    w.seen(0.0)
    assert w.silence_s(0.1) is None
    assert w.silence_s(0.9) is None  # late and silent: a hold
    assert w.silence_s(1.7) == pytest.approx(1.7)  # late again, the hold over: judged
    w.seen(2.0)
    assert _checks(w, [1.8, 1.9, 2.0, 2.1]) == [None] * 4  # on time
    assert w.silence_s(3.0) is None  # a new stall: a new hold
    assert w.silence_s(3.05) is None  # within it (0.125 s)
    assert w.silence_s(3.2) == pytest.approx(1.2)  # on time after it: judged


def test_the_watch_is_off_at_zero_and_disarmed_by_activation() -> None:
    off = FeedbackWatch(0.0)
    off.seen(0.0)
    assert off.silence_s(1e6) is None and off.flowing(1e6)
    w = FeedbackWatch(0.5)
    w.seen(0.0)
    w.arm()
    assert w.silence_s(10.0) is None and not w.flowing(10.0)
