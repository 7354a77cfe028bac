"""The recorder node over DDS: a lockstep run recorded without loss, read by rosbags."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from tests._support.nodes import Probe, follow_recorder_counts, params_file
from traction_contract.cdr import step_from_cdr
from traction_monitor.bag import inspect_bag, read_messages

pytestmark = pytest.mark.ros

CONTROL_TOPICS = [
    "/clock",
    "/drive/feedback",
    "/drive/torque_command",
    "/vehicle/speed",
    "/plant/state",
]


def _record_run(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path, duration_s: float
) -> tuple[Path, dict[str, Any], Probe]:
    from traction_bringup.processes import NodeProcess, spin_until

    bag = tmp_path / "run.mcap"
    # the plant starts once the recorder and the probe match every topic it records (plant/state alone is not enough)
    params = params_file(tmp_path, **{"duration_s": duration_s, "lockstep.min_subscribers": [2, 2, 2, 2]})
    probe = Probe(ros_node, lambda m: (m.step, 3000.0 + 1000.0 * math.sin(m.step / 5.0)))
    rec = NodeProcess(
        "traction_monitor.recorder_node",
        ["--ros-args", "-p", f"output:={bag}", "-p", f"topics:={[*CONTROL_TOPICS, '/drive/info']}"],
        env=ros_env,
        name="recorder",
    )
    plant = NodeProcess(
        "traction_plant.node",
        ["--ros-args", "--params-file", str(params)],
        env=ros_env,
        name="plant",
    )
    with rec:
        # the recorder also records the probe's answers: matched before the first step
        spin_until(ros_node, lambda: probe.pub.get_subscription_count() >= 1, 60, "the recorder's commands", [rec])
        with plant:
            spin_until(ros_node, lambda: plant.returncode is not None, 30 + 3 * duration_s, "the run", [rec])
            assert plant.returncode == 0, plant.output()
        spin_until(ros_node, lambda: True, 0.5, "late messages")
        assert rec.stop() == 0, rec.output()
        out = rec.output()
    summary = json.loads([line for line in out.splitlines() if line.startswith("{")][-1])
    return bag, summary, probe


def test_lockstep_run_recorded_without_loss(ros_node: Any, ros_env: dict[str, str], tmp_path: Path) -> None:
    from rclpy.serialization import deserialize_message
    from rosbags.highlevel import AnyReader

    bag, summary, probe = _record_run(ros_node, ros_env, tmp_path, duration_s=2.0)
    n = 2001  # steps 0..2000 of every topic (the probe also answers the final feedback)
    assert summary["counts"] == {
        "/clock": n,
        "/drive/feedback": n,
        "/drive/info": 1,
        "/drive/torque_command": n,
        "/plant/state": n,
        "/vehicle/speed": n,
    }
    info = inspect_bag(bag)
    for topic in ("/drive/feedback", "/plant/state", "/vehicle/speed"):
        assert info["topics"][topic]["step_gaps"] == [] and info["topics"][topic]["duplicate_steps"] == 0
    assert info["duration_s"] == pytest.approx(2.0)  # log time is simulation time
    # the recorded bytes decode to what was published (CDR padding bytes may differ)
    from traction_msgs.msg import DriveTrainState

    by_step = {m.step: m for m in probe.states}
    recorded = {
        step_from_cdr(m.data): deserialize_message(m.data, DriveTrainState)
        for m in read_messages(bag)
        if m.topic == "/plant/state"
    }
    assert recorded == by_step
    # and an independent reader decodes every message
    count = 0
    with AnyReader([bag]) as reader:
        for conn, _t, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            count += 1
    assert count == info["message_count"]


def test_a_latched_topic_seen_first_through_its_subscriber_is_recorded_and_the_namespace_is_kept(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """``drive/info`` discovered through the controller's subscription before the
    plant's latched publisher exists still reaches the bag (0 of 3 hand-started graphs before), recorded as
    transient local; ``traction record --namespace /axle1`` leaves ``/axle2`` out."""
    from std_msgs.msg import String
    from traction_msgs.msg import DriveTrainInfo

    from traction_bringup.processes import NodeProcess, spin_until
    from traction_contract import CONTROL_QOS, LATCHED_QOS

    counts = follow_recorder_counts(ros_node, "/axle1")
    ros_node.create_subscription(DriveTrainInfo, "/axle1/drive/info", lambda _m: None, LATCHED_QOS)
    bag = tmp_path / "ns.mcap"
    rec = NodeProcess("traction_bringup.cli", ["record", "--out", str(bag), "--namespace", "/axle1"], env=ros_env)
    with rec:
        spin_until(
            ros_node,
            lambda: ros_node.count_publishers("/axle1/recorder/status") > 0,
            30,
            "the recorder",
            [rec],
        )
        spin_until(ros_node, lambda: True, 1.0, "the recorder's discovery of drive/info (subscriber only)")
        info_pub = ros_node.create_publisher(DriveTrainInfo, "/axle1/drive/info", LATCHED_QOS)
        info_pub.publish(DriveTrainInfo(drivetrain="branched", gear_ratio=4.0, wheel_radius_m=0.575))
        mine = ros_node.create_publisher(String, "/axle1/chatter", CONTROL_QOS)
        theirs = ros_node.create_publisher(String, "/axle2/chatter", CONTROL_QOS)
        spin_until(ros_node, lambda: mine.get_subscription_count() >= 1, 30, "the recorder on /axle1/chatter", [rec])
        mine.publish(String(data="axle1"))
        theirs.publish(String(data="axle2"))
        done = lambda: counts.get("/axle1/drive/info", 0) >= 1 and counts.get("/axle1/chatter", 0) >= 1  # noqa: E731
        spin_until(ros_node, done, 30, "drive/info and chatter written", [rec])
        assert theirs.get_subscription_count() == 0  # the recorder never subscribed /axle2
        assert rec.stop() == 130, rec.output()  # traction record: SIGINT -> 130, the bag finished
    info = inspect_bag(bag)
    assert "/axle2/chatter" not in info["topics"] and info["topics"]["/axle1/drive/info"]["count"] == 1
    from mcap.reader import make_reader

    with bag.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    channels = {c.topic: c for c in summary.channels.values()}
    assert "durability: 1" in channels["/axle1/drive/info"].metadata["offered_qos_profiles"]  # transient local


def test_a_recording_of_a_replayed_lockstep_bag_keeps_its_time_base(ros_env: dict[str, str], tmp_path: Path) -> None:
    """``traction record`` of ``replay --fast --end-s 3`` of a lockstep bag said "1797896370.710 s": the
    recorder's own status went in at the wall clock. Now the bag lasts the 3 s replayed, on the bag's time."""
    import signal
    import subprocess
    import sys
    import time

    from tests._support.runs import shared_run

    source, _ = shared_run("fig3_5_slip_levels", "--single-process")
    exe = str(Path(sys.executable).parent / "traction")
    out = tmp_path / "rec.mcap"
    rec = subprocess.Popen(
        [exe, "record", "--out", str(out)], env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    try:
        deadline = time.monotonic() + 60
        while not out.exists():  # configured: the bag is open
            assert rec.poll() is None and time.monotonic() < deadline
            time.sleep(0.1)
        res = subprocess.run(
            [exe, "replay", str(source), "--fast", "--end-s", "3"],
            env=ros_env,
            capture_output=True,
            text=True,
            timeout=300,
            check=False,
        )
        assert res.returncode == 0, res.stderr[-2000:]
        time.sleep(1.5)  # the recorder's own status keeps coming after the replay
    finally:
        rec.send_signal(signal.SIGINT)
        rec.communicate(timeout=60)
    assert rec.returncode == 130
    info = inspect_bag(out)
    assert "/recorder/status" in info["topics"] and "/plant/state" in info["topics"]
    assert info["start_ns"] >= 0 and info["end_ns"] <= 3_000_000_000
    assert 2.9 <= info["duration_s"] <= 3.0, info["duration_s"]


@pytest.mark.parametrize("time_source", ["header", "receive"])
def test_a_wall_clock_drive_gives_a_bag_within_the_runs_wall_time(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path, time_source: str
) -> None:
    """An external drive stamps its feedback with its wall clock; the estimator's start-up reduced_model has a
    zero stamp (no step yet). The bag said "1797894494.192 s (0.000 .. 1797894494.192 s log time)". Recorded
    with ``--time-source header`` (the default) or ``receive``, its range lies within the run's wall time."""
    import time

    from traction_msgs.msg import DriveFeedback, ReducedModel

    from traction_bringup.processes import NodeProcess, spin_until
    from traction_contract import CONTROL_QOS, LATCHED_QOS

    counts = follow_recorder_counts(ros_node)
    bag = tmp_path / "wall.mcap"
    begin_ns = time.time_ns()
    rec = NodeProcess("traction_bringup.cli", ["record", "--out", str(bag), "--time-source", time_source], env=ros_env)
    with rec:
        spin_until(ros_node, lambda: ros_node.count_publishers("/recorder/status") > 0, 30, "the recorder", [rec])
        model = ros_node.create_publisher(ReducedModel, "/estimator/reduced_model", LATCHED_QOS)
        model.publish(ReducedModel())  # header stamp 0
        feedback = ros_node.create_publisher(DriveFeedback, "/drive/feedback", CONTROL_QOS)
        spin_until(ros_node, lambda: counts.get("/estimator/reduced_model", 0) >= 1, 30, "the model counted", [rec])
        spin_until(ros_node, lambda: feedback.get_subscription_count() >= 1, 30, "the recorder on feedback", [rec])
        for k in range(50):
            msg = DriveFeedback(step=k)
            now = time.time_ns()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 10**9)
            feedback.publish(msg)
        spin_until(ros_node, lambda: counts.get("/drive/feedback", 0) >= 50, 30, "every feedback written", [rec])
        assert rec.stop() == 130, rec.output()
    end_ns = time.time_ns()
    info = inspect_bag(bag)
    assert info["topics"]["/estimator/reduced_model"]["count"] == 1 and info["topics"]["/drive/feedback"]["count"] == 50
    times = [m.log_time_ns for m in read_messages(bag)]
    assert begin_ns <= min(times) and max(times) <= end_ns, (begin_ns, min(times), max(times), end_ns)
    assert info["duration_s"] < (end_ns - begin_ns) * 1e-9
