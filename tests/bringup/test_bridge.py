"""The Foxglove bridge's decisions (settings, scope, rate, time, what a viewer may publish, derived logs), its
subprotocol front against the SDK's real server and an independent client, and the shipped layouts."""

from __future__ import annotations

import asyncio
import itertools
import json
import os
import re
import time
from pathlib import Path

import pytest

from tests._support.foxglove_client import watch
from traction_bringup.bridge import (
    LOG,
    BridgeSettings,
    Decimator,
    FindingLog,
    LogLevel,
    ServerTime,
    TransitionLog,
    client_publish_refusal,
    in_scope,
    namespace_of,
)
from traction_bringup.bridge_front import LEGACY, SubprotocolFront, rewrite_request, rewrite_response
from traction_contract import TOPICS, VEHICLE_TOPICS
from traction_contract.errors import ParameterError

LAYOUTS = Path(__file__).resolve().parents[2] / "src" / "traction_bringup" / "foxglove"

REQUEST = (
    b"GET / HTTP/1.1\r\nHost: 127.0.0.1:8765\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
    b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
    b"Sec-WebSocket-Protocol: %s\r\n\r\n"
)


def test_an_old_name_is_asked_of_the_sdk_under_the_new_one_and_answered_under_its_own() -> None:
    head, answer = rewrite_request(REQUEST % b"foxglove.websocket.v1")
    assert answer == LEGACY
    assert b"Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n" in head
    assert head.replace(b"foxglove.sdk.v1", b"foxglove.websocket.v1") == REQUEST % b"foxglove.websocket.v1"
    for offered in (b"foxglove.sdk.v1", b"foxglove.websocket.v1, foxglove.sdk.v1", b"something.else"):
        assert rewrite_request(REQUEST % offered) == (REQUEST % offered, None)
    response = b"HTTP/1.1 101 Switching Protocols\r\nsec-websocket-protocol: foxglove.sdk.v1\r\n\r\n"
    assert rewrite_response(response, LEGACY) == (
        b"HTTP/1.1 101 Switching Protocols\r\nSec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n"
    )


def test_the_front_serves_both_names_from_the_sdks_server_and_refuses_others() -> None:
    import foxglove
    import websockets
    from foxglove import Capability, Channel, Schema

    # the bridge's backlog: the SDK's default of 1024 drops the oldest of a burst of 2000
    server = foxglove.start_server(
        port=0, capabilities=[Capability.Time], supported_encodings=["cdr"], message_backlog_size=100_000
    )
    front = SubprotocolFront("127.0.0.1", 0, server.port)
    port = front.start()
    channel = Channel(
        "/drive/feedback",
        message_encoding="cdr",
        schema=Schema(name="x/msg/Y", encoding="ros2msg", data=b"uint64 step"),
    )
    url = f"ws://127.0.0.1:{port}"
    try:

        async def unknown() -> None:
            await websockets.connect(url, subprotocols=["foxglove.nothing.v9"])  # type: ignore[list-item]

        with pytest.raises(websockets.InvalidStatus, match="400"):
            asyncio.run(unknown())

        async def viewers() -> list:
            async def log_after_subscribe() -> None:
                while not channel.has_sinks():
                    await asyncio.sleep(0.01)
                await asyncio.sleep(0.3)  # both viewers subscribed
                for i in range(2000):
                    channel.log(b"\x00\x01\x00\x00" + i.to_bytes(8, "little"), log_time=i)
                server.broadcast_time(42)
                await asyncio.sleep(0.5)
                server.stop()

            return list(
                await asyncio.gather(
                    watch(url, "foxglove.sdk.v1", ("/drive/feedback",), timeout_s=20),
                    watch(url, "foxglove.websocket.v1", ("/drive/feedback",), timeout_s=20),
                    log_after_subscribe(),
                )
            )[:2]

        current, legacy = asyncio.run(viewers())
        with pytest.raises(websockets.InvalidStatus, match="503"):  # the SDK's server is gone
            asyncio.run(unknown())
    finally:
        front.stop()
        server.stop()
    assert (current.subprotocol, legacy.subprotocol) == ("foxglove.sdk.v1", "foxglove.websocket.v1")
    for r in (current, legacy):
        got = r.messages["/drive/feedback"]
        assert [t for t, _d in got] == list(range(2000))  # every message, in order, through the relay
        assert [int.from_bytes(d[4:], "little") for _t, d in got] == list(range(2000))
        assert r.times_ns == [42]
    assert sorted(front.served) == ["foxglove.sdk.v1", "foxglove.websocket.v1"]  # the refused ones are not counted


def test_a_subscription_the_sdk_refuses_as_an_unknown_channel_is_sent_again_and_served() -> None:
    """foxglove-sdk refuses, now and then, a subscribe sent as soon as the advertisement is read (the test
    client's module docstring); channels appearing one by one while a viewer watches them all each reach it."""
    import threading

    import foxglove
    from foxglove import Channel

    n = 1000
    server = foxglove.start_server(port=0)
    unserved: list[str] = []

    def appear_and_log() -> None:  # the bridge's discovery: channels created on another thread, niced
        os.nice(19)  # this thread only (Linux): preempted more often between the advertisement and its record
        channels = []
        for i in range(n):
            channels.append(Channel(f"/t{i}", message_encoding="json"))
            time.sleep(0.001)
        end = time.monotonic() + 20
        for ch in channels:
            while not ch.has_sinks() and time.monotonic() < end:
                time.sleep(0.01)
            if not ch.has_sinks():
                unserved.append(ch.topic())
            ch.log(b"{}", log_time=1)
        time.sleep(0.5)
        server.stop()

    producer = threading.Thread(target=appear_and_log)
    try:
        producer.start()
        got = asyncio.run(watch(f"ws://127.0.0.1:{server.port}", "foxglove.sdk.v1", [f"/t{i}" for i in range(n)]))
    finally:
        producer.join(timeout=120)
        server.stop()
    assert not unserved, (unserved, got.refused)
    assert sorted(got.messages) == sorted(f"/t{i}" for i in range(n)), got.refused
    assert all(len(m) == 1 for m in got.messages.values())
    refused = {topic for topic, _id in got.refused}
    assert refused <= set(got.messages)  # each refused subscription was sent again and served


def test_a_port_in_use_is_refused_naming_it() -> None:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(ParameterError, match=f"127.0.0.1:{port}"):
            SubprotocolFront("127.0.0.1", port, 1).start()


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"host": "0.0.0.0"}, "'0.0.0.0' is reachable from other machines.*--allow-remote"),
        ({"host": "192.168.1.7"}, "'192.168.1.7'"),
        ({"port": 70000}, "port must be an integer in \\[0, 65535\\], got 70000"),
        ({"backlog": 0}, "backlog must be an integer in \\[1, 10000000\\], got 0"),
        ({"max_rate_hz": -1.0}, "max_rate_hz must be in \\[0, 1e6\\].*got -1.0"),
        ({"max_rate_hz": float("nan")}, "max_rate_hz.*got nan"),
        ({"namespaces": ("axle1",)}, "fully qualified names, got 'axle1'"),
        ({"discovery_period_s": 0.0}, "discovery_period_s must be in \\[0.01, 60\\], got 0.0"),
    ],
)
def test_bad_settings_are_refused_naming_the_parameter_and_value(changes: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        BridgeSettings(**changes)


def test_beyond_loopback_with_allow_remote_is_accepted_and_known_as_remote() -> None:
    assert BridgeSettings(host="0.0.0.0", allow_remote=True).remote
    assert not BridgeSettings(host="::1").remote and not BridgeSettings(host="localhost").remote
    assert BridgeSettings(host="::1", port=9).url == "ws://[::1]:9"


def test_the_scope_is_the_namespaces_and_the_global_topics_or_exactly_the_topics_given() -> None:
    every = BridgeSettings()
    assert in_scope("/axle2/plant/state", every) and not in_scope("/rosout", every)
    axle1 = BridgeSettings(namespaces=("/axle1",))
    assert in_scope("/axle1/drive/feedback", axle1) and in_scope("/clock", axle1) and in_scope("/diagnostics", axle1)
    assert not in_scope("/axle2/drive/feedback", axle1) and not in_scope("/axle10/drive/feedback", axle1)
    exact = BridgeSettings(topics=("/axle1/plant/state",))
    assert in_scope("/axle1/plant/state", exact) and not in_scope("/clock", exact)
    assert namespace_of("/axle3/estimator/virtual_sensors") == "/axle3" and namespace_of("/drive/info") == ""


def test_decimation_is_by_header_stamp_and_off_by_default() -> None:
    stamps = [k * 1_000_000 for k in range(1, 1001)]  # 1 s at 1 kHz
    assert all(Decimator(0.0).due(s) for s in stamps)
    d = Decimator(200.0)
    passed = [s for s in stamps if d.due(s)]
    assert len(passed) == 200 and all(b - a == 5_000_000 for a, b in itertools.pairwise(passed))
    assert d.due(0) and d.due(None)  # no stamp: no step yet, always forwarded
    assert d.due(1_000_000)  # a stamp before the last (a graph started again) starts over


def test_the_time_is_clock_once_seen_never_backwards_and_at_most_every_10_ms() -> None:
    t = ServerTime()
    assert t.on_stamp(5_000_000) == 5_000_000 and t.on_stamp(9_000_000) is None and t.on_stamp(15_000_000)
    assert t.on_clock(16_000_000) is None and t.on_clock(25_000_000) == 25_000_000
    assert t.on_stamp(99_000_000) is None  # /clock owns the time now
    assert t.on_clock(1_000_000) is None  # never backwards
    assert t.log_time_ns(7) == 7 and t.log_time_ns(0) == 7 and t.log_time_ns(None) == 7


def test_a_viewer_never_publishes_the_torque_command_or_the_clock() -> None:
    assert "read-only" in str(client_publish_refusal("/viewer/note", allowed=False))
    assert client_publish_refusal("/viewer/note", allowed=True) is None
    assert "controller's alone" in str(client_publish_refusal("/axle3/drive/torque_command", allowed=True))
    assert "controller's alone" in str(client_publish_refusal("/drive/torque_command", allowed=True))
    assert "one owner" in str(client_publish_refusal("/clock", allowed=True))


def test_transitions_and_changed_findings_become_log_lines_with_their_level() -> None:
    log = TransitionLog()
    first = log.observe("/axle2/controller/status", 0, 0, "", 0)
    assert first is not None and first.message == "start -> GO at step 0" and first.level is LogLevel.INFO
    assert log.observe("/axle2/controller/status", 0, 5, "", 5) is None
    stop = log.observe("/axle2/controller/status", 2, 948, "T_p* 817 N*m", 948_000_000)
    assert stop is not None and stop.message == "GO -> STOP at step 948: T_p* 817 N*m"
    assert (stop.level, stop.name, stop.topic, stop.namespace) == (LogLevel.WARNING, "/axle2/controller", LOG, "/axle2")
    assert log.observe("/axle2/drive/feedback", 3, 1, "", 1) is None
    fault = log.observe("/controller/status", 3, 7, "no feedback", 7)
    assert fault is not None and fault.level is LogLevel.ERROR and fault.name == "/controller"
    findings = FindingLog()
    lines = findings.observe([("/axle1/monitor: wheels", 0, "ok"), ("/plant: plant", 1, "slow")], 3)
    assert [(x.name, x.level, x.namespace) for x in lines] == [
        ("/axle1/monitor", LogLevel.INFO, "/axle1"),
        ("/plant", LogLevel.WARNING, ""),
    ]
    assert findings.observe([("/axle1/monitor: wheels", 0, "ok")], 4) == []
    assert [x.level for x in findings.observe([("/axle1/monitor: wheels", 2, "worn")], 5)] == [LogLevel.ERROR]


def _paths(doc: object) -> list[str]:
    """Every message path and topic a layout names."""
    out: list[str] = []
    if isinstance(doc, dict):
        for k, v in doc.items():
            if k in ("value", "topicPath", "topicToRender") and isinstance(v, str):
                out.append(v)
            else:
                out += _paths(v)
    elif isinstance(doc, list):
        for v in doc:
            out += _paths(v)
    return out


def _panels(layout: object) -> list[str]:
    if isinstance(layout, str):
        return [layout]
    assert isinstance(layout, dict)
    return _panels(layout["first"]) + _panels(layout["second"])


@pytest.mark.parametrize(
    ("name", "namespaces"), [("traction_axle", [""]), ("traction_vehicle", [f"/axle{i}" for i in range(1, 5)])]
)
def test_each_layout_is_valid_json_naming_only_what_the_graph_and_the_bridge_publish(
    name: str, namespaces: list[str]
) -> None:
    from traction_contract import message_class

    doc = json.loads((LAYOUTS / f"{name}.json").read_text(encoding="utf-8"))
    assert set(doc) >= {"configById", "layout"}
    assert sorted(_panels(doc["layout"])) == sorted(doc["configById"])  # every panel placed, each once
    published = {t.resolve(ns): t for t in TOPICS for ns in namespaces} | {t.resolve(""): t for t in VEHICLE_TOPICS}
    paths = _paths(doc["configById"])
    assert paths
    for path in paths:
        topic, _, fields = path.partition(".")
        if topic == LOG:
            continue
        assert topic in published, f"{name}: {topic} is not a topic of the graph"
        cls = message_class(published[topic].type_name)
        if fields:  # every field path exists in the message type
            field = re.split(r"[.\[]", fields)[0]
            assert field in cls.get_fields_and_field_types(), f"{name}: {path}"
    assert LOG in paths  # the transitions and findings
