"""The test's side of the graph over DDS: a probe that answers feedback, a PI answer, a plant parameter file,
the recorder's counts."""

from __future__ import annotations

import os
import signal
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tests._support.closed_loop import KP_NMS_PER_RAD, TN_S


def params_file(tmp_path: Path, **params: Any) -> Path:
    """A ROS parameter file for the plant (the same writer ``traction run`` uses)."""
    from traction_bringup.run import params_file as write_params

    return write_params(tmp_path, "plant", params)


def run_to_exit(cmd: Sequence[str], env: dict[str, str], timeout_s: float = 60.0) -> subprocess.CompletedProcess[str]:
    """Run a node process that must exit by itself (a refused configure); a process still alive after
    ``timeout_s`` is sent SIGABRT with ``PYTHONFAULTHANDLER`` set, so that the failure shows where each of its
    threads was waiting (a once-seen hang after "configure failed" left nothing to read)."""
    proc = subprocess.Popen(
        list(cmd),
        env={**env, "PYTHONFAULTHANDLER": "1"},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.kill(proc.pid, signal.SIGABRT)
        out, err = proc.communicate(timeout=30)
        raise AssertionError(f"{cmd} did not exit within {timeout_s:.0f} s; its stacks:\n{err}\n{out}") from None
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


class Probe:
    """The test's side of the contract: answers feedback, records everything (of one axle: ``namespace``
    ``/axle2``; with the default root namespace also ``/clock`` and ``/diagnostics``)."""

    def __init__(self, node: Any, answer: Any, namespace: str = "") -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from rosgraph_msgs.msg import Clock
        from traction_msgs.msg import DriveFeedback, DriveTrainState, TorqueCommand, VehicleSpeed

        from traction_contract import COMMAND_SUB_QOS, CONTROL_QOS

        self.feedback: list[Any] = []
        self.states: list[Any] = []
        self.speeds: list[Any] = []
        self.clocks: list[Any] = []
        self.diags: list[Any] = []
        self.answer = answer
        self.pub = node.create_publisher(TorqueCommand, f"{namespace}/drive/torque_command", CONTROL_QOS)
        # volatile like a real controller: a transient-local history would arrive as a burst of
        # old steps (the plant ignores them as stale), delaying the answers to the current one
        node.create_subscription(DriveFeedback, f"{namespace}/drive/feedback", self._on_feedback, COMMAND_SUB_QOS)
        node.create_subscription(DriveTrainState, f"{namespace}/plant/state", self.states.append, CONTROL_QOS)
        node.create_subscription(VehicleSpeed, f"{namespace}/vehicle/speed", self._on_speed, CONTROL_QOS)
        if not namespace:  # the graph's own: one reader each (a vehicle's axles share them)
            node.create_subscription(Clock, "/clock", self.clocks.append, CONTROL_QOS)
            node.create_subscription(DiagnosticArray, "/diagnostics", self.diags.append, CONTROL_QOS)
        self.cls = TorqueCommand

    def _on_speed(self, msg: Any) -> None:
        self.speeds.append(msg)  # late-bound: a test may swap the list

    def _on_feedback(self, msg: Any) -> None:
        self.feedback.append(msg)
        reply = self.answer(msg)
        if reply is not None:
            step, torque = reply
            self.pub.publish(self.cls(header=msg.header, step=step, torque_reference_nm=torque))


class PiAnswer:
    """A PI speed loop as the probe's answer (slip reference ramp to 0.9 m/s, Fig. 3.5)."""

    def __init__(self, probe_speeds: list[Any]) -> None:
        self.speeds = probe_speeds
        self.integ = 0.0

    def __call__(self, m: Any) -> tuple[int, float]:
        v = self.speeds[-1].speed_m_s if self.speeds else 5.0
        w_ref = (v + 0.9 * min(1.0, m.step / 400)) / 0.575 * 4.0
        err = w_ref - m.motor_speed_rad_s
        self.integ += KP_NMS_PER_RAD / TN_S * err * 1e-3
        cmd = KP_NMS_PER_RAD * err + self.integ
        if abs(cmd) > 1e4:
            self.integ -= KP_NMS_PER_RAD / TN_S * err * 1e-3
            cmd = float(np.clip(cmd, -1e4, 1e4))
        return m.step, cmd


def follow_recorder_counts(ros_node: Any, namespace: str = "") -> dict[str, int]:
    """The recorder's ``recorder/status`` counts, kept current in the returned dict while ``ros_node`` spins."""
    from diagnostic_msgs.msg import DiagnosticStatus

    from traction_contract import LATCHED_QOS, RECORDER_STATUS, convert

    counts: dict[str, int] = {}
    topic = RECORDER_STATUS.resolve(namespace)
    ros_node.create_subscription(
        DiagnosticStatus, topic, lambda m: counts.update(convert.recorded_counts(m)), LATCHED_QOS
    )
    return counts
