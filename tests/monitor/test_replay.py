"""Record a lockstep run with the monitor, replay the plant topics into a fresh monitor: exact."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from tests._support.nodes import PiAnswer, Probe, params_file

pytestmark = pytest.mark.ros


def _summary(out: str) -> dict[str, Any]:
    return json.loads([line for line in out.splitlines() if line.startswith("{")][-1])


def test_replay_into_a_fresh_monitor_reproduces_its_histograms(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path
) -> None:
    from traction_bringup.processes import NodeProcess, spin_until

    bag = tmp_path / "run.mcap"
    # the plant starts once the recorder (and the probe) match every topic it records: /clock, feedback,
    # speed; plant/state also has the monitor. Counting plant/state alone once lost 223 clocks in CI.
    params = params_file(
        tmp_path,
        **{
            "duration_s": 2.5,
            "lockstep.wait_for_state_subscribers": 3,
            "lockstep.min_subscribers": [2, 2, 2, 3],
        },
    )
    speeds: list[Any] = []
    probe = Probe(ros_node, PiAnswer(speeds))
    probe.speeds = speeds
    topics = "[/clock,/drive/feedback,/drive/torque_command,/vehicle/speed,/plant/state]"
    rec = NodeProcess(
        "traction_monitor.recorder_node",
        ["--ros-args", "-p", f"output:={bag}", "-p", f"topics:={topics}"],
        env=ros_env,
        name="recorder",
    )
    mon = NodeProcess(
        "traction_monitor.node",
        ["--ros-args", "-p", "publish_period_s:=0.25"],
        env=ros_env,
        name="monitor",
    )
    plant = NodeProcess(
        "traction_plant.node",
        ["--ros-args", "--params-file", str(params)],
        env=ros_env,
        name="plant",
    )
    from tests._support.nodes import follow_recorder_counts

    counts = follow_recorder_counts(ros_node)
    with rec, mon:
        # the recorder also records the probe's answers: matched before the first step
        spin_until(ros_node, lambda: probe.pub.get_subscription_count() >= 1, 60, "the recorder's commands", [rec])
        with plant:
            spin_until(ros_node, lambda: plant.returncode is not None, 120, "the run", [rec, mon])
            assert plant.returncode == 0, plant.output()
        # lossless: stop the recorder once its recorder/status says every step is written (a loaded machine
        # once left 262 /clock messages in its queue 1 s after the run)
        done = lambda: all(counts.get(t, 0) >= 2501 for t in ("/clock", "/plant/state"))  # noqa: E731
        spin_until(ros_node, done, 60, "the recorder writing every step", [rec])
        spin_until(ros_node, lambda: True, 0.5, "late messages")
        assert mon.stop() == 0 and rec.stop() == 0
        original = _summary(mon.output())
    assert original["samples"] == 2501 and original["events"] >= 1
    # replay only the plant's state into a fresh monitor, as fast as it takes it
    fresh = NodeProcess(
        "traction_monitor.node",
        ["--ros-args", "-p", "publish_period_s:=0.25"],
        env=ros_env,
        name="fresh",
    )
    with fresh:
        fresh.wait_for_topics(ros_node, publishers={"/monitor/load_spectrum": 1})
        res = subprocess.run(
            [
                str(Path(sys.executable).parent / "traction"),
                "replay",
                str(bag),
                "--fast",
                "--topics",
                "/plant/state",
                "/clock",
                "--wait-for-node",
                "monitor",
            ],
            env=ros_env,
            capture_output=True,
            text=True,
            timeout=300,
            check=False,
        )
        assert res.returncode == 0, res.stderr
        assert json.loads(res.stdout.splitlines()[-1])["replayed"] == {
            "/clock": 2501,
            "/plant/state": 2501,
        }
        spin_until(ros_node, lambda: True, 1.0, "late messages")
        assert fresh.stop() == 0, fresh.output()
        replayed = _summary(fresh.output())
    exact = (
        "samples",
        "step_gaps",
        "events",
        "event_list",
        "load_spectrum",
        "gradient_spectrum",
        "t67_cycles",
    )
    for key in exact:
        assert replayed[key] == original[key], key
    # the damage is a float sum over cycles; a different chunking changes only its rounding
    for key in ("t67_damage", "t45_damage"):
        assert replayed[key] == pytest.approx(original[key], rel=1e-12), key


def test_replay_of_a_truncated_bag_is_a_clear_error(tmp_path: Path, ros_env: dict[str, str]) -> None:
    from rclpy.serialization import serialize_message
    from traction_msgs.msg import DriveFeedback

    from traction_monitor.bag import BagWriter

    bag = tmp_path / "t.mcap"
    with BagWriter(bag, chunk_size=2048) as w:
        w.add_topic("/drive/feedback", "traction_msgs/msg/DriveFeedback")
        for k in range(3000):
            w.write("/drive/feedback", serialize_message(DriveFeedback(step=k)), k * 10**6)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(bag.read_bytes()[:40_000])
    exe = str(Path(sys.executable).parent / "traction")
    res = subprocess.run(
        [exe, "replay", str(cut), "--fast", "--wait-for-subscribers", "0"],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert res.returncode == 2
    assert "truncated or corrupt" in res.stderr and "byte" in res.stderr and "--recover" in res.stderr
    res = subprocess.run(
        [exe, "replay", str(cut), "--fast", "--recover", "--wait-for-subscribers", "0"],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    n = json.loads(res.stdout.splitlines()[-1])["replayed"]["/drive/feedback"]
    assert 0 < n < 3000


def test_a_fast_replay_delivers_every_message_of_a_latched_topic(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """At ``--fast-rate 1000000`` 44 of 48 ``controller/status`` arrived (depth 1)."""
    from rclpy.serialization import serialize_message
    from traction_msgs.msg import ControllerStatus

    from traction_bringup.processes import spin_until
    from traction_contract import LATCHED_QOS
    from traction_monitor.bag import BagWriter, qos_yaml

    bag = tmp_path / "status.mcap"
    writer = BagWriter(bag)
    writer.add_topic("/controller/status", "traction_msgs/msg/ControllerStatus", qos_yaml(True, True, 1))
    for k in range(48):
        msg = ControllerStatus(step=k)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 100_000_000, 1_000_000_000)
        writer.write("/controller/status", serialize_message(msg), k * 100_000_000)
    writer.close()
    got: list[int] = []
    reader_qos = type(LATCHED_QOS)(depth=1000, reliability=LATCHED_QOS.reliability, durability=LATCHED_QOS.durability)
    ros_node.create_subscription(ControllerStatus, "/controller/status", lambda m: got.append(m.step), reader_qos)
    cmd = [str(Path(sys.executable).parent / "traction"), "replay", str(bag), "--fast", "--fast-rate", "1000000"]
    proc = subprocess.Popen(cmd, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    spin_until(ros_node, lambda: proc.poll() is not None, 120, "the replay")
    out, err = proc.communicate()
    spin_until(ros_node, lambda: len(got) >= 48, 10, "every status")
    assert proc.returncode == 0, err
    assert json.loads(out.splitlines()[-1])["replayed"] == {"/controller/status": 48}
    assert got == list(range(48))


def test_replay_re_roots_the_axle_topics_and_refuses_topics_not_in_the_bag(tmp_path: Path) -> None:
    """``--namespace`` had no effect; a remap of a topic not in the bag was accepted."""
    from traction_contract.errors import ParameterError
    from traction_monitor.replay import ReplayOptions, replay, target_topic

    opts = ReplayOptions(namespace="/axle2", remap={"/axle1/drive/info": "/info"})
    assert target_topic("/axle1/plant/state", opts) == "/axle2/plant/state"
    assert target_topic("/plant/state", opts) == "/axle2/plant/state"
    assert target_topic("/clock", opts) == "/clock" and target_topic("/diagnostics", opts) == "/diagnostics"
    assert target_topic("/axle1/drive/info", opts) == "/info" and target_topic("/chatter", opts) == "/chatter"
    assert target_topic("/axle1/plant/state", ReplayOptions()) == "/axle1/plant/state"
    from rclpy.serialization import serialize_message
    from traction_msgs.msg import DriveFeedback

    from traction_monitor.bag import BagWriter

    bag = tmp_path / "b.mcap"
    w = BagWriter(bag)
    w.add_topic("/drive/feedback", "traction_msgs/msg/DriveFeedback")
    w.write("/drive/feedback", serialize_message(DriveFeedback(step=0)), 0)
    w.close()
    with pytest.raises(ParameterError, match=r"/drive/feedbak: not a topic of bag .* recorded topics: /drive/feedback"):
        replay(None, bag, ReplayOptions(remap={"/drive/feedbak": "/x"}))


def _window_bag(path: Path) -> Path:
    """3 s: ``/drive/info`` once at 0 (latched), ``/clock`` and ``/drive/feedback`` (steps 0..299) every 10 ms."""
    from builtin_interfaces.msg import Time
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from traction_msgs.msg import DriveFeedback, DriveTrainInfo

    from traction_monitor.bag import BagWriter, qos_yaml

    with BagWriter(path) as w:
        w.add_topic("/drive/info", "traction_msgs/msg/DriveTrainInfo", qos_yaml(True, True, 1))
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        w.add_topic("/drive/feedback", "traction_msgs/msg/DriveFeedback")
        w.write("/drive/info", serialize_message(DriveTrainInfo(gear_ratio=4.2)), 0)
        for k in range(300):
            t = k * 10_000_000
            sec, nsec = divmod(t, 1_000_000_000)
            w.write("/clock", serialize_message(Clock(clock=Time(sec=sec, nanosec=nsec))), t)
            fb = DriveFeedback(step=k)
            fb.header.stamp.sec, fb.header.stamp.nanosec = sec, nsec
            w.write("/drive/feedback", serialize_message(fb), t)
    return path


def _replay_into(
    ros_node: Any, ros_env: dict[str, str], args: list[str], want_steps: int
) -> tuple[Any, dict[str, list[Any]]]:
    from rosgraph_msgs.msg import Clock
    from traction_msgs.msg import DriveFeedback, DriveTrainInfo

    from traction_bringup.processes import spin_until
    from traction_contract import LATCHED_QOS

    got: dict[str, list[Any]] = {"fb": [], "info": [], "clock": []}
    deep = type(LATCHED_QOS)(depth=1000, reliability=LATCHED_QOS.reliability, durability=LATCHED_QOS.durability)
    ros_node.create_subscription(DriveFeedback, "/axle9/fb", lambda m: got["fb"].append(m.step), deep)
    ros_node.create_subscription(DriveTrainInfo, "/drive/info", lambda m: got["info"].append(m.gear_ratio), deep)
    ros_node.create_subscription(Clock, "/clock", got["clock"].append, deep)
    cmd = [str(Path(sys.executable).parent / "traction"), "replay", *args]
    proc = subprocess.Popen(cmd, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    spin_until(ros_node, lambda: proc.poll() is not None, 120, "the replay")
    spin_until(ros_node, lambda: len(got["fb"]) >= want_steps, 10, "every feedback")
    return proc, got


def test_a_replay_window_publishes_the_latched_state_first_and_can_leave_out_the_clock(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """``--start-s`` / ``--end-s`` / ``--no-clock``, and a remap prints no rcl warning."""
    bag = _window_bag(tmp_path / "w.mcap")
    args = [str(bag), "--fast", "--start-s", "1", "--end-s", "2", "--no-clock", "--remap", "/drive/feedback:=/axle9/fb"]
    proc, got = _replay_into(ros_node, ros_env, args, 101)
    out, err = proc.communicate()
    assert proc.returncode == 0, err
    assert "deprecated" not in err  # rcl read FROM:=TO as a remap rule outside --ros-args
    assert got["fb"] == list(range(100, 201))  # log times 1.00 .. 2.00 s, both ends included
    assert got["info"] == [4.2]  # recorded at 0 s, before the window: published first, as a fresh node finds it
    assert got["clock"] == []
    assert json.loads(out.splitlines()[-1])["replayed"] == {"/drive/feedback": 101, "/drive/info": 1}


def test_a_looped_replay_repeats_its_window_with_the_recorded_clock(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """``--loop N`` replays the window N times; each pass republishes ``/clock``."""
    bag = _window_bag(tmp_path / "w.mcap")
    args = [str(bag), "--fast", "--start-s", "2.5", "--loop", "2", "--remap", "/drive/feedback:=/axle9/fb"]
    proc, got = _replay_into(ros_node, ros_env, args, 100)
    out, err = proc.communicate()
    assert proc.returncode == 0, err
    assert got["fb"] == list(range(250, 300)) * 2
    assert got["info"] == [4.2, 4.2]
    clocks = [c.clock.sec + 1e-9 * c.clock.nanosec for c in got["clock"]]
    assert len(clocks) == 100 and clocks[0] == pytest.approx(2.5) and clocks[50] == pytest.approx(2.5)
    assert json.loads(out.splitlines()[-1])["replayed"] == {"/clock": 100, "/drive/feedback": 100, "/drive/info": 2}


def test_replay_streams_the_bag_and_validates_its_window(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The whole bag was loaded into memory; a window outside the bag names its range."""
    import traction_monitor.replay as rp
    from traction_contract.errors import ParameterError
    from traction_monitor.bag import index_bag, read_messages

    bag = _window_bag(tmp_path / "w.mcap")
    pulled = [0]

    def counting(*a: Any, **k: Any) -> Any:
        for m in read_messages(*a, **k):
            pulled[0] += 1
            yield m

    monkeypatch.setattr(rp, "read_messages", counting)
    index = index_bag(bag)  # from the summary: no message read
    assert index.topics == {
        "/drive/info": "traction_msgs/msg/DriveTrainInfo",
        "/clock": "rosgraph_msgs/msg/Clock",
        "/drive/feedback": "traction_msgs/msg/DriveFeedback",
    }
    assert (index.start_ns, index.end_ns, index.message_count) == (0, 2_990_000_000, 601)
    window = rp._window(bag, rp.ReplayOptions(), set(index.topics), 0, index.end_ns)
    first = [next(window) for _ in range(5)]
    assert [m.topic for m in first][:1] == ["/drive/info"] and pulled[0] == 5  # read as published, not ahead
    with pytest.raises(ParameterError, match=r"--start-s 3 is past the end of bag .*w.mcap: it spans 0 .. 2.990 s"):
        rp.ReplayOptions(start_s=3.0).window_ns(index, bag)
    for bad, field in (
        ({"start_s": -1.0}, "--start-s"),
        ({"start_s": 2.0, "end_s": 1.0}, "--end-s"),
        ({"passes": -1}, "--loop"),
        ({"clock": False, "topics": ["/clock"]}, "--no-clock"),
    ):
        with pytest.raises(ParameterError, match=field):
            rp.ReplayOptions(**bad)


def test_sigterm_ends_a_replay_with_143_and_no_traceback(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """SIGTERM ended a replay in an ``RCLError`` traceback."""
    import signal

    from traction_msgs.msg import DriveFeedback

    from traction_bringup.processes import spin_until
    from traction_contract import LATCHED_QOS

    bag = _window_bag(tmp_path / "w.mcap")
    got: list[int] = []
    ros_node.create_subscription(DriveFeedback, "/drive/feedback", lambda m: got.append(m.step), LATCHED_QOS)
    cmd = [str(Path(sys.executable).parent / "traction"), "replay", str(bag), "--rate", "0.5"]
    proc = subprocess.Popen(cmd, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    spin_until(ros_node, lambda: len(got) >= 10, 60, "feedback from the replay")
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "Traceback" not in err and "RCLError" not in err, err
    assert "interrupted (SIGTERM)" in err


def test_a_replay_without_readers_says_what_it_waits_for_and_warns(tmp_path: Path, ros_env: dict[str, str]) -> None:
    """``replay --fast --end-s 0.1`` waited 20 s in silence, published to nobody and exited 0: it says what it
    waits for, for ``--wait-readers`` seconds, then warns and replays anyway (a refused value is one line)."""
    from rclpy.serialization import serialize_message
    from traction_msgs.msg import DriveFeedback

    from traction_monitor.bag import BagWriter

    bag = tmp_path / "t.mcap"
    with BagWriter(bag) as w:
        w.add_topic("/drive/feedback", "traction_msgs/msg/DriveFeedback")
        for k in range(300):
            w.write("/drive/feedback", serialize_message(DriveFeedback(step=k)), k * 10**6)
    exe = str(Path(sys.executable).parent / "traction")
    cmd = [exe, "replay", str(bag), "--fast", "--end-s", "0.1", "--namespace", "/nobody_reads_this"]
    res = subprocess.run(
        [*cmd, "--wait-readers", "0.5"], env=ros_env, capture_output=True, text=True, timeout=120, check=False
    )
    assert res.returncode == 0, res.stderr
    assert "waiting up to 0.5 s for 1 reader(s) of any of /nobody_reads_this/drive/feedback" in res.stderr
    assert "no reader matched any replayed topic within 0.5 s (--wait-readers): replaying to nobody" in res.stderr
    assert json.loads(res.stdout.splitlines()[-1])["replayed"] == {"/drive/feedback": 101}
    res = subprocess.run(
        [*cmd, "--wait-readers", "-1"], env=ros_env, capture_output=True, text=True, timeout=120, check=False
    )
    assert res.returncode == 2 and "--wait-readers" in res.stderr and "-1" in res.stderr


def test_a_replay_waits_for_a_named_node_whose_reader_appears_after_another_topics_reader(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """A fresh monitor once got 0 of 2501 samples: the test's own ``/clock`` reader matched first, the replay
    settled 0.5 s and ended before the monitor's ``/plant/state`` reader matched. ``--wait-for-node`` waits for
    the named node's reader; the replay then also waits for every reader the graph lists to be matched."""
    import rclpy
    from rosgraph_msgs.msg import Clock
    from traction_msgs.msg import DriveTrainInfo

    from traction_bringup.processes import spin_until
    from traction_contract import LATCHED_QOS

    bag = _window_bag(tmp_path / "w.mcap")
    deep = type(LATCHED_QOS)(depth=1000, reliability=LATCHED_QOS.reliability, durability=LATCHED_QOS.durability)
    clocks: list[Any] = []
    ros_node.create_subscription(Clock, "/clock", clocks.append, deep)  # matched at once, as the probe's was
    exe = str(Path(sys.executable).parent / "traction")
    cmd = [exe, "replay", str(bag), "--fast", "--topics", "/clock", "/drive/info"]
    cmd += ["--wait-for-node", "late_reader", "--wait-readers", "60"]
    proc = subprocess.Popen(cmd, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    spin_until(ros_node, lambda: ros_node.count_publishers("/clock") >= 1, 60, "the replay's /clock writer")
    later = time.monotonic() + 2.0  # well past the 0.5 s settle after the first match
    spin_until(ros_node, lambda: proc.poll() is not None or time.monotonic() > later, 10, "2 s")
    assert proc.poll() is None and not clocks, proc.communicate()  # waiting: nothing published yet
    late: Any = rclpy.create_node("late_reader", context=ros_node.context)
    infos: list[float] = []
    late.create_subscription(DriveTrainInfo, "/drive/info", lambda m: infos.append(m.gear_ratio), deep)
    try:
        spin_until(late, lambda: proc.poll() is not None, 120, "the replay")
        out, err = proc.communicate()
        spin_until(late, lambda: len(infos) >= 1, 10, "the drive info")
    finally:
        late.destroy_node()
    assert proc.returncode == 0, err
    assert infos == [4.2]
    assert "and for node(s) late_reader" in err
    assert json.loads(out.splitlines()[-1])["replayed"] == {"/clock": 300, "/drive/info": 1}


def test_a_fast_replay_into_a_hand_started_controller_is_answered_step_by_step_bit_identical(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """``replay --fast`` into a hand-started controller answered 7177 of 9001 feedbacks (its input queue
    overflowed) and neither tool warned. Paced by the controller's reply, every step is answered, the bag's
    own commands are left out, and the commands equal the recording's bit for bit."""
    from traction_msgs.msg import TorqueCommand

    from tests._support.runs import bag_series, shared_run
    from traction_bringup.processes import NodeProcess, spin_until
    from traction_bringup.run import params_file
    from traction_bringup.scenario import load_scenario
    from traction_contract import LATCHED_QOS

    bag, _ = shared_run("fig6_9_active_passive", "--single-process")
    steps = 8001  # --end-s 8: within the controller's command history (depth 10 000)
    params = params_file(tmp_path, "controller", dict(load_scenario("fig6_9_active_passive").controller_parameters))
    answers: list[tuple[int, float]] = []
    controller = NodeProcess(
        "traction_controller.node", ["--ros-args", "--params-file", str(params)], env=ros_env, name="controller"
    )
    with controller:
        controller.wait_for_topics(
            ros_node, publishers={"/drive/torque_command": 1}, subscribers={"/drive/feedback": 1}
        )
        cmd = [str(Path(sys.executable).parent / "traction"), "replay", str(bag), "--fast", "--end-s", "8"]
        proc = subprocess.Popen(cmd, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        spin_until(ros_node, lambda: proc.poll() is not None, 300, "the replay", [controller])
        out, err = proc.communicate()
        # read afterwards from the controller's command history (transient local, depth 10 000): the only
        # readers during the replay are the controller's
        deep = type(LATCHED_QOS)(depth=20_000, reliability=LATCHED_QOS.reliability, durability=LATCHED_QOS.durability)
        ros_node.create_subscription(
            TorqueCommand, "/drive/torque_command", lambda m: answers.append((m.step, m.torque_reference_nm)), deep
        )
        try:
            spin_until(ros_node, lambda: len(answers) >= steps, 30, "every command")
        except Exception as exc:
            raise AssertionError((len(answers), out[-2000:], err[-2000:])) from exc
        assert controller.stop() == 0, controller.output()
    assert proc.returncode == 0, err
    result = json.loads(out.splitlines()[-1])
    assert "/drive/torque_command" not in result["replayed"] and result["replayed"]["/drive/feedback"] == steps, err
    paced = result["answered_by_controller"]["/drive/torque_command"]
    assert paced == {
        "feedback_topic": "/drive/feedback",
        "answered": steps,
        "unanswered_count": 0,
        "unanswered": [],
        "gave_up": "",
    }
    recorded = bag_series(bag, "/drive/torque_command", ("step", "torque_reference_nm"))
    want = list(zip((int(k) for k in recorded["step"][:steps]), recorded["torque_reference_nm"][:steps], strict=True))
    assert [k for k, _ in answers] == list(range(steps))  # every step, once, in order
    assert answers == want  # bit-identical to the recording


def test_a_controller_that_stops_answering_is_named_and_no_longer_waited_for() -> None:
    """Paced by a controller's reply: a step it does not answer within the reply timeout is booked (by step),
    and after REPLY_GIVE_UP misses in a row (or once it left the graph) the replay stops waiting for it."""
    from types import SimpleNamespace

    from rclpy.serialization import serialize_message
    from traction_msgs.msg import TorqueCommand

    from traction_monitor.replay import REPLY_GIVE_UP, ReplayResult, Replies, _await_reply

    warnings: list[str] = []
    present = [SimpleNamespace(node_namespace="/", node_name="controller", endpoint_gid=bytes(16))]
    node = SimpleNamespace(
        get_logger=lambda: SimpleNamespace(warning=warnings.append),
        get_fully_qualified_name=lambda: "/replay",
        get_publishers_info_by_topic=lambda topic: present,
    )
    r = Replies("/drive/feedback", "/drive/torque_command")
    answer: list[bytes] = []

    def deliver(timeout_sec: float) -> None:
        for b in answer:
            r.on_command(b)
        answer.clear()

    executor = SimpleNamespace(spin_once=deliver)

    def command(step: int) -> bytes:
        return bytes(serialize_message(TorqueCommand(step=step, torque_reference_nm=1.0)))

    r.sent(0, 0)
    answer.append(command(0))
    _await_reply(r, executor, 0.05, node)
    r.sent(1, 1_000_000)
    answer.append(command(0))  # an answer to another step is no answer to this one
    _await_reply(r, executor, 0.05, node)
    assert (r.answered, r.unanswered, r.gave_up) == (1, [1], "")
    for k in range(2, 1 + REPLY_GIVE_UP):
        r.sent(k, k * 1_000_000)
        _await_reply(r, executor, 0.01, node)
    assert r.unanswered == list(range(1, 1 + REPLY_GIVE_UP))
    assert r.gave_up == f"{REPLY_GIVE_UP} steps in a row unanswered, the last {REPLY_GIVE_UP}"
    assert warnings[0] == "/drive/torque_command: no answer to step 1 of /drive/feedback within 0.05 s"
    assert warnings[-1].endswith(f"no longer paced by its reply: {r.gave_up}")
    result = ReplayResult({"/drive/feedback": 4}, {"/drive/torque_command": r})
    assert not result.lossless
    assert result.summary()["answered_by_controller"]["/drive/torque_command"]["unanswered_count"] == REPLY_GIVE_UP
    # a controller that left the graph is given up at its first miss
    gone = Replies("/drive/feedback", "/drive/torque_command")
    present.clear()
    gone.sent(7, 0)
    _await_reply(gone, executor, 0.01, node)
    assert gone.gave_up == "the controller left at step 7"
