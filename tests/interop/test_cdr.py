"""The control-rate messages read from their CDR bytes (``traction_contract.cdr.FlatDecoder``)
against two independent serialisers: rclpy's (the middleware's own typesupport, little endian) and rosbags'
(its CDR serialiser from the ``.msg`` files, both byte orders); and the node path: a managed node's
``follow(..., decode=Decode.CDR)`` over DDS, and a malformed sample that faults the node naming the topic."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytestmark = pytest.mark.ros

#: the flat control-rate types a node reads at 1 kHz
FLAT = ("DriveFeedback", "VehicleSpeed", "TorqueCommand", "VirtualSensors")


def _random_message(cls: Any, rng: np.random.Generator, frame: str) -> Any:
    """A ``cls`` with every scalar field random over its whole range."""
    msg = cls()
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(rng.integers(-(2**31), 2**31)), int(rng.integers(0, 10**9))
    msg.header.frame_id = frame
    for name, kind in cls.get_fields_and_field_types().items():
        if name == "header":
            continue
        if kind == "double":
            value: Any = float(rng.normal() * 10.0 ** rng.integers(-300, 300))
        elif kind == "boolean":
            value = bool(rng.integers(0, 2))
        else:
            bits = {"uint8": 8, "uint32": 32, "uint64": 64}[kind]
            value = int(rng.integers(0, 2**bits - 1, dtype=np.uint64, endpoint=True))
        setattr(msg, name, value)
    return msg


def _rosbags_store(repo_root: Path) -> Any:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    for name in FLAT:
        text = (repo_root / "msgs" / "msg" / f"{name}.msg").read_text()
        store.register(get_types_from_msg(text, f"traction_msgs/msg/{name}"))
    return store


def _as_rosbags(store: Any, msg: Any, name: str) -> Any:
    fields = {k: getattr(msg, k) for k in msg.get_fields_and_field_types() if k != "header"}
    stamp = store.types["builtin_interfaces/msg/Time"](sec=msg.header.stamp.sec, nanosec=msg.header.stamp.nanosec)
    header = store.types["std_msgs/msg/Header"](stamp=stamp, frame_id=msg.header.frame_id)
    return store.types[f"traction_msgs/msg/{name}"](header=header, **fields)


@pytest.mark.parametrize("name", FLAT)
def test_a_flat_message_reads_back_from_both_serialisers_in_both_byte_orders(name: str, repo_root: Path) -> None:
    """Every frame_id length 0-9 (each alignment of the scalars after the header, and a multi-byte UTF-8 one),
    random values over each field's whole range: the decoded message equals the one serialised, field by
    field, from rclpy's CDR and from rosbags' little- and big-endian CDR."""
    import traction_msgs.msg as msgs
    from rclpy.serialization import serialize_message

    from traction_contract.cdr import FlatDecoder

    cls = getattr(msgs, name)
    decode = FlatDecoder(cls, f"/axle1/{name}")
    store = _rosbags_store(repo_root)
    rng = np.random.default_rng(18)
    frames = ["f" * n for n in range(10)] + ["achse-ü"]
    for frame in frames:
        for _ in range(5):
            msg = _random_message(cls, rng, frame)
            other = _as_rosbags(store, msg, name)
            for data in (
                bytes(serialize_message(msg)),
                bytes(store.serialize_cdr(other, f"traction_msgs/msg/{name}", little_endian=True)),
                bytes(store.serialize_cdr(other, f"traction_msgs/msg/{name}", little_endian=False)),
            ):
                assert decode(data) == msg, (frame, data[:4])


def test_each_sample_gets_its_own_header_and_a_scalar_reader_none() -> None:
    """The decoder reuses its message but not the header: a header kept from one sample (the controller
    answers a feedback with it) still holds that sample's stamp after the next. ``header=False`` leaves the
    message's header as it was."""
    from rclpy.serialization import serialize_message
    from traction_msgs.msg import DriveFeedback

    from traction_contract.cdr import FlatDecoder

    decode = FlatDecoder(DriveFeedback)
    a, b = DriveFeedback(step=1), DriveFeedback(step=2)
    a.header.stamp.sec, b.header.stamp.sec = 10, 20
    first = decode(serialize_message(a))
    kept = first.header
    second = decode(serialize_message(b))
    assert second is first and second.step == 2 and second.header.stamp.sec == 20
    assert kept.stamp.sec == 10 and kept is not second.header
    scalars = FlatDecoder(DriveFeedback, header=False)
    got = scalars(serialize_message(b))
    assert got.step == 2 and got.header.stamp.sec == 0


def test_malformed_bytes_and_types_that_are_not_flat_are_refused_by_name() -> None:
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from traction_msgs.msg import DriveFeedback, DriveTrainState

    from traction_contract.cdr import FlatDecoder, scalar_layout
    from traction_contract.errors import MessageError

    decode = FlatDecoder(DriveFeedback, "/axle1/drive/feedback")
    data = bytes(serialize_message(DriveFeedback(step=3)))
    for cut in (0, 3, 12, 20, len(data) - 1):
        with pytest.raises(MessageError, match=rf"/axle1/drive/feedback: {cut} bytes of CDR do not hold"):
            decode(data[:cut])
    labelled = DriveFeedback(step=3)
    labelled.header.frame_id = "abc"
    unterminated = bytearray(serialize_message(labelled))
    unterminated[19] = ord("x")  # the frame_id's NUL
    with pytest.raises(MessageError, match="NUL"):
        decode(bytes(unterminated))
    xcdr2 = bytearray(data)
    xcdr2[1] = 0x07  # CDR2_LE (XCDR2): its 8-byte fields are aligned 4, read as XCDR1 they would be garbage
    with pytest.raises(MessageError, match=r"44 bytes .*encapsulation 0x0007 is not plain CDR"):
        decode(bytes(xcdr2))
    with pytest.raises(TypeError, match=r"DriveTrainState\.inertia_speeds_rad_s: 'sequence<double>'"):
        scalar_layout(DriveTrainState)
    with pytest.raises(TypeError, match="Clock: a flat message starts with 'header'"):
        scalar_layout(Clock)


def test_a_managed_node_reads_decoded_feedback_over_dds_and_faults_on_a_malformed_sample(ros_node: Any) -> None:
    """A managed node following ``drive/feedback`` with ``Decode.CDR``: what an rclpy publisher in another
    node sends arrives field for field; a sample that does not hold a DriveFeedback (raw bytes published on
    the topic) faults the node - inactive, its cause naming the callback, the topic and the length."""
    from rclpy.executors import SingleThreadedExecutor
    from traction_msgs.msg import DriveFeedback

    from traction_contract import CONTROL_QOS, DRIVE_FEEDBACK
    from traction_runtime.follow import Decode
    from traction_runtime.lifecycle import ManagedNode

    got: list[tuple[int, float, float, int]] = []

    class Reader(ManagedNode[Any]):
        def configure_node(self) -> None:
            self.follow(DRIVE_FEEDBACK, self._on_feedback, 100, decode=Decode.CDR)

        def _on_feedback(self, m: DriveFeedback) -> None:
            got.append((m.step, m.motor_speed_rad_s, m.electromagnetic_torque_nm, m.header.stamp.nanosec))

    node = Reader("decoding_reader", context=ros_node.context, namespace="/axle1")
    executor = SingleThreadedExecutor(context=ros_node.context)
    for n in (node, ros_node):
        executor.add_node(n)

    def spin_until(done: Any, what: str) -> None:
        deadline = time.monotonic() + 30.0
        while not done():
            assert time.monotonic() < deadline, f"no {what} in 30 s"
            executor.spin_once(timeout_sec=0.01)

    try:
        with pytest.raises(TypeError, match=r"drive/feedback: raw=True \(the bytes\) and decode=CDR"):
            node.follow(DRIVE_FEEDBACK, got.append, 10, raw=True, decode=Decode.CDR)
        node.trigger_configure()
        node.trigger_activate()
        pub = ros_node.create_publisher(DriveFeedback, "/axle1/drive/feedback", CONTROL_QOS)
        spin_until(lambda: pub.get_subscription_count() >= 1, "match of the reader")
        sent = [(k, 100.0 + k / 3, -2.5e3 * k, 7 * k) for k in range(20)]
        for k, speed, torque, ns in sent:
            msg = DriveFeedback(step=k, motor_speed_rad_s=speed, electromagnetic_torque_nm=torque)
            msg.header.stamp.nanosec = ns
            pub.publish(msg)
        spin_until(lambda: len(got) == len(sent), "twenty feedback samples")
        assert got == sent
        pub.publish(b"\x00\x01\x00\x00" + bytes(8))  # a CDR header and a stamp: no frame_id, no step
        spin_until(lambda: node.last_error, "fault")
        assert "MessageError in _on_feedback: /axle1/drive/feedback: 12 bytes of CDR" in node.last_error
        spin_until(lambda: node.lifecycle_label != "active", "leaving of active")
        assert node.lifecycle_label in ("inactive", "unconfigured") and not node.active
    finally:
        executor.shutdown()
        node.destroy_node()
