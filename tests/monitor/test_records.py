"""Typed reading of a bag: one decoder for the tools, matched by name *and* type."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from traction_msgs.msg import DriveFeedback, TorqueCommand

from traction_contract import DRIVE_FEEDBACK, TORQUE_COMMAND
from traction_contract.errors import BagError
from traction_monitor.bag import BagWriter, decoded
from traction_monitor.records import feedback_record


def _feedback(step: int, speed: float) -> bytes:
    fb = DriveFeedback(step=step, motor_speed_rad_s=speed)
    fb.header.stamp.sec, fb.header.stamp.nanosec = divmod(step * 1_000_000, 1_000_000_000)
    return serialize_message(fb)


def _bag(path: Path) -> Path:
    with BagWriter(path) as bag:
        bag.add_topic("/axle1/drive/feedback", "traction_msgs/msg/DriveFeedback")
        bag.add_topic("/rig/drive/feedback", "traction_msgs/msg/TorqueCommand")  # same name, foreign type
        bag.add_topic("/bench/fb", "traction_msgs/msg/DriveFeedback")
        for step in (0, 2, 1, 3):  # out of order on the wire
            bag.write("/axle1/drive/feedback", _feedback(step, 40.0 + step), step * 10**6)
            bag.write("/rig/drive/feedback", serialize_message(TorqueCommand(step=step)), step * 10**6)
            bag.write("/bench/fb", _feedback(step, 7.0), step * 10**6)
    return path


def test_decoded_matches_the_contract_topic_by_name_and_type(tmp_path: Path) -> None:
    bag = _bag(tmp_path / "b.mcap")
    got = [(t, m.topic, type(msg)) for t, m, msg in decoded(bag, DRIVE_FEEDBACK, TORQUE_COMMAND)]
    assert {x[1] for x in got} == {"/axle1/drive/feedback"}  # the TorqueCommand on a feedback name is skipped
    assert all(t is DRIVE_FEEDBACK and cls is DriveFeedback for t, _, cls in got) and len(got) == 4


def test_feedback_record_is_ordered_by_step_with_its_period(tmp_path: Path) -> None:
    bag = _bag(tmp_path / "b.mcap")
    rec = feedback_record(bag)
    assert rec.topic == "/axle1/drive/feedback" and rec.steps.tolist() == [0, 1, 2, 3]
    np.testing.assert_array_equal(rec.motor_speed_rad_s, [40.0, 41.0, 42.0, 43.0])
    assert rec.dt_s == pytest.approx(1e-3) and rec.span_s == pytest.approx(3e-3)
    assert feedback_record(bag, "/bench/fb").motor_speed_rad_s.tolist() == [7.0] * 4  # any name, if given
    with pytest.raises(BagError, match="no DriveFeedback on /nowhere"):
        feedback_record(bag, "/nowhere")
