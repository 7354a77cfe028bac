"""``traction watch --vehicle``: every axle on one screen, headless from synthetic messages and live against a
replay of a vehicle's bag."""

from __future__ import annotations

import subprocess
import sys
import time
from typing import Any

import pytest
from rich.console import Console

from traction_bringup.vehicle_watch import VehicleWatchModel, render_vehicle


def _screen(model: VehicleWatchModel) -> str:
    console = Console(record=True, width=160, height=50, file=open("/dev/null", "w"))  # noqa: SIM115
    console.print(render_vehicle(model))
    return console.export_text()


def test_the_vehicle_screen_shows_every_axle_and_the_totals() -> None:
    from traction_msgs.msg import ControllerStatus, DriveTrainState, VehicleTraction

    now = [100.0]
    model = VehicleWatchModel(clock=lambda: now[0])
    assert "STALE" in _screen(model)
    model.on_traction(
        VehicleTraction(
            step=1234,
            tractive_effort_demanded_n=201e3,
            tractive_effort_applied_n=198e3,
            tractive_effort_available_n=247e3,
            axle_loads_n=[190e3, 220e3, 202e3, 235e3],
            axle_tractive_forces_n=[45e3, 52e3, 50e3, 51e3],
        )
    )
    model.on_status(
        1,
        ControllerStatus(
            state=ControllerStatus.STATE_STOP,
            transition_cause="T_p* 580 N*m and dmu/dDv -0.108 s/m",
            vibration_envelope_nm=25e3,
            tolerance_band_nm=18e3,
        ),
    )
    model.on_status(4, ControllerStatus(state=ControllerStatus.STATE_GO, transition_cause="start: standard"))
    model.on_state(2, DriveTrainState(indirect_wheel_slip_m_s=0.75))
    text = _screen(model)
    assert "LIVE" in text and "step 1234" in text
    rows = [line for line in text.splitlines() if line.strip().startswith(("│ 1 ", "│ 2 ", "│ 3 ", "│ 4 "))]
    assert len(rows) == 4, text
    assert "STOP" in rows[0] and "25.0" in rows[0] and "18.0" in rows[0] and "190.0" in rows[0]
    assert "T_p* 580" in rows[0] and "0.75" in rows[1] and "GO" in rows[3] and "235.0" in rows[3]
    assert "198 kN applied of 247 kN available (80%), 201 kN demanded" in text
    now[0] += 5.0
    assert "STALE" in _screen(model)


@pytest.mark.ros
def test_the_vehicle_watch_follows_a_replayed_vehicle(ros_env: dict[str, str]) -> None:
    """A replay of the Bo'Bo' bag at its recorded rate: the watch finds the axles from vehicle/traction and
    shows each one's state, load and force, and the tractive effort. (The watch runs 25 s: the replay's 3 s
    and its start-up on a loaded machine fit in it.)"""
    from tests._support.runs import EXE, shared_run

    bag, summary = shared_run("bobo_wet_rail_standard", "--single-process")
    watch = subprocess.Popen(
        [sys.executable, "-m", "traction_bringup.cli", "watch", "--vehicle", "--duration-s", "25", "--plain"],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(2.0)
    topics: list[Any] = ["/vehicle/traction"]
    topics += [f"/axle{i}/{t}" for i in range(1, 5) for t in ("controller/status", "plant/state")]
    replay = subprocess.run(
        [EXE, "replay", str(bag), "--rate", "1", "--topics", *topics],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert replay.returncode == 0, replay.stderr[-2000:]
    out, err = watch.communicate(timeout=60)
    assert watch.returncode == 0, err[-2000:]
    rows = [line for line in out.splitlines() if line.strip().startswith(("│ 1 ", "│ 2 ", "│ 3 ", "│ 4 "))]
    assert len(rows) == 4, out
    assert all(("GO" in r or "CAUTION" in r or "STOP" in r) for r in rows), out
    assert "kN applied of" in out and "step 3000" in out
    res = subprocess.run(
        [sys.executable, "-m", "traction_bringup.cli", "watch", "--vehicle", "--namespace", "/axle1"],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert res.returncode == 2 and "--vehicle shows every axle" in res.stderr
    assert summary["axles"] == 4
