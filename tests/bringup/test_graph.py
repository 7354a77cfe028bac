"""Graph files: the shipped ones, validation that names the file, key and reason,
the composed host, and ``traction run --graph`` refusing what it cannot drive."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from traction_bringup.graph import GraphFileError, graph_dir, list_graphs, load_graph

EXE = str(Path(sys.executable).parent / "traction")


def test_the_shipped_graph_files_load_and_describe_the_shapes() -> None:
    names = [n for n, _ in list_graphs()]
    assert names == [
        "control_unit",
        "embedded",
        "onboard",
        "onboard_split",
        "one_per_node",
        "vehicle_embedded",
        "vehicle_group_embedded",
        "vehicle_group_onboard",
        "vehicle_onboard",
    ]
    # an external drive's control unit: the controller alone on the command's path, the estimator below it,
    # diagnostics (the monitor on the virtual sensors) lowest
    unit = load_graph("control_unit")
    assert {p.name: [n.kind for n in p.nodes] for p in unit.processes} == {
        "control_unit": ["controller"],
        "virtual_sensors": ["estimator"],
        "diagnostics": ["monitor", "recorder"],
    }
    assert [p.nice for p in unit.processes] == [0, 5, 10]
    assert [p.slice_us for p in unit.processes] == [400, 0, 0]  # the controller preempts the niced ones
    assert unit.external_drive and not load_graph("onboard").external_drive
    assert set(unit.single_axle()) == {"estimator", "controller", "monitor", "recorder"}
    onboard = load_graph("onboard")
    shape = {p.name: [n.kind for n in p.nodes] for p in onboard.processes}
    assert shape == {
        "drive": ["plant"],
        "control_unit": ["controller", "estimator"],  # the controller's feedback reader served first
        "diagnostics": ["monitor", "recorder"],
    }
    assert onboard.processes[2].nice == 10 and onboard.processes[0].nice == 0
    # a slow monitor must not hold up the lossless recorder (whose full queue would block the writers)
    assert [p.executor for p in onboard.processes] == ["shared", "shared", "per_node"]
    assert set(onboard.single_axle()) == {"plant", "estimator", "controller", "monitor", "recorder"}
    assert [p.in_run for p in load_graph("embedded").processes] == [True]
    assert len(load_graph("one_per_node").processes) == 5
    split = load_graph(graph_dir() / "onboard_split.yaml")
    assert {n.namespace for _, n in split.nodes() if n.kind == "plant"} == {"/axle1", "/axle2"}
    with pytest.raises(GraphFileError, match=r"onboard_split.yaml: traction run drives one axle .* two plant nodes"):
        split.single_axle()


def test_a_vehicle_graph_expands_to_every_axle_of_the_vehicle() -> None:
    """per_axle processes once per axle (their nodes in /axle<i>), per_axle nodes of a shared process once per
    axle; one vehicle node (the plant) and one recorder; a vehicle graph is no one-axle graph and back."""
    onboard = load_graph("vehicle_onboard").for_vehicle(6)
    shape = {p.name: [n.label for n in p.nodes] for p in onboard.processes}
    assert list(shape) == ["drive"] + [f"control_unit_axle{i}" for i in range(1, 7)] + ["diagnostics"]
    assert shape["drive"] == ["plant"] and shape["control_unit_axle5"] == ["axle5/controller", "axle5/estimator"]
    assert shape["diagnostics"] == [f"axle{i}/monitor" for i in range(1, 7)] + ["recorder"]
    assert onboard.processes[-1].nice == 10 and not onboard.external_drive
    embedded = load_graph("vehicle_embedded").for_vehicle(4)
    labels = [n.label for _, n in embedded.nodes()]
    assert len(labels) == 2 + 3 * 4 and labels[-1] == "plant" and embedded.processes[0].in_run
    with pytest.raises(
        GraphFileError, match=r"vehicle_onboard.yaml: a vehicle graph .* runs a scenario with a vehicle"
    ):
        load_graph("vehicle_onboard").single_axle()
    with pytest.raises(GraphFileError, match=r"onboard.yaml: a scenario with a vehicle needs a vehicle graph"):
        load_graph("onboard").for_vehicle(4)


def test_a_group_graph_expands_to_a_controller_per_inverter_and_a_monitor_per_axle() -> None:
    """Group axle control: per_group processes and nodes once per inverter group in /group<g>; each axle's
    monitor on its drive-train state; no estimator. A group graph refuses an individually controlled vehicle
    and an individual graph a group-controlled one, naming the graphs to use."""
    onboard = load_graph("vehicle_group_onboard").for_vehicle(6, 3)
    shape = {p.name: [n.label for n in p.nodes] for p in onboard.processes}
    assert list(shape) == ["drive", "control_unit_group1", "control_unit_group2", "control_unit_group3", "diagnostics"]
    assert shape["control_unit_group2"] == ["group2/controller"]
    assert shape["diagnostics"] == [f"axle{i}/monitor" for i in range(1, 7)] + ["recorder"]
    monitors = [n for _, n in onboard.nodes() if n.kind == "monitor"]
    assert {n.parameters["source"] for n in monitors} == {"plant"}
    embedded = load_graph("vehicle_group_embedded").for_vehicle(6, 3)
    assert sorted(n.label for _, n in embedded.nodes() if n.kind == "controller") == [
        "group1/controller",
        "group2/controller",
        "group3/controller",
    ]
    assert not any(n.kind == "estimator" for _, n in embedded.nodes())
    with pytest.raises(
        GraphFileError,
        match=r"vehicle_onboard.yaml: a graph for individual axle control, and the "
        r"vehicle has group axle control: use vehicle_group_embedded, vehicle_group_onboard",
    ):
        load_graph("vehicle_onboard").for_vehicle(6, 3)


@pytest.mark.parametrize(
    ("nodes", "message"),
    [
        (
            ["recorder", {"node": "monitor", "per_axle": True}, {"node": "controller", "per_axle": True}, "vehicle"],
            r"needs one estimator node in /axle1, got 0",
        ),
        (["recorder", "vehicle", "vehicle", {"node": "estimator", "per_axle": True}], r"node plant is named twice"),
        (
            [
                "recorder",
                {"node": "monitor", "name": "overview"},
                {"node": "monitor", "per_axle": True},
                {"node": "estimator", "per_axle": True},
                {"node": "controller", "per_axle": True},
                "vehicle",
            ],
            r"nodes a vehicle run does not drive: monitor in /",
        ),
        ([{"node": "monitor", "per_axle": "yes"}], r"nodes\[0\].per_axle must be true or false, got 'yes'"),
        ([{"node": "monitor", "per_axle": True, "namespace": "/axle9"}], r"a per_axle or per_group node is placed"),
        ([{"node": "monitor", "per_axle": True, "per_group": True}], r"per_axle and per_group exclude each other"),
        (
            ["recorder", {"node": "monitor", "per_axle": True}, {"node": "controller", "per_group": True}, "vehicle"],
            r"a graph for group axle control, and the vehicle has individual axle control: use vehicle_embedded",
        ),
    ],
    ids=[
        "missing-kind",
        "two-vehicles",
        "a-monitor-of-no-axle",
        "per-axle-not-bool",
        "per-axle-namespace",
        "both-repeats",
        "group-graph-individual-vehicle",
    ],
)
def test_a_vehicle_graph_that_cannot_drive_the_vehicle_is_refused_by_name(
    tmp_path: Path, nodes: list[object], message: str
) -> None:
    path = _graph(tmp_path, {"schema_version": 1, "name": "v", "processes": [{"name": "a", "nodes": nodes}]})
    with pytest.raises(GraphFileError, match=message):
        load_graph(path).for_vehicle(4)


def _graph(tmp_path: Path, data: object) -> Path:
    path = tmp_path / "g.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


GOOD = {"schema_version": 1, "name": "g", "processes": [{"name": "a", "nodes": ["plant"]}]}


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"procs": []}, r"g.yaml: unknown key\(s\) procs; allowed: description, name, processes, schema_version"),
        ({"processes": [{"name": "a", "nodes": []}]}, r"g.yaml: process a: nodes must list at least one node"),
        ({"processes": [{"name": "a", "nodes": ["plant"], "prio": 1}]}, r"processes\[0\]: unknown key\(s\) prio"),
        (
            {"processes": [{"name": "a", "nodes": ["plant"]}, {"name": "b", "nodes": ["estimator", "plant"]}]},
            r"g.yaml: node plant is named twice in the run's namespace \(processes a and b\)",
        ),
        (
            {"processes": [{"name": "a", "nodes": ["plant"]}, {"name": "a", "nodes": ["estimator"]}]},
            r"process a is named twice",
        ),
        (
            {"processes": [{"name": "a", "nodes": ["drive"]}]},
            r"process a.nodes\[0\].node must be one of plant, .*got 'drive'",
        ),
        (
            {"processes": [{"name": "a", "nodes": [{"node": "plant", "colour": 1}]}]},
            r"nodes\[0\]: unknown key\(s\) colour",
        ),
        (
            {"processes": [{"name": "a", "nice": -5, "nodes": ["plant"]}]},
            r"process a.nice must be an integer in 0..19, got -5",
        ),
        ({"processes": [{"name": "a", "cpu_affinity": "0", "nodes": ["plant"]}]}, r"cpu_affinity must be a list"),
        (
            {"processes": [{"name": "a", "policy": "fifo", "nodes": ["plant"]}]},
            r"process a.policy must be one of normal, idle, got 'fifo'",
        ),
        (
            {"processes": [{"name": "a", "in_run": True, "policy": "idle", "nodes": ["plant"]}]},
            r"process a: an in_run process keeps the run's scheduling \(policy, slice_us\)",
        ),
        (
            {"processes": [{"name": "a", "slice_us": 50, "nodes": ["plant"]}]},
            r"process a.slice_us must be 0 or an integer in 100..100000 \(us\), got 50",
        ),
        (
            {"processes": [{"name": "a", "slice_us": 100, "policy": "idle", "nodes": ["plant"]}]},
            r"process a: slice_us is for policy normal, not idle",
        ),
        (
            {"processes": [{"name": "a", "in_run": True, "slice_us": 100, "nodes": ["plant"]}]},
            r"process a: an in_run process keeps the run's scheduling \(policy, slice_us\)",
        ),
        ({"schema_version": 2}, r"schema_version must be 1, got 2"),
        (
            {"processes": [{"name": "a", "executor": "pool", "nodes": ["plant"]}]},
            r"process a.executor must be one of shared, per_node, got 'pool'",
        ),
        (
            {"processes": [{"name": "a", "nodes": [{"node": "plant", "parameter_file": "nope.yaml"}]}]},
            r"parameter_file 'nope.yaml': no file",
        ),
    ],
)
def test_a_bad_graph_file_is_refused_naming_the_file_key_and_reason(
    tmp_path: Path, change: dict[str, object], message: str
) -> None:
    with pytest.raises(GraphFileError, match=message):
        load_graph(_graph(tmp_path, {**GOOD, **change}))


def test_an_unknown_graph_name_lists_the_shipped_ones() -> None:
    with pytest.raises(
        GraphFileError,
        match=r"no graph file 'onbaord': no file .* \(built-in: control_unit, embedded, onboard, onboard_split",
    ):
        load_graph("onbaord")


def test_traction_graphs_lists_and_checks_and_run_refuses_a_graph_it_cannot_drive(tmp_path: Path) -> None:
    listed = subprocess.run([EXE, "graphs"], capture_output=True, text=True, timeout=60, check=False)
    assert listed.returncode == 0 and "onboard " in listed.stdout and "one_per_node" in listed.stdout
    ok = subprocess.run([EXE, "graphs", "onboard"], capture_output=True, text=True, timeout=60, check=False)
    assert ok.returncode == 0 and "ok" in ok.stdout and "control_unit" in ok.stdout
    bad = _graph(tmp_path, {**GOOD, "processes": [{"name": "a", "nodes": []}]})
    res = subprocess.run([EXE, "graphs", str(bad)], capture_output=True, text=True, timeout=60, check=False)
    assert res.returncode == 2 and "process a: nodes must list at least one node" in res.stderr
    for graph, why in (("onboard_split", "two plant nodes"), (str(_graph(tmp_path, GOOD)), "missing: controller")):
        res = subprocess.run(
            [EXE, "run", "fig3_5_slip_levels", "--graph", graph, "--out", str(tmp_path / "x.mcap")],
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        )
        assert res.returncode == 2 and why in res.stderr, res.stderr
        assert not (tmp_path / "x.mcap").exists()
    # --duration is an external drive's: a simulated run lasts its scenario
    res = subprocess.run(
        [EXE, "run", "fig3_5_slip_levels", "--duration", "5", "--out", str(tmp_path / "x.mcap")],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert res.returncode == 2 and "--duration 5: for a graph without a plant" in res.stderr, res.stderr
    res = subprocess.run(
        [EXE, "run", "fig3_5_slip_levels", "--graph", "control_unit", "--duration", "-1"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert res.returncode == 2 and "--duration must be > 0 s, got -1" in res.stderr, res.stderr
    assert not (tmp_path / "x.mcap").exists()


@pytest.mark.slow
def test_a_host_applies_its_scheduling_and_refuses_a_missing_cpu() -> None:
    import os

    from traction_bringup.host import apply_scheduling

    script = (
        "import os; from traction_bringup.host import apply_scheduling; apply_scheduling(7, [0]); "
        "print(os.nice(0), sorted(os.sched_getaffinity(0)))"
    )
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60, check=False)
    assert res.returncode == 0 and res.stdout.split() == [str(os.nice(0) + 7), "[0]"], res.stderr
    with pytest.raises(GraphFileError, match=r"cpu_affinity \[4096\]: CPU\(s\) \[4096\] not available here"):
        apply_scheduling(0, [4096])
    # SCHED_IDLE (no privilege needed), inherited by the threads started after it (the middleware's)
    script = (
        "import os, threading; from traction_bringup.host import apply_scheduling; apply_scheduling(0, [], 'idle'); "
        "t = threading.Thread(target=lambda: print(os.sched_getscheduler(0) == os.SCHED_IDLE, "
        "os.sched_getscheduler(threading.get_native_id()) == os.SCHED_IDLE)); t.start(); t.join()"
    )
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60, check=False)
    assert res.returncode == 0 and res.stdout.split() == ["True", "True"], res.stderr


@pytest.mark.slow
def test_a_host_asks_for_its_slice_keeping_its_nice_and_its_threads_and_children_inherit_it() -> None:
    """``slice_us``: sched_setattr's runtime under SCHED_OTHER, read back from the kernel's own ``se.slice``
    (``/proc/<tid>/sched``) of the thread, of a thread started after and of a child process."""
    import os

    from traction_bringup.host import own_slice_ns, set_own_slice

    default = own_slice_ns()
    assert default is not None and default > 100_000, "this kernel shows no EEVDF slice"
    script = (
        "import os, subprocess, sys, threading; from traction_bringup.host import apply_scheduling, own_slice_ns\n"
        "apply_scheduling(3, [], slice_us=250); seen = []\n"
        "t = threading.Thread(target=lambda: seen.append(own_slice_ns())); t.start(); t.join()\n"
        "child = subprocess.run(['grep', 'se.slice', '/proc/self/sched'], capture_output=True, text=True).stdout\n"
        "print(own_slice_ns(), seen[0], child.split(':')[1].strip(), os.nice(0))"
    )
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60, check=False)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["250000", "250000", "250000", str(os.nice(0) + 3)]
    assert own_slice_ns() == default  # the test's own process untouched
    for bad in (99, 100_001):
        with pytest.raises(GraphFileError, match=rf"slice_us {bad}: the kernel takes 100..100000 us"):
            set_own_slice(bad)


def test_the_host_spec_carries_each_process_scheduling_from_the_graph_file(tmp_path: Path) -> None:
    """What ``traction run`` writes for a host (``write_spec``) is what the host applies: the control unit's
    slice, the niced processes' nice values, their executors."""
    from traction_bringup.host import write_spec

    specs = {
        p.name: json.loads(write_spec(tmp_path / f"{p.name}.json", p, {}, {}, "/axle1", realtime=True).read_text())
        for p in load_graph("control_unit").processes
    }
    got = {n: (s["nice"], s["slice_us"], s["policy"], s["executor"], s["realtime"]) for n, s in specs.items()}
    assert got == {
        "control_unit": (0, load_graph("control_unit").processes[0].slice_us, "normal", "shared", True),
        "virtual_sensors": (5, 0, "normal", "shared", True),
        "diagnostics": (10, 0, "normal", "per_node", True),
    }
    assert got["control_unit"][1] >= 100
    assert [n["namespace"] for n in specs["diagnostics"]["nodes"]] == ["/axle1", "/axle1"]


@pytest.mark.slow
def test_sliced_runs_a_command_at_its_slice_and_refuses_a_bad_one_running_nothing(tmp_path: Path) -> None:
    """``python -m traction_bringup.sliced US CMD``: the deployment's way to give a drive of one's own the
    control unit's short slice (``chrt`` cannot before util-linux 2.41)."""
    run = [sys.executable, "-m", "traction_bringup.sliced"]
    res = subprocess.run(
        [*run, "150", "grep", "se.slice", "/proc/self/sched"], capture_output=True, text=True, timeout=60, check=False
    )
    assert res.returncode == 0 and res.stdout.split(":")[1].strip() == "150000", res.stderr
    marker = tmp_path / "ran"
    res = subprocess.run([*run, "20", "touch", str(marker)], capture_output=True, text=True, timeout=60, check=False)
    assert res.returncode == 2 and "slice_us 20: the kernel takes 100..100000 us" in res.stderr
    res = subprocess.run([*run, "150", "no-such-drive-cmd"], capture_output=True, text=True, timeout=60, check=False)
    assert res.returncode == 2 and "command 'no-such-drive-cmd' not found" in res.stderr
    assert not marker.exists()


@pytest.mark.slow
@pytest.mark.parametrize(
    ("own_session", "realtime"),
    [(True, True), (True, False), (False, True)],
    ids=["session-leader-realtime", "session-leader-lockstep", "in-the-callers-session"],
)
def test_a_niced_real_time_host_that_leads_its_session_renices_its_autogroup(own_session: bool, realtime: bool) -> None:
    """With autogroups the kernel shares the CPU between sessions first: a graph's process leads a session of
    its own, where its nice value alone weighs against nothing. In a real-time run such a host renices its
    autogroup by its nice too; in lockstep it does not, nor does a process in its caller's session."""
    import os

    from traction_bringup.host import AUTOGROUP

    script = (
        "import os; from traction_bringup.host import apply_scheduling, autogroup_nice\n"
        f"before = autogroup_nice(); apply_scheduling(4, [], realtime={realtime}); "
        "print(before, autogroup_nice(), os.nice(0))"
    )
    res = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
        start_new_session=own_session,
    )
    assert res.returncode == 0, res.stderr
    before, after, nice = res.stdout.split()
    assert int(nice) == os.nice(0) + 4
    if not AUTOGROUP.exists():  # no autogroups here: nothing to renice, and nothing was tried
        assert before == after == "None"
        return
    if before == "None":  # in init's default autogroup (the kernel shows an empty file): left there, alone
        assert not own_session and after == "None", res.stdout
        return
    expected = min(19, int(before) + 4) if own_session and realtime else int(before)
    assert int(after) == expected, res.stdout


@pytest.mark.parametrize(
    ("shown", "leader", "expected"),
    [
        ("/autogroup-41 nice 3\n", True, "7"),
        ("/autogroup-41 nice 17\n", True, "19"),
        ("", True, ""),  # init's default autogroup: the kernel shows nothing and refuses a nice
        ("/autogroup-41 nice 3\n", False, "/autogroup-41 nice 3\n"),
    ],
    ids=["leader", "leader-clamped-at-19", "default-autogroup", "not-the-leader"],
)
def test_the_autogroup_renice_reads_the_kernels_line_and_leaves_what_it_may_not_touch(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, shown: str, leader: bool, expected: str
) -> None:
    """The parse of ``/proc/self/autogroup`` on a stand-in file: a session leader's group gets its nice raised
    (at most to 19); an empty file (a process outside any autogroup, as a CI runner under init is) and a
    process that does not lead its session leave the file as it was."""
    import os

    from traction_bringup import host

    stand_in = tmp_path / "autogroup"
    stand_in.write_text(shown)
    monkeypatch.setattr(host, "AUTOGROUP", stand_in)
    monkeypatch.setattr(host.os, "getsid", lambda _pid: os.getpid() if leader else os.getpid() + 1)
    assert host.renice_own_autogroup(4) is (leader and bool(shown))
    assert stand_in.read_text() == expected


@pytest.mark.ros
@pytest.mark.parametrize("per_node", [True, False])
def test_a_node_blocked_in_a_callback_holds_up_its_neighbour_only_on_a_shared_executor(per_node: bool) -> None:
    """``executor: per_node`` (the onboard diagnostics process): node A blocks in a timer callback until node B
    has ticked five times (at most 2 s). On per-node executors B ticks and frees A; on one shared executor B
    cannot tick while A holds the only thread, and A's wait runs out."""
    import threading
    import time

    import rclpy
    from rclpy.context import Context

    from traction_runtime.spin import _Spinner

    ctx = Context()
    rclpy.init(context=ctx)
    a, b = rclpy.create_node("blocked", context=ctx), rclpy.create_node("neighbour", context=ctx)
    release, ticks = threading.Event(), [0]
    freed: list[bool] = []

    def blocked() -> None:
        if not freed:
            freed.append(release.wait(timeout=2.0))

    def tick() -> None:
        ticks[0] += 1
        if ticks[0] >= 5:
            release.set()

    a.create_timer(0.01, blocked)
    b.create_timer(0.01, tick)
    spinner = _Spinner([a, b], per_node=per_node)  # type: ignore[list-item]
    try:
        deadline = time.monotonic() + 30.0
        while not freed and time.monotonic() < deadline:
            spinner.spin(0.05)
        assert freed == [per_node]  # per node: freed by the neighbour; shared: timed out
    finally:
        spinner.halt()
        a.destroy_node()
        b.destroy_node()
        rclpy.try_shutdown(context=ctx)
