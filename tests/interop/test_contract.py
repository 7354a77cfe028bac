"""The topic contract on the wire: every traction_msgs type across processes and in rosbags."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest

from tests._support.contract import assert_plain_equal
from tests._support.samples import all_type_names, make_sample, to_plain

pytestmark = pytest.mark.ros

CONTRACT_TYPES = {
    "DriveFeedback",
    "TorqueCommand",
    "VehicleSpeed",
    "DriveTrainState",
    "VirtualSensors",
    "ReducedModel",
    "ControllerStatus",
    "Histogram",
}
CONTROL_RATE_TYPES = {
    "DriveFeedback",
    "TorqueCommand",
    "VehicleSpeed",
    "DriveTrainState",
    "VirtualSensors",
}


def test_every_contract_type_exists() -> None:
    assert set(all_type_names()) >= CONTRACT_TYPES


def test_msg_files_match_generated_types(repo_root: Path) -> None:
    files = {p.stem for p in (repo_root / "msgs" / "msg").glob("*.msg")}
    assert files == set(all_type_names())


@pytest.mark.parametrize("name", sorted(CONTROL_RATE_TYPES))
def test_control_rate_messages_carry_header_and_step(name: str) -> None:
    import traction_msgs.msg as m

    fields = getattr(m, name).get_fields_and_field_types()
    assert fields.get("header") == "std_msgs/Header"
    assert fields.get("step") == "uint64"


def test_every_field_documents_its_unit_or_meaning(repo_root: Path) -> None:
    """Each field line of each .msg file carries a comment (unit and meaning)."""
    field_re = re.compile(r"^\s*[A-Za-z_][\w/]*(\[\])?\s+[A-Za-z_]\w*\s*(=.*)?(#.*)?$")
    undocumented = []
    for path in sorted((repo_root / "msgs" / "msg").glob("*.msg")):
        for line in path.read_text().splitlines():
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            assert field_re.match(line), f"{path.name}: unparsable line {line!r}"
            if "#" not in line:
                undocumented.append(f"{path.name}: {line.strip()}")
    assert not undocumented, undocumented


def test_sample_values_are_distinct_from_defaults() -> None:
    import traction_msgs.msg as m

    for name in all_type_names():
        assert make_sample(name) != getattr(m, name)(), name


def _rosbags_typestore(repo_root: Path) -> Any:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, Any] = {}
    for path in sorted((repo_root / "msgs" / "msg").glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"traction_msgs/msg/{path.stem}"))
    store.register(types)
    return store


@pytest.mark.parametrize("name", sorted(CONTRACT_TYPES | {"DriveTrainInfo"}))
def test_cdr_from_rclpy_deserialises_equal_in_rosbags(name: str, repo_root: Path) -> None:
    """The .msg text in the repository is what goes on the wire."""
    import traction_msgs.msg as m
    from rclpy.serialization import deserialize_message, serialize_message

    sample = make_sample(name)
    cdr = serialize_message(sample)
    store = _rosbags_typestore(repo_root)
    decoded = store.deserialize_cdr(cdr, f"traction_msgs/msg/{name}")
    assert_plain_equal(to_plain(sample), to_plain(decoded), name)
    # and back: rosbags serialises to the same bytes rclpy reads
    again = deserialize_message(bytes(store.serialize_cdr(decoded, f"traction_msgs/msg/{name}")), getattr(m, name))
    assert again == sample


def test_every_type_arrives_equal_from_another_process(ros_node: Any, ros_env: dict[str, str]) -> None:
    import traction_msgs.msg as m
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from traction_bringup.processes import NodeProcess, spin_until

    names = all_type_names()
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    received: dict[str, Any] = {}
    for name in names:
        ros_node.create_subscription(
            getattr(m, name),
            f"/interop/{name}",
            lambda msg, n=name: received.setdefault(n, msg),
            qos,
        )
    with NodeProcess("tests.interop.publisher", env=ros_env) as proc:
        proc.wait_for_topics(ros_node, publishers={f"/interop/{n}": 1 for n in names})
        spin_until(ros_node, lambda: len(received) == len(names), 20.0, "every sample", [proc])
    assert sorted(received) == names
    for name in names:
        assert received[name] == make_sample(name), name
