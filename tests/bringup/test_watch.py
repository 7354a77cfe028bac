"""``traction watch``: the render function headless, and the command against messages over DDS."""

from __future__ import annotations

import subprocess
import sys
import time
from typing import Any

import pytest
from rich.console import Console

from traction_bringup.watch import WatchModel, render


def _screen(model: WatchModel, width: int = 160) -> str:
    console = Console(record=True, width=width, height=50, color_system=None)
    console.print(render(model))
    return console.export_text()


class _Clock:
    """A wall clock the test moves."""

    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


def _messages() -> tuple[Any, ...]:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from traction_msgs.msg import ControllerStatus, DriveFeedback, Histogram, VirtualSensors

    fb = DriveFeedback(step=1234, motor_speed_rad_s=42.5, electromagnetic_torque_nm=6543.0)
    fb.header.stamp.sec, fb.header.stamp.nanosec = 1, 234_000_000
    st = ControllerStatus(state=ControllerStatus.STATE_STOP, scheme=ControllerStatus.SCHEME_MODAL_STATE)
    st.transition_cause = "T_p* 1200 N*m and dmu/dDv -0.118 s/m: T_r reduction"
    st.adhesion_gradient_estimate_s_m = -0.118
    st.recommendation = ControllerStatus.RECOMMENDATION_TR_REDUCTION
    st.sliding_factor = 1.0
    st.vibration_envelope_nm, st.tolerance_band_nm = 3_000.0, 30_000.0
    st.header.stamp.sec, st.header.stamp.nanosec = 12, 345_000_000
    h = Histogram(quantity="wheelset_shaft_torque_amplitude", unit="N*m", bin_edges=[0.0, 5e4, 1e5], counts=[3.0, 1.0])
    d = DiagnosticArray(status=[DiagnosticStatus(name="traction/estimator", message="estimating", level=b"\x00")])
    vs = [VirtualSensors(step=k, wheelset_shaft_torque_nm=90e3 * (1 if k % 2 else -1)) for k in range(50)]
    return fb, st, h, d, vs


def test_render_shows_state_values_histograms_and_diagnostics() -> None:
    fb, st, h, d, vs = _messages()
    model = WatchModel(clock=_Clock())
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
        "3.0 kN·m",  # the controller's envelope, not the T67 swing (90 kN*m here)
        "tolerance band 30.0 kN·m",
        "1.234 s",  # simulation time: the feedback's stamp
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
    """``--namespace /axle2`` showed ``/axle1`` diagnostics."""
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


def _diagnostics(n: int, namespace: str = "/axle1") -> Any:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    msg = "a long diagnostic message that an operator reads in full on a wide screen " * 2
    return DiagnosticArray(
        status=[DiagnosticStatus(name=f"{namespace}/node{k}: finding{k}", message=msg, level=b"\x00") for k in range(n)]
    )


def test_the_screen_fits_160_by_50_with_every_diagnostic_and_the_three_histograms() -> None:
    """The diagnostics panel was cut off at 160x50 and only two rows were visible."""
    fb, st, h, _, vs = _messages()
    model = WatchModel(namespace="/axle1", clock=_Clock())
    model.on_feedback(fb)
    model.on_status(st)
    for topic in ("load_spectrum", "gradient_spectrum", "load_cycles"):
        model.on_histogram(f"/axle1/monitor/{topic}", h)
    for m in vs:
        model.on_virtual(m)
    model.on_diagnostics(_diagnostics(12))
    lines = _screen(model).rstrip("\n").split("\n")
    assert len(lines) <= 50, len(lines)
    text = "\n".join(lines)
    for k in range(12):
        assert f"node{k}: finding{k}" in text, k
    for topic in ("load_spectrum", "gradient_spectrum", "load_cycles"):
        assert topic in text


def test_an_ended_replay_shows_stale_data_and_a_live_one_does_not() -> None:
    """After a replay ended the screen froze as if live."""
    from traction_bringup.watch import STALE_AFTER_S

    clock = _Clock()
    model = WatchModel(clock=clock)
    assert "STALE: no data yet" in _screen(model)
    fb, *_ = _messages()
    model.on_feedback(fb)
    assert "LIVE" in _screen(model) and "STALE" not in _screen(model)
    clock.now_s += STALE_AFTER_S + 11.5
    text = _screen(model)
    assert "STALE: no data for 12.5 s" in text and "LIVE" not in text


def test_the_alarm_history_keeps_state_changes_and_raised_diagnostics_with_causes() -> None:
    """An alarm history with causes, newest first, dated in simulation time."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from traction_msgs.msg import ControllerStatus

    model = WatchModel(clock=_Clock())
    go = ControllerStatus(state=0, scheme=ControllerStatus.SCHEME_VIRTUAL_FILTERS)
    model.on_status(go)
    assert not model.alarms  # the first GO is no alarm
    for sec, state, cause in (
        (2, 1, "sigma_cl +3.1 1/s: yellow"),
        (3, 2, "T_p* 900 N*m: T_r reduction"),
        (5, 0, "decays"),
    ):
        m = ControllerStatus(state=state, scheme=ControllerStatus.SCHEME_VIRTUAL_FILTERS, transition_cause=cause)
        m.header.stamp.sec = sec
        model.on_status(m)
        model.on_status(m)  # a periodic repeat is no new alarm
    fault = DiagnosticStatus(name="/plant: drive", message="watchdog: torque commands late", level=b"\x02")
    model.on_diagnostics(DiagnosticArray(status=[fault]))
    model.on_diagnostics(DiagnosticArray(status=[fault]))
    whats = [a.what for a in model.alarms]
    assert whats == ["/plant: drive", "GO", "STOP", "PROCEED WITH CAUTION"]
    assert [a.sim_time_s for a in model.alarms][1:] == [5.0, 3.0, 2.0]
    text = _screen(model)
    assert "watchdog: torque commands late" in text and "T_p* 900 N*m: T_r reduction" in text
    assert "virtual filters" in text  # the scheme by name, not '3'


def test_a_source_that_stops_is_stale_on_its_own_while_the_axle_stays_live() -> None:
    """After the controller was SIGKILLed its STOP stayed on screen under LIVE and its diagnostic said OK:
    the controller's status and each node's diagnostics age on their own."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from traction_bringup.watch import DIAGNOSTICS_STALE_AFTER_S, STALE_AFTER_S

    clock = _Clock()
    model = WatchModel(clock=clock)
    fb, st, *_ = _messages()
    ctrl = DiagnosticStatus(name="/controller: controller", message="modal state", level=b"\x00")
    plant = DiagnosticStatus(name="/plant: plant", message="running", level=b"\x00")
    model.on_status(st)
    model.on_diagnostics(DiagnosticArray(status=[ctrl, plant]))
    assert "STOP" in _screen(model) and "stale" not in _screen(model)
    for _ in range(4):  # the plant goes on; the controller is gone
        clock.now_s += 1.0
        model.on_feedback(fb)
        model.on_diagnostics(DiagnosticArray(status=[plant]))
    assert clock.now_s - 100.0 > max(STALE_AFTER_S, DIAGNOSTICS_STALE_AFTER_S)
    text = _screen(model)
    assert "LIVE" in text  # the axle still publishes
    assert "STOP (stale: no controller/status for 4.0 s)" in text
    shown = model.shown_diagnostics()
    assert shown["/controller: controller"] == (3, "no diagnostics for 4 s (last: modal state)")
    assert shown["/plant: plant"] == (0, "running")
    assert "STALE" in text and "no diagnostics for 4 s" in text


def test_the_alarm_history_shows_a_long_cause_in_full() -> None:
    """The alarm text was cut off ("/axle4/plant: pla... watchdog: torque commands ..."): the cause has its
    own line and wraps."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    model = WatchModel(clock=_Clock())
    cause = "watchdog: torque commands late, torque ramped to zero: 2 trips (first at step 1200 (1.200 s))"
    model.on_diagnostics(
        DiagnosticArray(status=[DiagnosticStatus(name="/axle4/plant: plant", message=cause, level=b"\x02")])
    )
    text = " ".join(_screen(model, width=120).split())
    assert "/axle4/plant: plant" in text
    for word in cause.split():
        assert word in text, word


def test_a_histogram_shows_what_lies_outside_its_bins() -> None:
    """The watch showed 2 of the gradient spectrum's 6 events and nothing of the other four."""
    from traction_msgs.msg import Histogram

    model = WatchModel(clock=_Clock())
    h = Histogram(quantity="adhesion_gradient", unit="s/m", bin_edges=[-0.25, -0.1, 0.0], counts=[1.0, 1.0])
    h.events, h.underflow, h.overflow = 6, 3.0, 1.0
    model.on_histogram("/monitor/gradient_spectrum", h)
    assert "outside: 3 below -0.25, 1 above 0 s/m" in _screen(model)
