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
    VEHICLE_TOPICS,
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
@pytest.mark.parametrize("topic", TOPICS + VEHICLE_TOPICS, ids=lambda t: t.name)
def test_every_type_is_installed_and_in_the_readme(topic: Topic, repo_root: Path) -> None:
    pkg, kind, name = topic.type_name.split("/")
    assert hasattr(importlib.import_module(f"{pkg}.{kind}"), name)
    readme = (repo_root / "README.md").read_text()
    table = readme[readme.index("## Topic contract") :]
    row = next((line for line in table.splitlines() if line.startswith(f"| `{topic.name}`")), None)
    assert row is not None, f"{topic.name} missing from the README's topic contract"
    assert f"{pkg}/{name}" in row


def test_the_cores_reports_carry_the_message_field_names_and_codes() -> None:
    """The dataclasses the converters turn into messages field by field, and the codes they carry."""
    import dataclasses

    from traction_msgs.msg import ControllerStatus, Histogram

    from traction_contract import convert
    from traction_controller.schemes import REGISTRY
    from traction_controller.session import StatusReport
    from traction_monitor.session import HistogramData

    for report, msg in ((StatusReport, ControllerStatus), (HistogramData, Histogram)):
        fields = {f.name for f in dataclasses.fields(report)}
        assert fields == set(msg.get_fields_and_field_types()) - {"header"}, report.__name__
    # every runtime scheme's code is its message constant, and every SCHEME_* constant has its scheme
    constants = {k: getattr(ControllerStatus, k) for k in dir(ControllerStatus) if k.startswith("SCHEME_")}
    runtime = {e.status_constant: e.status_code for e in REGISTRY.values() if e.runtime}
    assert runtime == constants and len(constants) == 5
    assert len(set(runtime.values())) == len(runtime)  # no code twice
    h = convert.histogram(HistogramData("q", "1", [0.0, 1.0], [3.0], 3), convert.stamp(1_500_000_001))
    assert (h.header.stamp.sec, h.header.stamp.nanosec, h.counts.tolist(), h.events) == (1, 500_000_001, [3.0], 3)


def test_stamps_and_message_classes_are_exact_and_well_errored() -> None:
    from traction_contract import UnknownMessageTypeError, convert, message_class

    t = convert.stamp(9_001_000_000)
    assert (t.sec, t.nanosec) == (9, 1_000_000)
    with pytest.raises(ValueError, match="a stamp must be >= 0 ns, got -1"):
        convert.stamp(-1)
    assert message_class("traction_msgs/msg/DriveFeedback").__name__ == "DriveFeedback"
    assert message_class("std_msgs/Header").__name__ == "Header"
    with pytest.raises(UnknownMessageTypeError, match="message type nope_msgs/msg/X is not installed"):
        message_class("nope_msgs/msg/X")
    with pytest.raises(UnknownMessageTypeError, match="is not pkg/msg/Type"):
        message_class("a/b/c/d")


def test_the_watch_names_every_scheme_and_state_the_message_defines() -> None:
    from traction_msgs.msg import ControllerStatus

    from traction_bringup.watch import RECOMMENDATIONS, STATES
    from traction_controller.schemes import by_status_code

    schemes = {getattr(ControllerStatus, n): n for n in dir(ControllerStatus) if n.startswith("SCHEME_")}
    assert all(by_status_code(code) is not None for code in schemes)  # the watch titles each from the registry
    for prefix, names in (("STATE_", STATES), ("RECOMMENDATION_", RECOMMENDATIONS)):
        codes = {getattr(ControllerStatus, n) for n in dir(ControllerStatus) if n.startswith(prefix)}
        assert codes == set(names), prefix


def test_the_drives_reused_messages_equal_freshly_built_ones_every_step() -> None:
    """``DriveMessages`` (filled in place each step) against the one-message converters, field by field (the
    generated ``__eq__``), over steps of a real simulation: a field left unfilled, stale or misordered fails."""
    import numpy as np
    from std_msgs.msg import Header

    from tests._support.plant import plant_config
    from traction_contract import convert
    from traction_plant.simulation import Simulator
    from traction_runtime.timebase import step_to_ns

    cfg = plant_config()
    sim = Simulator(cfg)
    msgs = convert.DriveMessages(len(cfg.drivetrain.inertia_names), len(cfg.drivetrain.shaft_names))
    held = (msgs.speed, msgs.feedback, msgs.state, msgs.clock)
    for k in range(300):
        sim.advance(2000.0 + 300.0 * np.sin(0.05 * k))
        out, ns = sim.outputs(), step_to_ns(sim.step_index, cfg.dt_s)
        msgs.fill(out, ns)
        header = Header(stamp=convert.stamp(ns))
        assert msgs.speed == convert.vehicle_speed(out, header)
        assert msgs.feedback == convert.drive_feedback(out, header)
        assert msgs.state == convert.drive_train_state(out, header)
        assert msgs.clock == convert.clock(convert.stamp(ns))
    # the field table against the message's own definition: every scalar after the arrays, none left out
    fields = list(msgs.state.get_fields_and_field_types())
    assert list(convert.STATE_SCALARS) == fields[fields.index("shaft_torques_nm") + 1 :]
    assert all(getattr(msgs.state, f) == getattr(out, f) for f in convert.STATE_SCALARS)
    assert (msgs.speed, msgs.feedback, msgs.state, msgs.clock) == held and msgs.state.step == 300
    assert list(msgs.state.inertia_speeds_rad_s) == out.inertia_speeds_rad_s.tolist()  # the last step's, exactly
    with pytest.raises(ValueError, match=r"a stamp must be >= 0 ns, got -1"):
        msgs.fill(out, -1)
    n, m = len(out.inertia_speeds_rad_s), len(out.shaft_torques_nm)
    with pytest.raises(ValueError, match=rf"plant/state: \({n},\) inertia speeds and \({m},\) shaft torques, the"):
        convert.DriveMessages(n - 1, m).fill(out, 0)
