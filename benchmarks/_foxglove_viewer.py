"""A Foxglove viewer for the bridge benchmark: connects to ``URL``, subscribes to every channel as it is
advertised, and counts what arrives until the server closes the connection (or SIGINT). Prints one JSON line:
per topic the messages, the control steps missed (from the ``step`` field after the header, read in place)
and the arrival span. Written from the protocol's spec on ``websockets``, like the tests' client.

Usage: ``python benchmarks/_foxglove_viewer.py URL [SUBPROTOCOL] [LAYOUT]``; with ``LAYOUT`` (a Foxglove layout
file) only the topics its panels name, as the app does with that layout open.
"""

from __future__ import annotations

import asyncio
import json
import signal
import struct
import sys
import time
from typing import Any

import websockets

#: control-rate types whose ``uint64 step`` follows the header (stamp, an empty frame_id)
STEPPED = (
    "traction_msgs/msg/DriveFeedback",
    "traction_msgs/msg/TorqueCommand",
    "traction_msgs/msg/VehicleSpeed",
    "traction_msgs/msg/DriveTrainState",
    "traction_msgs/msg/VirtualSensors",
)


def step_of(payload: bytes) -> int:
    """``step`` of a CDR message that starts with a ``std_msgs/Header`` (4-byte encapsulation, stamp, frame_id)."""
    (n,) = struct.unpack_from("<I", payload, 12)
    pos = 16 + n
    pos = 4 + ((pos - 4 + 7) // 8) * 8  # uint64 aligned to 8 from the payload's start
    return int(struct.unpack_from("<Q", payload, pos)[0])


def layout_topics(path: str) -> set[str]:
    """The topics a Foxglove layout's panels name (message paths ``/topic.field``, ``topicToRender``)."""

    def walk(doc: Any) -> list[str]:
        if isinstance(doc, dict):
            return [
                x
                for k, v in doc.items()
                for x in ([v] if k in ("value", "topicPath", "topicToRender") and isinstance(v, str) else walk(v))
            ]
        return [x for v in doc for x in walk(v)] if isinstance(doc, list) else []

    with open(path, encoding="utf-8") as f:
        return {p.split(".", 1)[0] for p in walk(json.load(f)["configById"])}


async def main(url: str, subprotocol: str, wanted: set[str] | None) -> dict[str, Any]:
    for _ in range(600):
        try:
            ws = await websockets.connect(url, subprotocols=[subprotocol], max_size=None)  # type: ignore[list-item]
            break
        except OSError:
            await asyncio.sleep(0.1)
    else:
        raise SystemExit(f"no server at {url}")
    topic_of: dict[int, str] = {}
    stepped: dict[int, bool] = {}
    counts: dict[str, int] = {}
    missed: dict[str, int] = {}
    last: dict[str, int] = {}
    first_t: dict[str, float] = {}
    last_t: dict[str, float] = {}
    next_id = 1
    stop = asyncio.Event()
    asyncio.get_running_loop().add_signal_handler(signal.SIGINT, stop.set)

    async def receive() -> None:
        nonlocal next_id
        async for frame in ws:
            if isinstance(frame, str):
                op = json.loads(frame)
                if op["op"] == "advertise":
                    subs = []
                    for ch in op["channels"]:
                        if wanted is not None and ch["topic"] not in wanted:
                            continue
                        topic_of[next_id] = ch["topic"]
                        stepped[next_id] = ch.get("schemaName") in STEPPED
                        subs.append({"id": next_id, "channelId": ch["id"]})
                        next_id += 1
                    if subs:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif frame[0] == 0x01:
                (sub,) = struct.unpack_from("<I", frame, 1)
                topic = topic_of[sub]
                now = time.monotonic()
                counts[topic] = counts.get(topic, 0) + 1
                first_t.setdefault(topic, now)
                last_t[topic] = now
                if stepped[sub]:
                    k = step_of(bytes(frame[13:]))
                    if topic in last and k > last[topic] + 1:
                        missed[topic] = missed.get(topic, 0) + k - last[topic] - 1
                    last[topic] = k

    task = asyncio.create_task(receive())
    await asyncio.wait([task, asyncio.create_task(stop.wait())], return_when=asyncio.FIRST_COMPLETED)
    task.cancel()
    await ws.close()
    return {
        "counts": counts,
        "missed_steps": missed,
        "span_s": {t: last_t[t] - first_t[t] for t in counts},
    }


if __name__ == "__main__":
    layout = layout_topics(sys.argv[3]) if len(sys.argv) > 3 else None
    result = asyncio.run(main(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else "foxglove.sdk.v1", layout))
    print(json.dumps(result), flush=True)
