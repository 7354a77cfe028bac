"""The live Foxglove bridge against real viewers: a lockstep run with ``--bridge``, two independent clients (one
per subprotocol name) and a third that tries to publish the torque command; the bridge alone with
``--allow-client-publish``; the refusals of the command line."""

from __future__ import annotations

import asyncio
import itertools
import os
import signal
import socket
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest

from tests._support.foxglove_client import Received, decoded, free_port, watch
from tests._support.runs import EXE, strict_json
from traction_contract import CONTROL_TOPICS

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SCENARIO = "fig3_5_slip_levels"
WATCHED = ("/drive/feedback", "/plant/state", "/clock", "/controller/status", "/log")
#: the contract's control-rate topics at the root namespace
CONTROL = tuple(t.resolve("") for t in CONTROL_TOPICS)


def torque_command_cdr(step: int) -> bytes:
    """A well-formed ``traction_msgs/TorqueCommand`` (what an intruding viewer would send)."""
    from rclpy.serialization import serialize_message
    from traction_msgs.msg import TorqueCommand

    return bytes(serialize_message(TorqueCommand(step=step, torque_reference_nm=5000.0)))


def protobuf_strings(data: bytes) -> dict[int, str]:
    """The length-delimited top-level fields of a protobuf message as text (the wire format's spec: a varint
    key ``field << 3 | wire type``; type 0 a varint, 1 eight bytes, 2 a varint length, 5 four bytes)."""

    def varint(i: int) -> tuple[int, int]:
        value, shift = 0, 0
        while True:
            b = data[i]
            value |= (b & 0x7F) << shift
            i, shift = i + 1, shift + 7
            if not b & 0x80:
                return value, i

    out: dict[int, str] = {}
    i = 0
    while i < len(data):
        key, i = varint(i)
        field, wire = key >> 3, key & 7
        if wire == 0:
            _v, i = varint(i)
        elif wire == 1:
            i += 8
        elif wire == 5:
            i += 4
        else:
            n, i = varint(i)
            out[field] = data[i : i + n].decode(errors="replace")
            i += n
    return out


def bag_by_step(bag: Path, topic: str) -> dict[int, Any]:
    """``step -> message`` of ``topic`` in the bag, read with rosbags."""
    from rosbags.highlevel import AnyReader

    out: dict[int, Any] = {}
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, _t, raw in reader.messages(connections=conns):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            out[int(msg.step)] = msg
    return out


@pytest.fixture(scope="module")
def bridged_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any], dict[str, Received]]:
    """One single-process lockstep run with ``--bridge`` and three viewers connected from before it starts."""
    bag = tmp_path_factory.mktemp("bridge") / "run.mcap"
    port = free_port()
    run = subprocess.Popen(
        [EXE, "run", SCENARIO, "--single-process", "--bridge", str(port), "--out", str(bag), "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    url = f"ws://127.0.0.1:{port}"

    async def viewers() -> list[Received]:
        return list(
            await asyncio.gather(
                watch(url, "foxglove.sdk.v1", WATCHED + CONTROL),
                watch(url, "foxglove.websocket.v1", WATCHED + CONTROL),
                watch(
                    url,
                    "foxglove.websocket.v1",
                    (),
                    publish=("/drive/torque_command", "traction_msgs/msg/TorqueCommand", torque_command_cdr(3)),
                ),
            )
        )

    try:
        current, legacy, intruder = asyncio.run(viewers())
        out, err = run.communicate(timeout=600)
    finally:
        if run.poll() is None:
            run.kill()
    assert run.returncode == 0, err[-3000:]
    summary = strict_json(out.splitlines()[-1])
    return bag, summary, {"current": current, "legacy": legacy, "intruder": intruder}


@pytest.mark.parametrize("viewer", ["current", "legacy"])
def test_each_subprotocol_name_gets_the_graph_advertised_with_full_ros2msg_schemas(
    bridged_run: tuple[Path, dict[str, Any], dict[str, Received]], viewer: str
) -> None:
    _bag, _summary, seen = bridged_run
    r = seen[viewer]
    assert r.subprotocol == {"current": "foxglove.sdk.v1", "legacy": "foxglove.websocket.v1"}[viewer]
    assert "time" in r.server_info["capabilities"] and "clientPublish" not in r.server_info["capabilities"]
    topics = {c["topic"] for c in r.channels.values()}
    assert set(CONTROL) | {"/drive/info", "/controller/status", "/diagnostics"} <= topics
    for topic in CONTROL:
        ch = r.channel(topic)
        assert ch["encoding"] == "cdr" and ch["schemaEncoding"] == "ros2msg"
    feedback = r.channel("/drive/feedback")
    assert feedback["schemaName"] == "traction_msgs/msg/DriveFeedback"
    assert "float64 motor_speed_rad_s" in feedback["schema"]
    assert "MSG: std_msgs/msg/Header" in feedback["schema"] and "MSG: builtin_interfaces/msg/Time" in feedback["schema"]


@pytest.mark.parametrize("viewer", ["current", "legacy"])
def test_the_values_a_viewer_receives_are_the_bags_step_for_step_with_no_step_lost(
    bridged_run: tuple[Path, dict[str, Any], dict[str, Received]], viewer: str
) -> None:
    bag, _summary, seen = bridged_run
    r = seen[viewer]
    steps = len(bag_by_step(bag, "/drive/feedback"))
    for topic, fields in (
        ("/drive/feedback", ("motor_speed_rad_s", "electromagnetic_torque_nm")),
        ("/plant/state", ("wheelset_shaft_torque_nm", "indirect_wheel_slip_m_s", "electromagnetic_torque_nm")),
    ):
        got = decoded(r, topic)
        recorded = bag_by_step(bag, topic)
        assert len(got) > steps // 2, f"{topic}: {len(got)} of {steps} steps received"
        received_steps = [int(m.step) for m in got]
        # subscribed from some step on, then every step in order up to the last one: nothing lost
        assert received_steps == list(range(received_steps[0], steps)), topic
        for m in got:
            ref = recorded[int(m.step)]
            assert (m.header.stamp.sec, m.header.stamp.nanosec) == (ref.header.stamp.sec, ref.header.stamp.nanosec)
            for f in fields:
                assert getattr(m, f) == getattr(ref, f), (topic, m.step, f)
        # each message's timestamp is its header stamp (simulation time); step 0's stamp of 0 (no step yet)
        # is logged at the latest stamp seen before it, within step 0
        headers = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in got]
        for (log_time, _d), stamp in zip(r.messages[topic], headers, strict=True):
            assert log_time == stamp if stamp else 0 <= log_time < 1_000_000


@pytest.mark.parametrize("viewer", ["current", "legacy"])
def test_the_viewers_time_follows_clock(
    bridged_run: tuple[Path, dict[str, Any], dict[str, Received]], viewer: str
) -> None:
    bag, _summary, seen = bridged_run
    r = seen[viewer]
    clocks = [m.clock.sec * 10**9 + m.clock.nanosec for m in decoded(r, "/clock")]
    times = r.times_ns
    assert clocks, (r.subscribed, r.refused, r.unadvertised, r.statuses, {t: len(m) for t, m in r.messages.items()})
    assert len(times) > 10
    assert times == sorted(times)
    # at most 10 ms of simulation time apart, and the last within 10 ms of the last /clock
    assert max(b - a for a, b in itertools.pairwise(times)) <= 10_000_000 + 1_000_000
    assert clocks[-1] - 10_000_000 <= times[-1] <= clocks[-1]
    assert times[-1] >= (len(bag_by_step(bag, "/drive/feedback")) - 20) * 1_000_000


def test_a_viewer_cannot_publish_the_torque_command(
    bridged_run: tuple[Path, dict[str, Any], dict[str, Received]],
) -> None:
    bag, summary, seen = bridged_run
    statuses = [s["message"] for s in seen["intruder"].statuses if s["level"] == 2]
    assert any("clientPublish" in s for s in statuses), statuses
    commands = bag_by_step(bag, "/drive/torque_command")
    steps = len(bag_by_step(bag, "/drive/feedback"))
    assert sorted(commands) == list(range(steps))  # one command per step, every one the controller's
    assert commands[3].torque_reference_nm != 5000.0
    assert summary["bridge"]["clients"].count("foxglove.websocket.v1") == 2


def test_transitions_and_findings_reach_the_viewer_as_foxglove_logs(
    bridged_run: tuple[Path, dict[str, Any], dict[str, Received]],
) -> None:
    import re

    from rosbags.highlevel import AnyReader

    bag, _summary, seen = bridged_run
    r = seen["current"]
    ch = r.channel("/log")
    assert ch["schemaName"] == "foxglove.Log" and ch["encoding"] == "protobuf"
    texts = [protobuf_strings(d)[3] for _t, d in r.messages["/log"]]  # foxglove.Log field 3: message
    got = [m.groups() for t in texts if (m := re.match(r"([A-Z_]+) -> ([A-Z_]+) at step (\d+)", t))]
    names = ["GO", "PROCEED_WITH_CAUTION", "STOP", "FAULT"]
    changes, last = [], None
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/controller/status"]
        for conn, _t, raw in reader.messages(connections=conns):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            if last is not None and msg.state != last:
                changes.append((names[last], names[msg.state], str(msg.step)))
            last = msg.state
    assert changes, "the scenario has transitions"
    # every transition the viewer was told of is one in the bag, and the run's last one reached it
    assert got and set(got) <= set(changes) and got[-1] == changes[-1], (got, changes)
    assert any("/monitor: " in t for t in texts), texts


def test_a_bridge_that_allows_client_publishing_still_refuses_the_torque_command_and_follows_the_graph(
    ros_env: dict[str, str], ros_node: Any
) -> None:
    """The bridge alone, with ``--allow-client-publish``: a viewer's torque command is refused by name, another
    viewer's note reaches ROS; a topic that appears is advertised, and unadvertised when its publisher goes."""
    import threading

    from rclpy.executors import SingleThreadedExecutor
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    got: list[str] = []
    ros_node.create_subscription(String, "/viewer/note", lambda m: got.append(m.data), 10)
    port = free_port()
    bridge = subprocess.Popen(
        [EXE, "bridge", "--port", str(port), "--allow-client-publish"],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    url = f"ws://127.0.0.1:{port}"
    note = bytes(serialize_message(String(data="hello from the viewer")))
    seen: list[Received] = []

    async def viewers() -> None:
        seen.extend(
            await asyncio.gather(
                watch(
                    url,
                    "foxglove.sdk.v1",
                    (),
                    timeout_s=180.0,
                    publish=("/axle1/drive/torque_command", "traction_msgs/msg/TorqueCommand", torque_command_cdr(0)),
                ),
                watch(
                    url,
                    "foxglove.websocket.v1",
                    ("/drive/notice",),
                    timeout_s=180.0,
                    publish=("/viewer/note", "std_msgs/msg/String", note),
                ),
            )
        )

    thread = threading.Thread(target=lambda: asyncio.run(viewers()))
    executor = SingleThreadedExecutor(context=ros_node.context)
    executor.add_node(ros_node)
    try:
        thread.start()
        notice = ros_node.create_publisher(String, "/drive/notice", 10)
        unwatched = ros_node.create_publisher(String, "/drive/unwatched", 10)
        readers: list[tuple[int, int]] = []
        # until the watched topic has had the bridge's reader and the viewer's note has reached ROS for 2 s (a
        # loaded machine starts the bridge late: a fixed span once ended before the viewer had subscribed)
        settled_at, give_up = None, time.monotonic() + 90.0
        while time.monotonic() < give_up and (settled_at is None or time.monotonic() < settled_at + 2.0):
            notice.publish(String(data="a notice"))
            unwatched.publish(String(data="nobody looks"))
            executor.spin_once(timeout_sec=0.05)
            readers.append(
                (ros_node.count_subscribers("/drive/notice"), ros_node.count_subscribers("/drive/unwatched"))
            )
            if settled_at is None and readers[-1][0] == 1 and "hello from the viewer" in got:
                settled_at = time.monotonic()
        ros_node.destroy_publisher(notice)
        # until the bridge has dropped its reader of the topic whose publisher went (it unadvertises it then)
        give_up = time.monotonic() + 60.0
        while time.monotonic() < give_up and ros_node.count_subscribers("/drive/notice") > 0:
            executor.spin_once(timeout_sec=0.05)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.05)
    finally:
        os.killpg(bridge.pid, signal.SIGINT)
        out, err = bridge.communicate(timeout=60)
        thread.join(60)
    intruder, viewer = seen
    assert "clientPublish" in intruder.server_info["capabilities"]
    refusals = [s["message"] for s in intruder.statuses if s["level"] == 2]
    assert any("controller's alone" in s for s in refusals), refusals
    summary = strict_json(out.splitlines()[-1])
    assert [r for r in summary["refused_client_publish"] if r.startswith("/axle1/drive/torque_command")]
    assert "hello from the viewer" in got, err[-2000:]
    assert viewer.messages.get("/drive/notice"), viewer.channels
    assert "/drive/notice" in viewer.unadvertised
    # the bridge reads a topic while a viewer watches it: the watched one got its reader, the other never did
    assert readers[-1] == (1, 0) and all(u == 0 for _n, u in readers), readers[-5:]
    assert "/drive/unwatched" in {c["topic"] for c in viewer.channels.values()}  # advertised all the same
    assert bridge.returncode == 130


def test_listening_beyond_loopback_needs_allow_remote_and_warns(ros_env: dict[str, str]) -> None:
    refused = subprocess.run(
        [EXE, "bridge", "--host", "0.0.0.0", "--port", str(free_port())],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert refused.returncode == 2
    assert "'0.0.0.0'" in refused.stderr and "--allow-remote" in refused.stderr
    bad_port = subprocess.run(
        [EXE, "bridge", "--port", "70000"], env=ros_env, capture_output=True, text=True, timeout=120, check=False
    )
    assert bad_port.returncode == 2 and "port must be an integer in [0, 65535], got 70000" in bad_port.stderr
    port = free_port()
    allowed = subprocess.Popen(
        [EXE, "bridge", "--host", "0.0.0.0", "--allow-remote", "--port", str(port)],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
                break
            except OSError:
                time.sleep(0.1)
    finally:
        os.killpg(allowed.pid, signal.SIGINT)
        _out, err = allowed.communicate(timeout=60)
    assert "no authentication" in err and "0.0.0.0" in err
