"""One authorised command source, over DDS with real processes.

The drive accepts ``drive/torque_command`` from one publisher only: a second commander stops a
lockstep run with an error that names both publishers (summary, exit code, ``/diagnostics`` in the
bag); a second lockstep plant on the domain refuses to start and names the first; a second drive on
``drive/feedback`` latches the controller's FAULT.
"""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from traction_bringup.processes import NodeProcess, spin_until

pytestmark = pytest.mark.ros
EXE = str(Path(sys.executable).parent / "traction")


def _diagnostics_errors(bag: Path) -> list[str]:
    """Messages of every ERROR status in the bag's ``/diagnostics`` (read with rosbags)."""
    from rosbags.highlevel import AnyReader

    out = []
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/diagnostics"]
        for conn, _t, raw in reader.messages(connections=conns):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            for st in msg.status:
                if st.level == 2:
                    out.append(st.message)
    return out


@pytest.mark.parametrize("shape", ["--single-process", "--processes"])
def test_a_second_commander_stops_the_lockstep_run(tmp_path: Path, ros_env: dict[str, str], shape: str) -> None:
    bag = tmp_path / "run.mcap"
    with NodeProcess("tests.bringup.intruder", ["--ros-args", "-r", "__ns:=/axle1"], env=ros_env) as rogue:
        time.sleep(1.0)
        rogue.check_alive()
        res = subprocess.run(
            [EXE, "run", "fig3_5_slip_levels", shape, "--namespace", "/axle1", "--out", str(bag), "--json"],
            capture_output=True,
            text=True,
            timeout=600,
            env=ros_env,
            check=False,
        )
    assert res.returncode == 2, res.stderr[-3000:]
    s: dict[str, Any] = json.loads(res.stdout.splitlines()[-1])
    assert s["status"] == "failed"
    assert "command authority" in s["error"]
    assert "/axle1/drive/torque_command has 2 publishers" in s["error"]
    assert "/axle1/controller" in s["error"] and "/intruder" in s["error"]  # every publisher named
    assert "command authority" in res.stderr
    # the bag is finished and holds the drive's ERROR naming both publishers
    errors = _diagnostics_errors(bag)
    assert any("/axle1/controller" in e and "/axle1/intruder" in e for e in errors), errors
    # far fewer commands than a full run: the run stopped (18 002 commands for 9 001 steps before the fix)
    assert s["simulated_s"] < 9.0


@pytest.mark.serial
def test_a_second_lockstep_plant_on_the_domain_refuses_to_start(tmp_path: Path, ros_env: dict[str, str]) -> None:
    a = tmp_path / "a.mcap"
    # a lockstep run of 13 001 steps (some 15 s here), so that it still runs while the second one starts
    args = ["run", "fig6_9_active_passive", "--single-process", "--namespace", "/axle1", "--out", str(a)]
    first = subprocess.Popen(
        [EXE, *args, "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ros_env,
    )
    try:
        deadline = time.monotonic() + 120
        while not (a.exists() and a.stat().st_size > 300_000):
            assert first.poll() is None and time.monotonic() < deadline, first.communicate()[1][-2000:]
            time.sleep(0.05)
        b = tmp_path / "b.mcap"
        res = subprocess.run(
            [EXE, "run", "fig3_5_slip_levels", "--single-process", "--namespace", "/axle2", "--out", str(b), "--json"],
            capture_output=True,
            text=True,
            timeout=600,
            env=ros_env,
            check=False,
        )
    finally:
        first.send_signal(2)
        _out, first_err = first.communicate(timeout=120)
    assert res.returncode == 2, res.stderr[-3000:] + "\n--- the first run ---\n" + first_err[-3000:]
    s = json.loads(res.stdout.splitlines()[-1])
    assert "refusing to start: another /clock publisher" in s["error"] and "/axle1/plant" in s["error"]
    # it published nothing: its step 0 carried a /clock at t = 0 into the first run's graph, a jump back in
    # time (the first run's bag held one /clock more than its steps)
    assert s["messages_recorded_per_topic"].get("/axle2/plant/state", 0) == 0
    assert s["messages_published_per_topic"].get("/clock", 0) == 0
    assert first.returncode == 130, first_err[-3000:]  # the first run went on until interrupted
    first_summary = json.loads(_out.splitlines()[-1])
    from rosbags.highlevel import AnyReader

    with AnyReader([a]) as reader:
        conns = [c for c in reader.connections if c.topic == "/clock"]
        clocks: list[Any] = [reader.deserialize(raw, c.msgtype) for c, _t, raw in reader.messages(connections=conns)]
    times = [m.clock.sec * 10**9 + m.clock.nanosec for m in clocks]
    assert len(times) == first_summary["messages_published_per_topic"]["/clock"]  # exactly its own steps
    assert all(later > earlier for earlier, later in itertools.pairwise(times)), "the first run's time went back"


def test_a_second_drive_on_feedback_latches_controller_fault(ros_node: Any, ros_env: dict[str, str]) -> None:
    from traction_msgs.msg import ControllerStatus

    from traction_contract import LATCHED_QOS

    status: list[Any] = []
    ros_node.create_subscription(ControllerStatus, "/controller/status", status.append, LATCHED_QOS)
    with (
        NodeProcess("traction_controller.node", ["--ros-args"], env=ros_env, name="controller") as ctrl,
        NodeProcess(
            "tests.bringup.intruder",
            ["--ros-args", "-p", "feedback:=true", "-r", "__node:=drive_a"],
            env=ros_env,
            name="drive_a",
        ),
        NodeProcess(
            "tests.bringup.intruder",
            ["--ros-args", "-p", "feedback:=true", "-r", "__node:=drive_b"],
            env=ros_env,
            name="drive_b",
        ),
    ):
        spin_until(
            ros_node,
            lambda: any(m.state == ControllerStatus.STATE_FAULT for m in status),
            60.0,
            "controller FAULT",
            [ctrl],
        )
        # FAULT at once; the cause names both drives once discovery knows their nodes
        spin_until(
            ros_node,
            lambda: "/drive_a" in status[-1].transition_cause and "/drive_b" in status[-1].transition_cause,
            20.0,
            "the cause naming both drives",
            [ctrl],
        )
        ctrl.check_alive()
    first = next(i for i, m in enumerate(status) if m.state == ControllerStatus.STATE_FAULT)
    assert all(m.state == ControllerStatus.STATE_FAULT for m in status[first:])  # latched
    assert status[-1].transition_cause.startswith("feedback authority: /drive/feedback has 2 publishers")
