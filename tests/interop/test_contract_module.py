"""The contract module (traction_contract): names resolve and match by whole path segments, the types exist,
and the README's topic-contract table lists every topic with its type."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest

from traction_contract import (
    CLOCK,
    CONTROL_TOPICS,
    PLANT_STATE,
    PLANT_TOPICS,
    RECORDED_TOPICS,
    RECORDER_STATUS,
    TOPICS,
    TORQUE_COMMAND,
    Topic,
    find,
)


def test_relative_names_resolve_under_a_namespace_absolute_ones_do_not() -> None:
    assert PLANT_STATE.resolve("") == "/plant/state"
    assert PLANT_STATE.resolve("/axle1") == PLANT_STATE.resolve("axle1/") == "/axle1/plant/state"
    assert CLOCK.resolve("/axle1") == "/clock"


def test_matching_is_by_whole_path_segments() -> None:
    assert PLANT_STATE.matches("/plant/state") and PLANT_STATE.matches("/axle2/plant/state")
    assert not PLANT_STATE.matches("/axle2/xplant/state")  # `endswith("plant/state")` took this one
    assert not CLOCK.matches("/axle1/clock")
    assert find("/axle3/drive/torque_command") is TORQUE_COMMAND
    assert find("/rosout") is None


def test_bad_topics_are_refused_naming_the_field() -> None:
    with pytest.raises(ValueError, match=r"Topic\.name"):
        Topic("plant//state", "traction_msgs/msg/DriveTrainState")
    with pytest.raises(ValueError, match=r"Topic\.type_name"):
        Topic("plant/state", "DriveTrainState")


def test_groups() -> None:
    assert RECORDER_STATUS not in RECORDED_TOPICS and len(RECORDED_TOPICS) == len(TOPICS) - 1
    assert set(PLANT_TOPICS) < set(CONTROL_TOPICS)
    assert TORQUE_COMMAND in CONTROL_TOPICS and TORQUE_COMMAND not in PLANT_TOPICS


@pytest.mark.ros
@pytest.mark.parametrize("topic", TOPICS, ids=lambda t: t.name)
def test_every_type_is_installed_and_in_the_readme(topic: Topic, repo_root: Path) -> None:
    pkg, kind, name = topic.type_name.split("/")
    assert hasattr(importlib.import_module(f"{pkg}.{kind}"), name)
    readme = (repo_root / "README.md").read_text()
    table = readme[readme.index("## Topic contract") :]
    row = next((line for line in table.splitlines() if line.startswith(f"| `{topic.name}`")), None)
    assert row is not None, f"{topic.name} missing from the README's topic contract"
    assert f"{pkg}/{name}" in row
