"""rosbag2-compatible MCAP files from raw CDR messages: writer, reader, inspection.

The writer wraps ``mcap.writer.Writer`` (as ``mcap_ros2`` does, without
subclassing it) and follows the conventions of rosbag2's MCAP storage plugin,
so that ``ros2 bag play``, Foxglove and ``rosbags`` open the files:

* profile ``ros2``; schema encoding ``ros2msg`` whose data is the complete
  message definition (the type's ``.msg`` text, then every dependency after a
  line of 80 ``=`` and a ``MSG: pkg/msg/Type`` line); message encoding ``cdr``;
* channel metadata ``offered_qos_profiles`` in rosbag2's integer YAML form;
* zstd-compressed chunks, message indexes, statistics and a summary section;
* a ``rosbag2`` metadata record with the bag's storage identifier.

Messages are written as the CDR bytes received (``raw=True`` subscriptions),
never deserialised. ``log_time`` is the header stamp (simulation time in
lockstep runs) or the receive time.

Crash safety: the mcap writer flushes the file after every chunk, so after
SIGKILL at most the open chunk is lost (``chunk_size`` bytes of uncompressed
records, 256 KiB by default: about 0.3 s of a five-topic 1 kHz graph);
:func:`read_messages` with ``recover=True`` returns everything before it.
"""

from __future__ import annotations

import itertools
import math
import os
import re
import shutil
import struct
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from traction_contract.cdr import step_from_cdr
from traction_contract.errors import BagError, MessageError
from traction_runtime.timebase import ns_to_seconds

if TYPE_CHECKING:
    from traction_contract import Topic
    from traction_monitor.provenance import Provenance

PRIMITIVES = {
    "bool",
    "byte",
    "char",
    "float32",
    "float64",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "string",
    "wstring",
}
SEPARATOR = "=" * 80
MIN_FREE_BYTES = 64 * 1024 * 1024


#: rosbag2's QoS profile YAML (integer enums), reliable / volatile / keep last.
def message_class(type_name: str) -> Any:
    """``pkg/msg/Type`` to the generated Python class (:func:`traction_contract.message_class`); a type that is
    not installed raises :class:`BagError` naming it."""
    from traction_contract import UnknownMessageTypeError
    from traction_contract import message_class as lookup

    try:
        return lookup(type_name)
    except UnknownMessageTypeError as exc:
        raise BagError(str(exc)) from exc


def qos_yaml(reliable: bool = True, transient_local: bool = False, depth: int = 10) -> str:
    """``offered_qos_profiles`` metadata in rosbag2's integer form (one profile)."""
    inf = "\n    sec: 2147483647\n    nsec: 4294967295"
    return (
        f"- history: 1\n  depth: {depth}\n  reliability: {1 if reliable else 2}\n"
        f"  durability: {1 if transient_local else 2}\n  deadline:{inf}\n  lifespan:{inf}\n"
        f"  liveliness: 1\n  liveliness_lease_duration:{inf}\n"
        "  avoid_ros_namespace_conventions: false"
    )


def _default_locator(package: str) -> Path:
    """Share directory of a message package: ``AMENT_PREFIX_PATH`` entries, then this venv."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    for prefix in prefixes:
        share = Path(prefix) / "share" / package
        if (share / "package.xml").is_file() or (share / "msg").is_dir():
            return share
    raise BagError(f"message package {package!r} not found in {', '.join(prefixes)} (AMENT_PREFIX_PATH)")


def _normalise(type_name: str, package: str) -> str:
    """``Header`` / ``std_msgs/Header`` / ``std_msgs/msg/Header`` -> ``std_msgs/msg/Header``."""
    if type_name == "Header":
        return "std_msgs/msg/Header"
    parts = type_name.split("/")
    if len(parts) == 1:
        return f"{package}/msg/{parts[0]}"
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return type_name


def message_definition(type_name: str, locate: Callable[[str], Path] = _default_locator) -> str:
    """Complete ``ros2msg`` definition of ``pkg/msg/Type`` with all dependencies (rosbag2 form)."""
    seen: list[str] = []
    texts: dict[str, str] = {}

    def visit(name: str) -> None:
        if name in texts:
            return
        pkg, _, typ = name.split("/")
        path = locate(pkg) / "msg" / f"{typ}.msg"
        if not path.is_file():
            raise BagError(f"no message definition for {name} at {path}")
        text = path.read_text(encoding="utf-8")
        texts[name] = text
        seen.append(name)
        for raw_line in text.splitlines():
            line = raw_line.split("#", 1)[0].strip()
            words = line.split()
            if len(words) < 2 or "=" in words[1]:  # blank, or a constant
                continue
            field_type = re.sub(r"\[.*\]$", "", words[0])
            field_type = re.sub(r"<=\d+$", "", field_type)
            if field_type in PRIMITIVES or field_type.startswith(("string<", "wstring<")):
                continue
            visit(_normalise(field_type, pkg))

    visit(type_name)
    out = [texts[seen[0]].rstrip("\n")]
    for name in seen[1:]:
        out += [SEPARATOR, f"MSG: {name}", texts[name].rstrip("\n")]
    return "\n".join(out) + "\n"


class BagWriter:
    """Write raw CDR messages to one rosbag2-compatible MCAP file.

    Parameters
    ----------
    path
        Output file (``.mcap``); its directory is created. An existing file is an error.
    chunk_size
        Uncompressed chunk size, bytes: the most data a SIGKILL can lose.
    locate
        Finds a message package's share directory (default: the ament index).

    Raises
    ------
    BagError
        At construction for an unwritable path or less than 64 MiB free space.
    """

    def __init__(
        self,
        path: str | Path,
        chunk_size: int = 256 * 1024,
        locate: Callable[[str], Path] = _default_locator,
    ) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"bag {self.path} already exists; refusing to overwrite it")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise BagError(f"cannot write bag {self.path}: {exc.strerror or exc}") from exc
        free = shutil.disk_usage(self.path.parent).free
        if free < MIN_FREE_BYTES:
            self._file.close()
            self.path.unlink(missing_ok=True)
            raise BagError(
                f"only {free / 2**20:.0f} MiB free at {self.path.parent}; the recorder needs "
                f"at least {MIN_FREE_BYTES / 2**20:.0f} MiB"
            )
        self._writer = McapWriter(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD, enable_crcs=True)
        self._writer.start(profile="ros2", library="traction_monitor (mcap)")
        self._locate = locate
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._types: dict[str, str] = {}
        self.counts: Counter[str] = Counter()
        self._sequence = 0
        self._closed = False
        self.first_ns: int | None = None
        self.last_ns: int | None = None
        #: messages counted but not yet written: their log time is not known yet (:meth:`hold`)
        self.held: list[tuple[str, bytes]] = []

    def add_topic(self, topic: str, type_name: str, qos: str | None = None) -> None:
        """Register ``topic`` with ``pkg/msg/Type`` (idempotent)."""
        if topic in self._channels:
            if self._types[topic] != type_name:
                raise BagError(f"topic {topic} already recorded as {self._types[topic]}, not {type_name}")
            return
        sid = self._schemas.get(type_name)
        if sid is None:
            sid = self._writer.register_schema(
                name=type_name,
                encoding="ros2msg",
                data=message_definition(type_name, self._locate).encode(),
            )
            self._schemas[type_name] = sid
        self._channels[topic] = self._writer.register_channel(
            topic=topic,
            message_encoding="cdr",
            schema_id=sid,
            metadata={"offered_qos_profiles": qos if qos is not None else qos_yaml()},
        )
        self._types[topic] = type_name

    def add_provenance(self, provenance: Provenance) -> None:
        """What produced the bag: the metadata record ``traction`` and one attachment per text
        (:mod:`traction_monitor.provenance`)."""
        from traction_monitor.provenance import MEDIA_TYPE, RECORD

        now_ns = time.time_ns()
        for name, text in provenance.attachments.items():
            self._writer.add_attachment(now_ns, 0, name, MEDIA_TYPE, text.encode())
        self._writer.add_metadata(RECORD, dict(provenance.metadata))

    def hold(self, topic: str, data: bytes) -> None:
        """Count one raw CDR message now and write it at :meth:`release` (or at :meth:`close`, at log time 0):
        its log time waits for the graph's time base (:class:`traction_monitor.recording.LogClock`)."""
        if self._closed:
            raise BagError(f"bag {self.path} is closed")
        self.held.append((topic, data))
        self.counts[topic] += 1

    def release(self, log_time_ns: int) -> None:
        """Write the held messages, in the order they came, at ``log_time_ns``."""
        held, self.held = self.held, []
        for topic, data in held:
            self._add(topic, data, log_time_ns, None)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Append one raw CDR message."""
        if self._closed:
            raise BagError(f"bag {self.path} is closed")
        self._add(topic, data, log_time_ns, publish_time_ns)
        self.counts[topic] += 1

    def _add(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None) -> None:
        self._writer.add_message(
            channel_id=self._channels[topic],
            log_time=log_time_ns,
            data=data,
            publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
            sequence=self._sequence,
        )
        self._sequence += 1
        if self.first_ns is None:
            self.first_ns = log_time_ns
        self.last_ns = log_time_ns

    def close(self) -> None:
        """Write the summary (statistics, indexes, rosbag2 metadata) and close. Idempotent."""
        if self._closed:
            return
        try:
            self.release(0)  # no time base came (nothing stamped after t = 0): their stamps, 0
        finally:
            self._closed = True
        try:
            self._writer.add_metadata(
                "rosbag2",
                {
                    "ROS_DISTRO": "jazzy",
                    "storage_identifier": "mcap",
                    "recorder": "traction_monitor",
                },
            )
            self._writer.finish()
        finally:
            self._file.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass
class BagMessage:
    """One raw message read from a bag."""

    topic: str
    type_name: str
    log_time_ns: int
    data: bytes


def resolve_bag(path: str | Path) -> Path:
    """The ``.mcap`` file of ``path``: the file itself, or the one file of a rosbag2 bag directory
    (``metadata.yaml`` + ``<name>_0.mcap``, what ``ros2 bag record`` writes).

    Raises
    ------
    BagError
        ``path`` does not exist, or is a directory without exactly one ``.mcap`` (named).
    """
    path = Path(path)
    if path.is_file():
        return path
    if not path.is_dir():
        raise BagError(f"bag {path} does not exist")
    files: list[Path] = []
    meta = path / "metadata.yaml"
    if meta.is_file():
        import yaml

        try:
            info = (yaml.safe_load(meta.read_text()) or {}).get("rosbag2_bagfile_information", {})
        except yaml.YAMLError as exc:
            raise BagError(f"bag directory {path}: metadata.yaml is not YAML ({exc})") from exc
        files = [path / str(f) for f in info.get("relative_file_paths", []) if str(f).endswith(".mcap")]
    files = files or sorted(path.glob("*.mcap"))
    if len(files) != 1 or not files[0].is_file():
        found = ", ".join(f.name for f in files) or "none"
        raise BagError(
            f"bag directory {path} must hold exactly one .mcap file (split bags are not read), found {found}"
        )
    return files[0]


def read_messages(
    path: str | Path,
    recover: bool = False,
    damage: dict[str, int] | None = None,
    topics: Callable[[str], bool] | None = None,
) -> Iterator[BagMessage]:
    """Yield every message of a bag (a file or a rosbag2 directory, :func:`resolve_bag`) in log-time order;
    with ``topics``, only those of the channels whose topic it accepts (the others are not decoded).

    A file without a valid summary (truncated, killed recorder, still being recorded) raises
    :class:`BagError` naming the position, unless ``recover`` is true: then the
    records before the damage are streamed in file order, and ``damage`` (if given) receives
    ``damage_at_byte`` and ``file_bytes``. Nothing recoverable at all is a :class:`BagError` too.
    """
    path = resolve_bag(path)
    with open(path, "rb") as f:
        try:
            reader = make_reader(f, validate_crcs=True)
            summary = reader.get_summary()
            if summary is None:
                raise McapError("no summary section")
            names = None if topics is None else [c.topic for c in summary.channels.values() if topics(c.topic)]
            for schema, channel, message in reader.iter_messages(topics=names, log_time_order=True):
                yield BagMessage(channel.topic, schema.name if schema else "", message.log_time, message.data)
            return
        except (McapError, struct.error, ValueError, EOFError, OSError) as exc:  # OSError: shorter than a footer
            if not recover:
                raise BagError(
                    f"bag {path} is unfinished, truncated or corrupt ({exc}) at or after byte {f.tell()} of "
                    f"{path.stat().st_size} (a bag still being recorded has no summary yet: stop the recorder "
                    f"first); use recover=True (--recover) to read what is before it"
                ) from exc
    for m in _stream_recover(path, damage if damage is not None else {}):
        if topics is None or topics(m.topic):
            yield m


def decoded(
    path: str | Path, *topics: Topic, recover: bool = False, damage: dict[str, int] | None = None
) -> Iterator[tuple[Topic, BagMessage, Any]]:
    """``(topic, raw, message)`` for each recorded message of one of ``topics`` (any namespace), deserialised.

    The one way the tools read typed messages from a bag: :func:`read_messages` (its errors, ``recover``
    and ``damage``), the topic matched by :meth:`traction_contract.Topic.matches` on the contract's name *and*
    type (a foreign topic of the same name with another type is skipped), the class from
    :func:`message_class`.
    """
    from rclpy.serialization import deserialize_message

    classes = {t.type_name: message_class(t.type_name) for t in topics}

    def accept(name: str) -> bool:
        return any(t.matches(name) for t in topics)

    for m in read_messages(path, recover=recover, damage=damage, topics=accept):
        for t in topics:
            if m.type_name == t.type_name and t.matches(m.topic):
                yield t, m, deserialize_message(m.data, classes[t.type_name])
                break


@dataclass(frozen=True)
class BagIndex:
    """What a bag holds, without its messages: topic -> type name, the log-time range and the count."""

    topics: dict[str, str]
    start_ns: int
    end_ns: int
    message_count: int

    @property
    def duration_s(self) -> float:
        """From the first to the last message, s."""
        return ns_to_seconds(self.end_ns - self.start_ns)


def index_bag(path: str | Path, recover: bool = False) -> BagIndex:
    """The bag's topics and time range from its summary (no message read); a damaged bag raises
    :class:`BagError` as :func:`read_messages` does, or with ``recover`` is indexed in one streaming pass."""
    path = resolve_bag(path)
    with open(path, "rb") as f:
        try:
            summary = make_reader(f, validate_crcs=True).get_summary()
        except (McapError, struct.error, ValueError, EOFError, OSError):
            summary = None
    if summary is not None and summary.statistics is not None:
        topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        st = summary.statistics
        if st.message_count == 0:
            raise BagError(f"bag {path} has no messages")
        return BagIndex(topics, st.message_start_time, st.message_end_time, st.message_count)
    topics, first, last, count = {}, None, None, 0
    for m in read_messages(path, recover=recover):  # raises BagError unless recover
        topics.setdefault(m.topic, m.type_name)
        first = m.log_time_ns if first is None else min(first, m.log_time_ns)
        last = m.log_time_ns if last is None else max(last, m.log_time_ns)
        count += 1
    if first is None or last is None:
        raise BagError(f"bag {path} has no readable messages")
    return BagIndex(topics, first, last, count)


def _stream_recover(path: Path, damage: dict[str, int]) -> Iterator[BagMessage]:
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    size = path.stat().st_size
    n = 0
    with open(path, "rb") as f:
        good = 0  # the end of the last complete record (a chunk's messages come once the whole chunk is read)
        try:
            for record in StreamReader(f, skip_magic=False, emit_chunks=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    ch = channels[record.channel_id]
                    sc = schemas.get(ch.schema_id)
                    n += 1
                    yield BagMessage(ch.topic, sc.name if sc else "", record.log_time, record.data)
                good = f.tell()
        except (McapError, struct.error, ValueError, EOFError, KeyError, OSError):
            pass
        damage.update(damage_at_byte=good, file_bytes=size, **_lost_chunk_span(f, good))
    if n == 0:
        raise BagError(f"bag {path}: nothing recoverable (damaged from byte {damage['damage_at_byte']} of {size})")


_CHUNK_OPCODE = 0x06


def _lost_chunk_span(f: IO[bytes], at: int) -> dict[str, int]:
    """The log-time span of the chunk that starts at byte ``at`` and could not be read (its header's
    ``message_start_time`` / ``message_end_time``, MCAP spec: opcode, record length, then the two times),
    as ``lost_start_ns`` / ``lost_end_ns``; empty when no chunk header starts there."""
    f.seek(at)
    head = f.read(1 + 8 + 16)
    if len(head) < 25 or head[0] != _CHUNK_OPCODE:
        return {}
    start_ns, end_ns = struct.unpack_from("<QQ", head, 9)
    return {"lost_start_ns": start_ns, "lost_end_ns": end_ns}


CONTROL_RATE_TYPES = {
    "traction_msgs/msg/DriveFeedback",
    "traction_msgs/msg/TorqueCommand",
    "traction_msgs/msg/VehicleSpeed",
    "traction_msgs/msg/DriveTrainState",
    "traction_msgs/msg/VirtualSensors",
    "traction_msgs/msg/VehicleTraction",
}


def inspect_bag(path: str | Path, recover: bool = False) -> dict[str, Any]:
    """Topics, types, counts, duration, time range and gaps in ``step`` of a bag."""
    topics: dict[str, dict[str, Any]] = {}
    first = last = None
    t0 = time.perf_counter()
    damage: dict[str, int] = {}
    for msg in read_messages(path, recover=recover, damage=damage):
        info = topics.setdefault(msg.topic, {"type": msg.type_name, "count": 0, "steps": []})
        info["count"] += 1
        if msg.type_name in CONTROL_RATE_TYPES:
            try:
                info["steps"].append(step_from_cdr(msg.data, msg.topic))
            except MessageError as exc:
                raise BagError(
                    f"{path}: message {info['count']} of {msg.topic} at {msg.log_time_ns} ns: {exc}"
                ) from exc
        first = msg.log_time_ns if first is None else min(first, msg.log_time_ns)
        last = msg.log_time_ns if last is None else max(last, msg.log_time_ns)
    out_topics = {}
    for topic, info in sorted(topics.items()):
        entry: dict[str, Any] = {"type": info["type"], "count": info["count"]}
        steps = sorted(set(info["steps"]))
        if steps:
            gaps = [[a, b] for a, b in itertools.pairwise(steps) if b != a + 1]
            entry.update(
                first_step=steps[0],
                last_step=steps[-1],
                step_gaps=gaps,
                duplicate_steps=len(info["steps"]) - len(steps),
            )
        out_topics[topic] = entry
    return {
        "path": str(path),
        "topics": out_topics,
        "message_count": sum(t["count"] for t in out_topics.values()),
        "start_ns": first,
        "end_ns": last,
        "duration_s": 0.0 if first is None or last is None else ns_to_seconds(last - first),
        "read_s": time.perf_counter() - t0,
        "finite": first is not None and math.isfinite(float(first)),
        # with --recover on a damaged file: where the readable part ends, and how much is lost after it
        **(
            {
                "recovered": True,
                "damage_at_byte": damage["damage_at_byte"],
                "lost_bytes": damage["file_bytes"] - damage["damage_at_byte"],
                **{k: damage[k] for k in ("lost_start_ns", "lost_end_ns") if k in damage},
            }
            if damage
            else {}
        ),
    }
