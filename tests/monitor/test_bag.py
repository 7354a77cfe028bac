"""The MCAP writer and reader: rosbag2 conventions, independent reading with rosbags, CRCs."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from tests._support.contract import assert_plain_equal
from tests._support.samples import all_type_names, make_sample, to_plain
from traction_contract.cdr import drive_train_state_from_cdr, stamp_ns_from_cdr, step_from_cdr
from traction_contract.errors import BagError, MessageError
from traction_monitor.bag import (
    SEPARATOR,
    BagWriter,
    inspect_bag,
    message_definition,
    read_messages,
)

pytestmark = pytest.mark.ros


def _write_samples(path: Path, repeats: int = 3) -> dict[str, list[Any]]:
    from rclpy.serialization import serialize_message

    written: dict[str, list[Any]] = {}
    with BagWriter(path, chunk_size=4096) as bag:
        for name in all_type_names():
            bag.add_topic(f"/test/{name}", f"traction_msgs/msg/{name}")
        for r in range(repeats):
            for i, name in enumerate(all_type_names()):
                msg = make_sample(name)
                if hasattr(msg, "step"):
                    msg.step = r
                bag.write(f"/test/{name}", serialize_message(msg), log_time_ns=10**9 * r + i)
                written.setdefault(name, []).append(msg)
    return written


def test_complete_definition_has_dependencies_in_rosbag2_form() -> None:
    text = message_definition("traction_msgs/msg/DriveFeedback")
    assert text.startswith("# Measured drive feedback")
    assert f"\n{SEPARATOR}\nMSG: std_msgs/msg/Header\n" in text
    assert f"\n{SEPARATOR}\nMSG: builtin_interfaces/msg/Time\n" in text
    assert text.count("MSG: ") == 2


def test_every_type_reads_back_equal_with_rosbags(tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader

    path = tmp_path / "samples.mcap"
    written = _write_samples(path)
    got: dict[str, list[Any]] = {}
    with AnyReader([path]) as reader:
        for conn, _t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            got.setdefault(conn.msgtype.split("/")[-1], []).append(msg)
    assert sorted(got) == sorted(written)
    for name, msgs in written.items():
        assert len(got[name]) == len(msgs)
        for a, b in zip(msgs, got[name], strict=True):
            assert_plain_equal(to_plain(a), to_plain(b), name)


def test_mcap_reader_validates_every_crc_and_the_ros2_profile(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    path = tmp_path / "samples.mcap"
    _write_samples(path, repeats=20)
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        header = reader.get_header()
        summary = reader.get_summary()
        n = sum(1 for _ in reader.iter_messages())
    assert header.profile == "ros2"
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == n == 20 * len(all_type_names())
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    assert all("offered_qos_profiles" in c.metadata for c in summary.channels.values())
    assert all(ci.compression == "zstd" for ci in summary.chunk_indexes)
    with open(path, "rb") as f:
        assert "rosbag2" in {m.name for m in make_reader(f).iter_metadata()}


def test_raw_header_parsers_match_deserialisation() -> None:
    from rclpy.serialization import serialize_message

    for name in ("DriveFeedback", "DriveTrainState", "VirtualSensors", "TorqueCommand"):
        msg = make_sample(name)
        msg.step = 987654321
        msg.header.frame_id = "a" * (len(name) % 5)  # exercise the alignment
        data = serialize_message(msg)
        assert step_from_cdr(data) == 987654321
        assert stamp_ns_from_cdr(data) == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        # what the readers refuse: the layout of XCDR2 (0x0007) and parameter lists (0x0003) is another one
        for kind in (b"\x00\x07", b"\x00\x03"):
            other = kind + bytes(data)[2:]
            assert stamp_ns_from_cdr(other) is None  # the recorder logs it at its receive time
            with pytest.raises(MessageError, match=rf"/x: {len(data)} bytes .*encapsulation 0x{kind.hex()}"):
                step_from_cdr(other, "/x")
        assert stamp_ns_from_cdr(bytes(data)[:11]) is None


@pytest.mark.parametrize("big_endian", [False, True])
def test_the_monitors_state_reader_matches_rclpy_over_layouts(big_endian: bool) -> None:
    """``drive_train_state_from_cdr`` against rclpy's own serialisation: every frame_id length 0-8 (each
    alignment of the step), arrays of 0, 1, 7 and 10 elements (the alignment of the doubles after them),
    random values; big-endian CDR by swapping the body's fields (the encapsulation's byte order flag)."""
    import numpy as np
    from rclpy.serialization import serialize_message
    from traction_msgs.msg import DriveTrainState

    rng = np.random.default_rng(7)
    for frame in range(9):
        for n, m in ((0, 0), (1, 0), (0, 1), (7, 1), (10, 9)):
            v = rng.normal(size=10) * 1e3
            msg = DriveTrainState(
                step=int(rng.integers(0, 2**63)),
                inertia_speeds_rad_s=rng.normal(size=n).tolist(),
                shaft_torques_nm=rng.normal(size=m).tolist(),
                electromagnetic_torque_nm=v[0],
                hollow_shaft_torque_nm=v[1],
                wheelset_shaft_torque_nm=v[2],
                direct_wheel_slip_m_s=v[3],
                indirect_wheel_slip_m_s=v[4],
                direct_adhesion_coefficient=v[5],
                indirect_adhesion_coefficient=v[6],
                direct_adhesion_gradient_s_m=v[7],
                indirect_adhesion_gradient_s_m=v[8],
                train_speed_m_s=v[9],
                adhesion_condition=3,
            )
            msg.header.stamp.sec, msg.header.stamp.nanosec = int(rng.integers(0, 2**31)), 999_999_999
            msg.header.frame_id = "f" * frame
            data = bytes(serialize_message(msg))
            if big_endian:
                data = _to_big_endian_state(data, frame, n, m)
            got = drive_train_state_from_cdr(data)
            assert got.step == msg.step and got.stamp_ns == msg.header.stamp.sec * 10**9 + 999_999_999
            assert (got.hollow_shaft_torque_nm, got.wheelset_shaft_torque_nm) == (v[1], v[2])
            assert (got.indirect_wheel_slip_m_s, got.indirect_adhesion_gradient_s_m) == (v[4], v[8])
    with pytest.raises(MessageError, match=r"plant/state: 30 bytes of CDR do not hold a DriveTrainState"):
        drive_train_state_from_cdr(data[:30])


def _to_big_endian_state(data: bytes, frame: int, n: int, m: int) -> bytes:
    """A little-endian DriveTrainState's CDR in big-endian order (the same offsets: alignment is per size)."""
    import struct

    out = bytearray(data)
    out[1] = 0  # CDR_BE

    def swap(fmt: str, pos: int) -> int:
        (value,) = struct.unpack_from("<" + fmt, data, pos)
        struct.pack_into(">" + fmt, out, pos, value)
        return pos + struct.calcsize(fmt)

    def align(pos: int, k: int) -> int:
        return 4 + ((pos - 4 + k - 1) // k) * k

    pos = swap("I", swap("I", swap("i", 4)))  # sec, nanosec, frame_id length
    pos = swap("Q", align(pos + frame + 1, 8))  # step
    for count in (n, m):
        pos = swap("I", pos)
        if count:
            pos = align(pos, 8)
            for _ in range(count):
                pos = swap("d", pos)
    pos = align(pos, 8)
    for _ in range(10):
        pos = swap("d", pos)
    return bytes(out)


def test_inspect_counts_and_finds_step_gaps(tmp_path: Path) -> None:
    from rclpy.serialization import serialize_message
    from traction_msgs.msg import DriveFeedback

    path = tmp_path / "gaps.mcap"
    with BagWriter(path) as bag:
        bag.add_topic("/drive/feedback", "traction_msgs/msg/DriveFeedback")
        for step in [0, 1, 2, 5, 6, 6, 7]:
            bag.write("/drive/feedback", serialize_message(DriveFeedback(step=step)), step * 10**6)
    info = inspect_bag(path)
    fb = info["topics"]["/drive/feedback"]
    assert fb["count"] == 7 and fb["step_gaps"] == [[2, 5]] and fb["duplicate_steps"] == 1
    assert info["duration_s"] == pytest.approx(0.007)


def test_inspect_names_a_control_message_it_cannot_read(tmp_path: Path) -> None:
    """A recorded control-rate message too short for its step (or not plain CDR) is a BagError naming the bag,
    the message's place in its topic, the topic and the reason - not a struct.error from deep inside."""
    from rclpy.serialization import serialize_message
    from traction_msgs.msg import DriveFeedback

    good = bytes(serialize_message(DriveFeedback(step=4)))
    for bad, reason in ((good[:20], r"20 bytes of CDR"), (b"\x00\x07" + good[2:], r"encapsulation 0x0007")):
        path = tmp_path / f"bad{len(bad)}.mcap"
        with BagWriter(path) as bag:
            bag.add_topic("/drive/feedback", "traction_msgs/msg/DriveFeedback")
            bag.write("/drive/feedback", good, 10**6)
            bag.write("/drive/feedback", bad, 2 * 10**6)
        with pytest.raises(BagError, match=rf"{path}: message 2 of /drive/feedback at 2000000 ns: .*{reason}"):
            inspect_bag(path)


def test_truncated_bag_is_a_clear_error_and_recoverable(tmp_path: Path) -> None:
    path = tmp_path / "samples.mcap"
    _write_samples(path, repeats=200)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(
        BagError, match=r"truncated or corrupt .* of \d+ \(a bag still being recorded .*; use recover=True"
    ):
        list(read_messages(cut))
    recovered = list(read_messages(cut, recover=True))
    assert 0 < len(recovered) < 200 * len(all_type_names())


def test_unwritable_path_and_existing_file_are_refused(tmp_path: Path) -> None:
    existing = tmp_path / "x.mcap"
    existing.write_bytes(b"keep me")
    with pytest.raises(BagError, match="already exists"):
        BagWriter(existing)
    assert existing.read_bytes() == b"keep me"
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        # root ignores permissions: then use a path below a regular file instead
        target = existing / "sub" / "bag.mcap" if os.geteuid() == 0 else ro / "bag.mcap"
        with pytest.raises(BagError, match="cannot write bag"):
            BagWriter(target)
    finally:
        ro.chmod(0o700)


def test_sigkill_loses_at_most_the_open_chunk(tmp_path: Path) -> None:
    """A writer killed mid-run leaves every flushed chunk readable."""
    path = tmp_path / "killed.mcap"
    script = f"""
import sys, time
sys.path.insert(0, {str(Path(__file__).resolve().parents[2])!r})
from rclpy.serialization import serialize_message
from traction_msgs.msg import DriveFeedback
from traction_monitor.bag import BagWriter
bag = BagWriter({str(path)!r}, chunk_size=8192)
bag.add_topic("/drive/feedback", "traction_msgs/msg/DriveFeedback")
for k in range(5000):
    bag.write("/drive/feedback", serialize_message(DriveFeedback(step=k)), k * 10**6)
print("written", flush=True)
time.sleep(60)
"""
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "written"
    proc.kill()
    proc.wait()
    steps = [step_from_cdr(m.data) for m in read_messages(path, recover=True)]
    assert steps == list(range(len(steps)))
    per_msg = 4 + 8 + 4 + 1 + 3 + 8 + 8 + 8  # CDR size of one DriveFeedback (uncompressed)
    assert len(steps) >= 5000 - 8192 // per_msg - 1


def test_full_disk_is_refused_at_start(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import shutil
    from collections import namedtuple

    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda _p: usage(10**9, 10**9 - 10 * 2**20, 10 * 2**20))
    target = tmp_path / "full.mcap"
    with pytest.raises(BagError, match=r"only 10 MiB free at .*; the recorder needs at least 64 MiB"):
        BagWriter(target)
    assert not target.exists()  # nothing half-written is left behind


def test_tiny_files_directories_and_recovery_say_what_they_found(tmp_path: Path) -> None:
    """A 10-byte file raised a raw OSError; a rosbag2 directory was 'does not exist';
    --recover on a 100-byte file said '0 messages' and exit 0."""
    import subprocess
    import sys

    from traction_monitor.bag import inspect_bag, resolve_bag

    path = tmp_path / "samples.mcap"
    _write_samples(path, repeats=20)
    data = path.read_bytes()
    tiny = tmp_path / "tiny.mcap"
    tiny.write_bytes(data[:10])
    with pytest.raises(BagError, match=r"bag .*tiny\.mcap is unfinished, truncated or corrupt"):
        list(read_messages(tiny))
    with pytest.raises(BagError, match=r"nothing recoverable \(damaged from byte \d+ of 10\)"):
        list(read_messages(tiny, recover=True))
    # what ros2 bag record writes: a directory with metadata.yaml and <name>_0.mcap
    bagdir = tmp_path / "rosbag2_run"
    bagdir.mkdir()
    (bagdir / "rosbag2_run_0.mcap").write_bytes(data)
    (bagdir / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n"
        "  relative_file_paths:\n  - rosbag2_run_0.mcap\n"
    )
    assert resolve_bag(bagdir) == bagdir / "rosbag2_run_0.mcap"
    assert inspect_bag(bagdir)["message_count"] == inspect_bag(path)["message_count"] > 0
    with pytest.raises(BagError, match="does not exist"):
        resolve_bag(tmp_path / "nope")
    # recovery says where the damage starts and how much is lost
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    info = inspect_bag(cut, recover=True)
    assert info["recovered"] and 0 < info["damage_at_byte"] <= len(data) // 2
    assert info["lost_bytes"] == len(data) // 2 - info["damage_at_byte"]
    # --json errors are JSON too
    exe = str(Path(sys.executable).parent / "traction")
    res = subprocess.run([exe, "inspect", str(tiny), "--json"], capture_output=True, text=True, check=False)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    out = json.loads(res.stdout.splitlines()[-1])
    assert out["status"] == "error" and "tiny.mcap" in out["error"] and out["command"] == "inspect"


def test_recovery_reports_the_bytes_and_the_time_span_it_lost(tmp_path: Path) -> None:
    """``head -c 60% bag > trunc; inspect --recover`` said "0 bytes after it lost" although the cut chunk was
    gone: the loss is counted from the end of the last complete record, and the cut chunk's header gives the
    log-time span of what went with it (checked against the intact file's chunk index)."""
    from mcap.reader import make_reader

    path = tmp_path / "samples.mcap"
    _write_samples(path, repeats=200)  # 4 KiB chunks
    data = path.read_bytes()
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    chunk = next(c for c in chunks if c.chunk_start_offset > len(data) * 0.6)  # cut in the middle of this one
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: chunk.chunk_start_offset + chunk.chunk_length // 2])
    info = inspect_bag(cut, recover=True)
    assert info["damage_at_byte"] == chunk.chunk_start_offset
    assert info["lost_bytes"] == cut.stat().st_size - chunk.chunk_start_offset > 0
    assert (info["lost_start_ns"], info["lost_end_ns"]) == (chunk.message_start_time, chunk.message_end_time)
    everything = [m.log_time_ns for m in read_messages(path)]
    kept = [m.log_time_ns for m in read_messages(cut, recover=True)]
    assert len(kept) == sum(1 for t in everything if t < chunk.message_start_time)  # exactly the cut chunk went
    res = subprocess.run(
        [str(Path(sys.executable).parent / "traction"), "inspect", str(cut), "--recover"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    assert f"{info['lost_bytes']} bytes after it lost, with the messages of " in res.stdout
