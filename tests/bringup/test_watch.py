"""``traction watch``: the render function headless, and the command against messages over DDS."""

from __future__ import annotations

import subprocess
import sys
import time
from typing import Any

import pytest
from rich.console import Console

from traction_bringup.watch import WatchModel, render


def _screen(model: WatchModel) -> str:
    console = Console(record=True, width=110, color_system=None)
    console.print(render(model))
    return console.export_text()


def _messages() -> tuple[Any, ...]:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from traction_msgs.msg import ControllerStatus, DriveFeedback, Histogram, VirtualSensors

    fb = DriveFeedback(step=1234, motor_speed_rad_s=42.5, electromagnetic_torque_nm=6543.0)
    st = ControllerStatus(state=ControllerStatus.STATE_STOP, scheme=ControllerStatus.SCHEME_MODAL_STATE)
    st.transition_cause = "T_p* 1200 N*m and dmu/dDv -0.118 s/m: T_r reduction"
    st.adhesion_gradient_estimate_s_m = -0.118
    st.recommendation = ControllerStatus.RECOMMENDATION_TR_REDUCTION
    st.sliding_factor = 1.0
    h = Histogram(quantity="wheelset_shaft_torque_amplitude", unit="N*m", bin_edges=[0.0, 5e4, 1e5], counts=[3.0, 1.0])
    d = DiagnosticArray(status=[DiagnosticStatus(name="traction/estimator", message="estimating", level=b"\x00")])
    vs = [VirtualSensors(step=k, wheelset_shaft_torque_nm=90e3 * (1 if k % 2 else -1)) for k in range(50)]
    return fb, st, h, d, vs


def test_render_shows_state_values_histograms_and_diagnostics() -> None:
    fb, st, h, d, vs = _messages()
    model = WatchModel()
    model.on_feedback(fb)
    model.on_status(st)
    model.on_histogram("/monitor/load_spectrum", h)
    model.on_diagnostics(d)
    for m in vs:
        model.on_virtual(m)
    text = _screen(model)
    for needle in (
        "STOP",
        "T_r reduction",
        "modal state",
        "1234",
        "42.5 rad/s",
        "6.54 kN·m",
        "-0.118 s/m",
        "envelope 90.0 kN·m",
        "load_spectrum",
        "traction/estimator",
        "estimating",
    ):
        assert needle in text, needle
    assert "███" in text  # the histogram bars


def test_empty_model_renders() -> None:
    text = _screen(WatchModel())
    assert "state" in text and "-" in text


@pytest.mark.ros
def test_watch_command_against_a_publishing_graph(ros_node: Any, ros_env: dict[str, str]) -> None:
    from traction_msgs.msg import ControllerStatus, DriveFeedback

    from traction_bringup.processes import spin_until
    from traction_contract import CONTROL_QOS, LATCHED_QOS

    fb, st, *_ = _messages()
    pub_fb = ros_node.create_publisher(DriveFeedback, "/axle1/drive/feedback", CONTROL_QOS)
    pub_st = ros_node.create_publisher(ControllerStatus, "/axle1/controller/status", LATCHED_QOS)
    pub_st.publish(st)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "traction_bringup.cli",
            "watch",
            "--namespace",
            "/axle1",
            "--duration-s",
            "4",
            "--plain",
        ],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    t0 = time.monotonic()
    while proc.poll() is None and time.monotonic() - t0 < 30:
        pub_fb.publish(fb)
        spin_until(ros_node, lambda: True, 0.05, "a tick")
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "STOP" in out and "42.5 rad/s" in out and "/axle1" in out
    res = subprocess.run(
        [sys.executable, "-m", "traction_bringup.cli", "watch", "--rate-hz", "1"],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert res.returncode == 2 and "--rate-hz must be >= 5" in res.stderr


def test_a_namespaced_watch_shows_only_its_axles_diagnostics() -> None:
    """Issue 17, item 8: ``--namespace /axle2`` showed ``/axle1`` diagnostics."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from traction_bringup.watch import WatchModel

    arr = DiagnosticArray(
        status=[
            DiagnosticStatus(name="/axle1/plant: plant", message="one"),
            DiagnosticStatus(name="/axle2/plant: plant", message="two"),
            DiagnosticStatus(name="/axle20/plant: plant", message="twenty"),
        ]
    )
    model = WatchModel(namespace="/axle2")
    model.on_diagnostics(arr)
    assert list(model.diagnostics) == ["/axle2/plant: plant"]
    every = WatchModel()
    every.on_diagnostics(arr)
    assert len(every.diagnostics) == 3
