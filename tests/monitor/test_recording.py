"""What the recorder decides without ROS (traction_monitor.recording): settings, topics, QoS, time source."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from traction_contract.errors import BagError, ParameterError
from traction_monitor.bag import inspect_bag
from traction_monitor.recording import (
    DEFAULT_EXCLUDE,
    LogClock,
    Offer,
    RecorderSettings,
    Recording,
    RecordingPlan,
    TimeSource,
    header_stamped,
    reader_profile,
)
from traction_runtime.findings import Level

PARAMS: dict[str, Any] = {
    "output": "bags/x.mcap",
    "topics": [""],
    "exclude": list(DEFAULT_EXCLUDE),
    "time_source": "header",
    "discovery_period_s": 0.1,
    "chunk_size": 262144,
    "depth": 10000,
}


@pytest.mark.parametrize(
    ("over", "text"),
    [
        ({"time_source": "wall"}, "parameter time_source must be 'header' or 'receive', got 'wall'"),
        ({"discovery_period_s": 0.0}, "parameter discovery_period_s must be in [0.001, 60], got 0.0"),
        ({"chunk_size": 10}, "parameter chunk_size must be in [1024, 2**30] bytes, got 10"),
        ({"depth": 0}, "parameter depth must be in [1, 1000000], got 0"),
        ({"depth": "deep"}, "parameters discovery_period_s, chunk_size, depth must be numbers"),
        ({"output": ""}, "parameter output must be a file path, got ''"),
    ],
)
def test_bad_settings_name_the_parameter_and_value(over: dict[str, Any], text: str) -> None:
    with pytest.raises(ParameterError) as info:
        RecorderSettings.from_parameters({**PARAMS, **over})
    assert str(info.value).startswith(text)


def test_settings_from_parameters() -> None:
    s = RecorderSettings.from_parameters({**PARAMS, "topics": ["/a", ""], "time_source": "receive"})
    assert s.topics == ("/a",) and s.time_source is TimeSource.RECEIVE and s.exclude == DEFAULT_EXCLUDE


def test_the_reader_matches_every_offer() -> None:
    latched = Offer(reliable=True, transient_local=True, depth=1)
    control = Offer(reliable=True, transient_local=True, depth=10_000)
    volatile = Offer(reliable=True, transient_local=False, depth=10)
    best_effort = Offer(reliable=False, transient_local=False, depth=5)
    # a latched topic: transient local, so the last sample published before discovery reaches the bag
    assert reader_profile([latched], 100) == (p := reader_profile([latched], 100)) and p.transient_local
    assert p.reliable and p.depth == 100 and p.offered_depth == 1
    assert reader_profile([control, latched], 100).offered_depth == 10_000
    # one volatile publisher: a transient-local reader would not match it
    assert not reader_profile([latched, volatile], 100).transient_local
    # a best-effort publisher: a reliable reader would not match it (nothing recorded)
    p = reader_profile([volatile, best_effort], 100)
    assert not p.reliable and not p.transient_local
    # no publisher known yet: reliable, volatile, the offered depth not reported (0)
    assert reader_profile([], 100) == type(p)(True, False, 100, 0)


def test_header_stamped_types_are_logged_at_their_stamp() -> None:
    assert header_stamped(["std_msgs/Header", "uint64"], TimeSource.HEADER)
    assert header_stamped(["builtin_interfaces/Time"], TimeSource.HEADER)  # rosgraph_msgs/Clock
    assert not header_stamped(["std_msgs/Header"], TimeSource.RECEIVE)
    assert not header_stamped(["string", "std_msgs/Header"], TimeSource.HEADER)
    assert not header_stamped([], TimeSource.HEADER)


def test_the_plan_takes_new_topics_once_plant_state_last_and_refuses_mixed_types() -> None:
    plan = RecordingPlan(RecorderSettings.from_parameters(PARAMS))
    graph = {
        "/axle1/plant/state": ["traction_msgs/msg/DriveTrainState"],
        "/clock": ["rosgraph_msgs/msg/Clock"],
        "/rosout": ["rcl_interfaces/msg/Log"],
        "/mixed": ["std_msgs/msg/String", "std_msgs/msg/Int32"],
    }
    first = plan.new_topics(graph)
    assert [t for t, _, _ in first] == ["/clock", "/mixed", "/axle1/plant/state"]  # /rosout excluded
    assert first[1][1] is None and "several types" in first[1][2]
    assert plan.new_topics(graph) == []  # decided once
    graph["/axle1/drive/feedback"] = ["traction_msgs/msg/DriveFeedback"]
    assert plan.new_topics(graph) == [("/axle1/drive/feedback", "traction_msgs/msg/DriveFeedback", "")]
    only = RecordingPlan(RecorderSettings.from_parameters({**PARAMS, "topics": ["/clock", "/absent"]}))
    assert [t for t, _, _ in only.new_topics(graph)] == ["/clock"]  # the absent one waits for discovery


def test_a_recording_refuses_an_existing_file_and_finishes_a_readable_bag(tmp_path: Path) -> None:
    out = tmp_path / "r.mcap"
    rec = Recording(RecorderSettings.from_parameters({**PARAMS, "output": str(out)}))
    (f,) = rec.findings()
    assert (f.name, f.level, f.message, dict(f.values)) == ("recorder", Level.OK, str(out), {})
    rec.close()
    rec.close()  # idempotent
    assert inspect_bag(out)["message_count"] == 0 and rec.summary() == {"output": str(out), "counts": {}}
    with pytest.raises(BagError, match="already exists"):
        Recording(RecorderSettings.from_parameters({**PARAMS, "output": str(out)}))


def test_a_namespaced_recorder_takes_its_namespace_and_the_global_topics_only() -> None:
    plan = RecordingPlan(RecorderSettings.from_parameters(PARAMS, namespace="/axle1"))
    graph = {t: ["std_msgs/msg/String"] for t in ("/axle1/plant/state", "/axle2/plant/state", "/clock", "/diagnostics")}
    graph["/axle10/plant/state"] = ["std_msgs/msg/String"]  # whole segments: /axle10 is not under /axle1
    assert [t for t, _, _ in plan.new_topics(graph)] == ["/clock", "/diagnostics", "/axle1/plant/state"]
    everything = RecordingPlan(RecorderSettings.from_parameters(PARAMS, namespace="/"))
    assert len(everything.new_topics(graph)) == 5
    # an explicit list is what the user asked for, namespace or not
    listed = RecordingPlan(RecorderSettings.from_parameters({**PARAMS, "topics": ["/axle2/plant/state"]}, "/axle1"))
    assert [t for t, _, _ in listed.new_topics(graph)] == ["/axle2/plant/state"]


def test_a_topic_is_taken_once_it_has_a_publisher() -> None:
    plan = RecordingPlan(RecorderSettings.from_parameters(PARAMS))
    graph = {"/axle1/drive/info": ["traction_msgs/msg/DriveTrainInfo"]}
    assert plan.new_topics(graph, lambda _t: False) == []  # only the controller's subscription so far
    assert plan.new_topics(graph, lambda _t: True) == [("/axle1/drive/info", "traction_msgs/msg/DriveTrainInfo", "")]


def test_a_publisher_offering_less_gets_a_reader_that_matches_it() -> None:
    plan = RecordingPlan(RecorderSettings.from_parameters(PARAMS))
    latched = Offer(reliable=True, transient_local=True, depth=1)
    plan.subscribed("/x", reader_profile([latched], 100))
    assert plan.adapt("/x", [latched, latched]) is None  # a second latched publisher: still matched
    p = plan.adapt("/x", [latched, Offer(reliable=True, transient_local=False, depth=10)])
    assert p is not None and p.reliable and not p.transient_local
    plan.subscribed("/x", p)
    p = plan.adapt("/x", [latched, Offer(reliable=False, transient_local=False, depth=10)])
    assert p is not None and not p.reliable
    assert plan.adapt("/unknown", [latched]) is None


def test_the_bag_records_the_true_offered_depth() -> None:
    """Every channel said KEEP_LAST 10 (discovery reports depth 0, the fallback won)."""
    from traction_monitor.recording import offered_depth

    assert offered_depth("/axle1/drive/feedback", 0, True) == 10_000  # CONTROL_QOS
    assert offered_depth("/axle1/drive/info", 0, True) == 1  # LATCHED_QOS
    assert offered_depth("/chatter", 0, False) == 10 and offered_depth("/latched_thing", 0, True) == 1
    assert offered_depth("/axle1/drive/feedback", 50, True) == 50  # discovery's when it knows


def test_the_log_clock_keeps_one_time_base_per_bag() -> None:
    """The recorder's own status and transition events (no header) were logged at the wall clock among
    simulation-time messages ("18196 messages, 1797896370.710 s"): they go at the latest stamp written."""
    wall = 1_797_896_370_000_000_000
    clock = LogClock(TimeSource.HEADER)
    assert clock.log_time_ns(None, wall) is None  # before any stamped message: held
    assert clock.log_time_ns(2_000_000, wall + 1) == 2_000_000
    assert clock.held_log_time_ns == 0  # simulation time: the held ones go to the graph's start
    assert clock.log_time_ns(None, wall + 2) == 2_000_000
    assert clock.log_time_ns(1_000_000, wall + 3) == 1_000_000  # a late stamp keeps its own time
    assert clock.log_time_ns(None, wall + 4) == 2_000_000  # the latest, not the last
    receive = LogClock(TimeSource.RECEIVE)
    assert [receive.log_time_ns(s, wall + i) for i, s in enumerate((None, 5))] == [wall, wall + 1]


def test_a_message_stamped_before_the_first_step_is_never_logged_at_0_beside_wall_clock_stamps(
    tmp_path: Path,
) -> None:
    """A real-time bag of an external drive stamping with its wall clock said "1797894494.192 s (0.000 ..
    1797894494.192 s log time)": the estimator's start-up reduced_model, the first controller/status and
    diagnostics carry a zero stamp (no step yet) and were logged at 0. They are held until the time base is
    known: then logged at the first stamp on wall time, at 0 (the graph's start) on simulation time."""
    from rclpy.serialization import serialize_message
    from traction_msgs.msg import DriveFeedback, ReducedModel

    from traction_monitor.bag import BagWriter, read_messages

    wall = 1_797_894_494_192_000_000
    for first_stamp, held_at in ((wall, wall), (1_000_000, 0)):
        clock = LogClock(TimeSource.HEADER)
        bag_path = tmp_path / f"b{first_stamp}.mcap"
        bag = BagWriter(bag_path)
        bag.add_topic("/estimator/reduced_model", "traction_msgs/msg/ReducedModel")
        bag.add_topic("/drive/feedback", "traction_msgs/msg/DriveFeedback")

        def record(topic: str, msg: object, stamp_ns: int, bag: BagWriter = bag, clock: LogClock = clock) -> None:
            t = clock.log_time_ns(stamp_ns, wall)
            if t is None:
                bag.hold(topic, bytes(serialize_message(msg)))
                return
            if bag.held:
                bag.release(clock.held_log_time_ns)
            bag.write(topic, bytes(serialize_message(msg)), t)

        record("/estimator/reduced_model", ReducedModel(), 0)
        assert bag.counts["/estimator/reduced_model"] == 1 and bag.held  # counted (a supervisor drains on it)
        for k in range(3):
            fb = DriveFeedback(step=k)
            record("/drive/feedback", fb, first_stamp + k * 1_000_000)
        record("/estimator/reduced_model", ReducedModel(), 0)  # a zero stamp later: the latest on wall time
        bag.close()
        info = inspect_bag(bag_path)
        assert info["message_count"] == 5
        got = sorted(m.log_time_ns for m in read_messages(bag_path))
        later = first_stamp + 2_000_000 if first_stamp == wall else 0
        assert got == sorted([held_at, first_stamp, first_stamp + 1_000_000, first_stamp + 2_000_000, later])
    # nothing stamped after 0 ever came: the held messages are written at close, at 0
    only = BagWriter(tmp_path / "only.mcap")
    only.add_topic("/estimator/reduced_model", "traction_msgs/msg/ReducedModel")
    only.hold("/estimator/reduced_model", bytes(serialize_message(ReducedModel())))
    only.close()
    assert inspect_bag(tmp_path / "only.mcap")["message_count"] == 1
