"""One non-trivial, deterministic sample of every traction_msgs message type.

Every field gets a distinct value (no defaults), so a field lost or swapped
anywhere on the wire makes the comparisons fail.
"""

from __future__ import annotations

import array
import dataclasses
from typing import Any

import numpy as np

MSG_DIR_NAME = "msgs/msg"


def all_type_names() -> list[str]:
    """Names of every message in traction_msgs, from the generated module."""
    import traction_msgs.msg as m

    return sorted(n for n in dir(m) if n[:1].isupper() and hasattr(getattr(m, n), "get_fields_and_field_types"))


def _value(typ: str, index: int) -> Any:
    """A distinct value of ROS type ``typ`` for field number ``index``."""
    rng = np.random.default_rng(index)
    if typ.startswith("sequence<"):
        inner = typ[len("sequence<") : -1]
        return [_value(inner, index * 7 + k) for k in range(3 + index % 3)]
    if typ == "double":
        return float(rng.normal() * 10.0 ** (index % 5)) + 0.125
    if typ in ("uint8", "octet"):
        return int(1 + index % 3)
    if typ in ("uint32", "uint64", "int32", "int64"):
        return int(1000 + 37 * index)
    if typ == "boolean":
        return index % 2 == 1
    if typ == "string":
        return f"field-{index}-\u03ba"  # non-ASCII on purpose
    raise AssertionError(f"no sample value for type {typ}")


def make_sample(type_name: str) -> Any:
    """A filled instance of ``traction_msgs/msg/<type_name>``."""
    import traction_msgs.msg as m

    cls = getattr(m, type_name)
    msg = cls()
    for index, (name, typ) in enumerate(cls.get_fields_and_field_types().items(), start=1):
        if typ == "std_msgs/Header":
            msg.header.stamp.sec = 1234 + index
            msg.header.stamp.nanosec = 567_000_000 + index
            msg.header.frame_id = f"axle{index}"
        else:
            setattr(msg, name, _value(typ, index))
    return msg


def to_plain(msg: Any) -> Any:
    """Recursively turn an rclpy or rosbags message into dicts, lists and scalars."""
    if isinstance(msg, array.array):
        return msg.tolist()
    if isinstance(msg, np.ndarray):
        return [to_plain(v) for v in msg.tolist()]
    if isinstance(msg, list | tuple):
        return [to_plain(v) for v in msg]
    if isinstance(msg, np.generic):
        return msg.item()
    if hasattr(msg, "get_fields_and_field_types"):
        return {k: to_plain(getattr(msg, k)) for k in msg.get_fields_and_field_types()}
    if hasattr(msg, "__dataclass_fields__"):
        # rosbags classes list constants (upper case) and __msgtype__ as fields too
        names = [f.name for f in dataclasses.fields(msg)]
        return {k: to_plain(getattr(msg, k)) for k in names if not k.isupper() and k[:2] != "__"}
    if hasattr(msg, "__array__") and not isinstance(msg, str | bytes):
        return [to_plain(v) for v in list(msg)]
    return msg
