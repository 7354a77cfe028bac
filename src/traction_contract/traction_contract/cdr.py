"""The control-rate messages read straight from their CDR bytes.

A reader that lets rclpy build its messages pays for it in the executor: a typed ``drive/feedback`` reader
costs several times a raw one in the same process (``python benchmarks/decode.py`` measures both;
``benchmarks/publish.py`` measures the writer's side), the difference rclpy's conversion to Python. The
control-rate types are flat - a ``std_msgs/Header``, then fixed-size scalars - so :class:`FlatDecoder` fills
a message of the type from the bytes in a few microseconds.

Layout (XCDR1, what rmw_fastrtps writes; alignment relative to the body after the 4-byte encapsulation
header, whose second byte is 1 for little endian): ``header`` (int32 sec, uint32 nanosec, string frame_id:
uint32 length including the NUL, then the bytes), then the scalars, each aligned to its own size. Every
control-rate type starts its scalars with ``uint64 step``, aligned 8, so the scalars' layout after the
header does not depend on the frame_id's length: it is compiled once into a :class:`struct.Struct` with
its padding.

The raw readers of the other nodes and tools share this module's parse of the same layout:
:func:`stamp_ns_from_cdr` (the recorder's log time), :func:`step_from_cdr` (``traction inspect``'s step gaps)
and :func:`drive_train_state_from_cdr` (the monitor's fields of ``plant/state``, whose two arrays make it
not flat). Each reads plain CDR only and names what it refuses.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from typing import Any, NamedTuple

from builtin_interfaces.msg import Time
from std_msgs.msg import Header

from traction_contract.errors import MessageError

#: rosidl's scalar type names -> (struct code, size = CDR alignment)
SCALARS: dict[str, tuple[str, int]] = {
    "boolean": ("?", 1),
    "octet": ("B", 1),
    "uint8": ("B", 1),
    "int8": ("b", 1),
    "uint16": ("H", 2),
    "int16": ("h", 2),
    "uint32": ("I", 4),
    "int32": ("i", 4),
    "uint64": ("Q", 8),
    "int64": ("q", 8),
    "float": ("f", 4),
    "double": ("d", 8),
}


#: the encapsulation identifiers read (the first two bytes): plain CDR (XCDR1) big and little endian. XCDR2
#: (0x0006-0x000b: 8-byte scalars aligned 4) and parameter lists lay the same fields out elsewhere and are refused
ENCAPSULATIONS = {0x0000: ">", 0x0001: "<"}


def _aligned8(pos: int) -> int:
    """``pos`` moved up to the next 8-byte boundary of the CDR body (which starts after the 4-byte encapsulation)."""
    return 4 + ((pos - 4 + 7) // 8) * 8


def byte_order(data: bytes | memoryview) -> str:
    """``"<"`` or ``">"``: the byte order of plain CDR ``data`` (:data:`ENCAPSULATIONS`).

    Raises
    ------
    ValueError
        Fewer than the encapsulation's 4 bytes, or an encapsulation other than plain CDR (named).
    """
    if len(data) < 4:
        raise ValueError(f"{len(data)} bytes hold no encapsulation header (4 bytes)")
    kind = data[0] << 8 | data[1]
    end = ENCAPSULATIONS.get(kind)
    if end is None:
        raise ValueError(f"encapsulation 0x{kind:04x} is not plain CDR (0x0000, 0x0001)")
    return end


#: ``std_msgs/Header`` at the body's start: int32 sec, uint32 nanosec, uint32 frame_id length (NUL included)
_HEAD = {"<": struct.Struct("<iII"), ">": struct.Struct(">iII")}
_STAMP = {"<": struct.Struct("<iI"), ">": struct.Struct(">iI")}
_STEP = {"<": struct.Struct("<Q"), ">": struct.Struct(">Q")}
_NS_PER_S = 1_000_000_000  # traction_runtime.timebase.NS_PER_S (the contract does not depend on the plant)


def _header(data: bytes | memoryview) -> tuple[str, int, int, int]:
    """``(byte order, sec, nanosec, frame_id length with its NUL)`` of a message that starts with a
    ``std_msgs/Header``; its scalars after it start at ``_aligned8(16 + length)`` (4 bytes of encapsulation,
    8 of stamp, 4 of length, then the frame_id). Raises ``ValueError`` / ``struct.error`` (the callers name
    the topic and the type)."""
    end = byte_order(data)
    sec, nsec, n = _HEAD[end].unpack_from(data, 4)
    return end, sec, nsec, n


def _header_and_step(data: bytes | memoryview, topic: str, type_name: str) -> tuple[str, int, int, int, int]:
    """``(byte order, sec, nanosec, step, offset after step)`` of a message that starts with a
    ``std_msgs/Header`` and ``uint64 step`` (every control-rate type); :class:`MessageError` else."""
    try:
        end, sec, nsec, n = _header(data)
        pos = _aligned8(16 + n)
        (step,) = _STEP[end].unpack_from(data, pos)
    except (struct.error, ValueError) as exc:
        raise MessageError(f"{topic}: {len(data)} bytes of CDR do not hold a {type_name} ({exc})") from exc
    return end, sec, nsec, step, pos + 8


def stamp_ns_from_cdr(data: bytes | memoryview) -> int | None:
    """``header.stamp`` (or a leading ``builtin_interfaces/Time``) of a CDR message, ns.

    Valid for every type whose first field is a ``std_msgs/Header`` or a ``builtin_interfaces/Time`` (all
    control-rate contract types, ``/clock``, ``/diagnostics``). ``None`` for data too short to hold one or
    not plain CDR (the recorder then logs the message at its receive time).
    """
    if len(data) < 12:
        return None
    try:
        end = byte_order(data)
    except ValueError:
        return None
    sec, nsec = _STAMP[end].unpack_from(data, 4)
    return sec * _NS_PER_S + nsec


def step_from_cdr(data: bytes | memoryview, topic: str = "message") -> int:
    """The ``step`` field that follows ``std_msgs/Header`` in the control-rate types.

    Raises
    ------
    MessageError
        ``data`` too short for it, or not plain CDR; names ``topic`` and the length.
    """
    return _header_and_step(data, topic, "control-rate message")[3]


class StateSample(NamedTuple):
    """The fields of one ``plant/state`` (``traction_msgs/DriveTrainState``) the monitor reads."""

    step: int
    stamp_ns: int
    hollow_shaft_torque_nm: float
    wheelset_shaft_torque_nm: float
    indirect_wheel_slip_m_s: float
    indirect_adhesion_gradient_s_m: float


#: DriveTrainState after its two arrays: T_e, T45, T67, dv_d, dv_i, mu_d, mu_i, dmu_d, dmu_i, v_t (float64)
_STATE_TAIL = {"<": struct.Struct("<10d"), ">": struct.Struct(">10d")}
_COUNT = {"<": struct.Struct("<I"), ">": struct.Struct(">I")}


def drive_train_state_from_cdr(data: bytes | memoryview, topic: str = "plant/state") -> StateSample:
    """The monitor's fields of a raw ``plant/state`` message (plain CDR, either byte order), without building
    the message: an order of magnitude cheaper than rclpy's deserialisation (``benchmarks/decode.py``).

    Layout: ``header``, uint64 ``step`` (aligned 8), two ``float64[]`` (uint32 count aligned 4, elements
    aligned 8), then ten float64 and a uint8.

    Raises
    ------
    MessageError
        ``data`` too short for its own counts, or not plain CDR; names ``topic`` and the length.
    """
    end, sec, nsec, step, pos = _header_and_step(data, topic, "DriveTrainState")
    try:
        for _ in range(2):  # inertia_speeds_rad_s, shaft_torques_nm
            (count,) = _COUNT[end].unpack_from(data, pos)
            pos += 4
            if count:
                pos = _aligned8(pos) + 8 * count
        tail = _STATE_TAIL[end].unpack_from(data, _aligned8(pos))
    except struct.error as exc:
        raise MessageError(f"{topic}: {len(data)} bytes of CDR do not hold a DriveTrainState ({exc})") from exc
    return StateSample(step, sec * _NS_PER_S + nsec, tail[1], tail[2], tail[4], tail[8])


def scalar_layout(msg_class: Any) -> tuple[tuple[str, ...], str]:
    """The scalar fields after the header of a flat message type, and their struct format (no byte order)
    from an 8-aligned start, padding included.

    Raises
    ------
    TypeError
        ``msg_class`` does not start with a ``std_msgs/Header``, has a field that is not a fixed-size
        scalar, or its first scalar is not aligned 8 (the layout would depend on the frame_id).
    """
    name = getattr(msg_class, "__name__", repr(msg_class))
    items = list(msg_class.get_fields_and_field_types().items())
    if not items or items[0] != ("header", "std_msgs/Header"):
        raise TypeError(f"{name}: a flat message starts with 'header' (std_msgs/Header), not {items[:1]}")
    names: list[str] = []
    fmt, pos = "", 0
    for field, kind in items[1:]:
        if kind not in SCALARS:
            raise TypeError(f"{name}.{field}: {kind!r} is not a fixed-size scalar; FlatDecoder reads only those")
        code, size = SCALARS[kind]
        if not names and size != 8:
            raise TypeError(f"{name}.{field}: the first field after the header must be 8 bytes (uint64 step)")
        pad = -pos % size
        fmt += "x" * pad + code
        pos += pad + size
        names.append(field)
    if not names:
        raise TypeError(f"{name}: no field after the header")
    return tuple(names), fmt


class FlatDecoder:
    """Fills a message of a flat type (a ``std_msgs/Header``, then fixed-size scalars) from its CDR bytes.

    :meth:`__call__` returns the same message instance every time (no message is built per sample), with
    its scalar fields set and a *fresh* ``header`` (its own ``Header`` and ``Time``): a callback may keep
    ``m.header`` (the controller answers a feedback with its header, sometimes a callback later), not ``m``.

    Parameters
    ----------
    msg_class
        The rosidl message class (``traction_msgs.msg.DriveFeedback``, ...); see :func:`scalar_layout`.
    topic
        Named in the errors.
    header
        False: the header is not read (the message keeps its default one; cheaper a sample), for a reader
        that takes only the scalars.
    """

    def __init__(self, msg_class: Any, topic: str = "", header: bool = True) -> None:
        self.names, fmt = scalar_layout(msg_class)
        self.topic = topic or msg_class.__name__
        self.header = header
        self.message = msg_class()
        self._tail = {"<": struct.Struct("<" + fmt), ">": struct.Struct(">" + fmt)}
        self._setters: tuple[Callable[[Any, Any], None], ...] = tuple(getattr(msg_class, n).fset for n in self.names)

    def __call__(self, data: bytes | memoryview) -> Any:
        """The message held in ``data``.

        Raises
        ------
        MessageError
            ``data`` is too short for the type, is not plain CDR (its encapsulation), or its frame_id is not
            NUL-terminated UTF-8; names the topic and the length.
        """
        try:
            end, sec, nsec, n = _header(data)
            values = self._tail[end].unpack_from(data, _aligned8(16 + n))
            frame = bytes(data[16 : 15 + n]).decode() if n > 1 else ""
            if n < 1 or data[15 + n] != 0:
                raise ValueError("frame_id is not NUL-terminated")
        except (struct.error, IndexError, ValueError) as exc:
            raise MessageError(
                f"{self.topic}: {len(data)} bytes of CDR do not hold a {type(self.message).__name__} ({exc})"
            ) from exc
        m = self.message
        if self.header:
            m.header = Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=frame)
        for setter, value in zip(self._setters, values):  # noqa: B905 (one setter per value, by construction)
            setter(m, value)
        return m
