"""An independent Foxglove WebSocket client, written from the protocol's published spec (foxglove/ws-protocol,
``docs/spec.md``) on the ``websockets`` package: it shares no code with the bridge or the SDK.

Text frames are JSON operations (``serverInfo``, ``advertise``, ``unadvertise``, ``status``; the client sends
``subscribe`` and, to publish, ``advertise`` / binary ``0x01``). Binary frames from the server: opcode ``0x01``
message data (``uint32`` subscription id, ``uint64`` receive timestamp ns, payload), ``0x02`` time (``uint64``
ns), all little-endian. Payloads are decoded with rosbags from the advertised ``ros2msg`` schema text.

foxglove-sdk's server (0.30.3, and its ``main`` as of late 2026) queues a channel's ``advertise`` to the client
before it records the channel as advertised to that client (``ConnectedClient::advertise_channels``), and
refuses a ``subscribe`` that arrives in between with the status ``Unknown channel ID: <id>``. A client that
subscribes as soon as it reads the advertisement loses that subscription about once in a few hundred. This
client, like a careful viewer, subscribes again (after :data:`RESUBSCRIBE_S`, up to :data:`RESUBSCRIBE_TRIES`
times) while the channel is still advertised.
"""

from __future__ import annotations

import asyncio
import json
import re
import socket
import struct
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import websockets

SEPARATOR = "=" * 80
#: how long to wait before subscribing again to a channel the server refused as unknown, s (module docstring)
RESUBSCRIBE_S = 0.05
#: how many times to subscribe again to one channel
RESUBSCRIBE_TRIES = 20
_UNKNOWN_CHANNEL = re.compile(r"Unknown channel ID: (\d+)")


@dataclass
class Received:
    """What one connection saw."""

    subprotocol: str = ""
    server_info: dict[str, Any] = field(default_factory=dict)
    #: channel id -> its advertisement
    channels: dict[int, dict[str, Any]] = field(default_factory=dict)
    #: (topic, channel id) subscribed to, in order
    subscribed: list[tuple[str, int]] = field(default_factory=list)
    #: (topic, channel id) of each subscription the server refused as an unknown channel (module docstring)
    refused: list[tuple[str, int]] = field(default_factory=list)
    #: topics unadvertised, in order
    unadvertised: list[str] = field(default_factory=list)
    statuses: list[dict[str, Any]] = field(default_factory=list)
    #: topic -> (receive timestamp ns, payload) in arrival order
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)
    times_ns: list[int] = field(default_factory=list)

    def channel(self, topic: str) -> dict[str, Any]:
        """The advertisement of ``topic``."""
        return next(c for c in self.channels.values() if c["topic"] == topic)


def free_port() -> int:
    """A TCP port free on the loopback interface now (for a bridge the test starts)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def typestore_for(type_name: str, schema: str) -> Any:
    """A rosbags typestore that knows ``type_name`` from its concatenated ``ros2msg`` definition."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    sections = schema.split(SEPARATOR + "\n")
    types: dict[str, Any] = dict(get_types_from_msg(sections[0], type_name))
    for section in sections[1:]:
        head, _, body = section.partition("\n")
        assert head.startswith("MSG: "), head
        types.update(get_types_from_msg(body, head.removeprefix("MSG: ").strip()))
    store.register(types)
    return store


async def connect(url: str, subprotocol: str, timeout_s: float) -> Any:
    """Connect, retrying until the server listens (bounded by ``timeout_s``)."""
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout_s
    while True:
        try:
            return await websockets.connect(url, subprotocols=[subprotocol], max_size=None, open_timeout=5)  # type: ignore[list-item]
        except OSError:
            if loop.time() > end:
                raise
            await asyncio.sleep(0.1)


async def watch(
    url: str,
    subprotocol: str,
    topics: Iterable[str],
    timeout_s: float = 300.0,
    publish: tuple[str, str, bytes] | None = None,
) -> Received:
    """Connect with ``subprotocol``, subscribe to ``topics`` as they are advertised and collect everything until
    the server closes the connection (or ``timeout_s``). ``publish = (topic, type, cdr)``: once connected,
    advertise ``topic`` as a client channel and send ``cdr`` on it every 0.2 s."""
    wanted = set(topics)
    out = Received()
    ws = await connect(url, subprotocol, timeout_s)
    out.subprotocol = ws.subprotocol or ""
    subscription_topic: dict[int, str] = {}
    next_id = 1
    senders: list[asyncio.Task[None]] = []
    #: channel id -> advertisement, of the wanted channels advertised now
    advertised: dict[int, dict[str, Any]] = {}
    #: channel id -> subscriptions sent again
    tries: dict[int, int] = {}

    async def send_every(frame: bytes) -> None:
        """A publishing viewer sends its message again every 0.2 s (a ROS reader matches a new publisher late)."""
        while True:
            await ws.send(frame)
            await asyncio.sleep(0.2)

    async def subscribe(channels: list[dict[str, Any]]) -> None:
        nonlocal next_id
        subscriptions = []
        for ch in channels:
            subscription_topic[next_id] = ch["topic"]
            out.subscribed.append((ch["topic"], int(ch["id"])))
            subscriptions.append({"id": next_id, "channelId": ch["id"]})
            next_id += 1
        if subscriptions:
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))

    async def subscribe_again(channel_id: int) -> None:
        await asyncio.sleep(RESUBSCRIBE_S)
        ch = advertised.get(channel_id)
        if ch is not None:
            await subscribe([ch])

    async def receive() -> None:
        async for frame in ws:
            if isinstance(frame, str):
                op = json.loads(frame)
                if op["op"] == "serverInfo":
                    out.server_info = op
                    if publish is not None:
                        topic, type_name, data = publish
                        ch = {"id": 1, "topic": topic, "encoding": "cdr", "schemaName": type_name}
                        await ws.send(json.dumps({"op": "advertise", "channels": [ch]}))
                        senders.append(asyncio.create_task(send_every(b"\x01" + struct.pack("<I", 1) + data)))
                elif op["op"] == "advertise":
                    for ch in op["channels"]:
                        out.channels[int(ch["id"])] = ch
                        if ch["topic"] in wanted:
                            advertised[int(ch["id"])] = ch
                    await subscribe([ch for ch in op["channels"] if ch["topic"] in wanted])
                elif op["op"] == "unadvertise":
                    out.unadvertised += [
                        out.channels[int(i)]["topic"] for i in op["channelIds"] if int(i) in out.channels
                    ]
                    for i in op["channelIds"]:
                        advertised.pop(int(i), None)
                elif op["op"] == "status":
                    out.statuses.append(op)
                    unknown = _UNKNOWN_CHANNEL.fullmatch(str(op.get("message", "")))
                    channel_id = int(unknown.group(1)) if unknown else -1
                    if channel_id in advertised:
                        out.refused.append((advertised[channel_id]["topic"], channel_id))
                        if tries.get(channel_id, 0) < RESUBSCRIBE_TRIES:
                            tries[channel_id] = tries.get(channel_id, 0) + 1
                            senders.append(asyncio.create_task(subscribe_again(channel_id)))
            elif frame[0] == 0x01:
                sub, stamp = struct.unpack_from("<IQ", frame, 1)
                out.messages.setdefault(subscription_topic[sub], []).append((stamp, bytes(frame[13:])))
            elif frame[0] == 0x02:
                out.times_ns.append(struct.unpack_from("<Q", frame, 1)[0])

    try:
        await asyncio.wait_for(receive(), timeout_s)
    except (TimeoutError, websockets.ConnectionClosed):
        pass
    finally:
        for task in senders:
            task.cancel()
        await ws.close()
    return out


def decoded(received: Received, topic: str) -> list[Any]:
    """The messages received on ``topic``, decoded with rosbags from the channel's advertised schema."""
    ch = received.channel(topic)
    store = typestore_for(ch["schemaName"], ch["schema"])
    return [store.deserialize_cdr(data, ch["schemaName"]) for _t, data in received.messages.get(topic, [])]
