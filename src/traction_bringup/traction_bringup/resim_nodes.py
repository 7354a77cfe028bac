"""Re-simulating a bag through the real controller and estimator nodes over DDS (``traction resim
--through-nodes``).

The same bag, parameters and comparison as the core path (:func:`traction_bringup.resim.resim`), but the
answers come from a controller node and an estimator node, each its own process, started with the resolved
parameters as a parameter file (``autostart``: they configure and activate themselves) in the bag's axle
namespace, on an isolated ROS graph. The bag's ``drive/info``, ``vehicle/speed``, ``drive/feedback`` and
``/clock`` are replayed to them in the bag's order, paced step by step by the controller's reply as a
lockstep plant paces it (:func:`traction_monitor.replay.replay` with ``fast``). The live estimator publishes
its own ``estimator/reduced_model``, as it did in the run, so the recorded one is not replayed. A reader of
their own (on its own thread) takes every ``drive/torque_command``, ``estimator/virtual_sensors`` and
``controller/status`` they publish; then both are stopped and the outputs compared with the recording.

The controller's ``feedback_timeout_s`` is 0 (no FAULT when the replay pauses between steps, as in a lockstep
run). A node that exits early fails the run with its output.
"""

from __future__ import annotations

import os
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from traction_bringup.resim import (
    DEFAULT_TOLERANCE_NM,
    Outputs,
    Prepared,
    ResimResult,
    compare,
    prepare,
    status_changes,
)
from traction_bringup.tolerance import Tolerances
from traction_contract import (
    CLOCK,
    CONTROLLER_STATUS,
    DRIVE_FEEDBACK,
    DRIVE_INFO,
    TORQUE_COMMAND,
    VEHICLE_SPEED,
    VIRTUAL_SENSORS,
)
from traction_contract.errors import TractionError

#: the recorded topics replayed to the nodes (the estimator publishes its own reduced model)
REPLAYED = (CLOCK, DRIVE_INFO, VEHICLE_SPEED, DRIVE_FEEDBACK)
#: how long the nodes may take to come up and match the replay, s
STARTUP_S = 60.0


class ThroughNodesError(TractionError):
    """The nodes of a ``--through-nodes`` resimulation did not come up, or left before the end."""


def _params(directory: Path, name: str, values: dict[str, Any]) -> Path:
    from traction_bringup.run import params_file

    return params_file(directory, name, {**values, "autostart": True})


class _Capture:
    """The nodes' outputs, taken on a thread of its own (so that the replay's pacing never starves it)."""

    def __init__(self, context: Any, namespace: str) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from traction_msgs.msg import ControllerStatus, TorqueCommand, VirtualSensors

        self.node = rclpy.create_node("resim_capture", namespace=namespace or None, context=context)
        keep_all = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(
            history=HistoryPolicy.KEEP_ALL,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.out = Outputs()
        self.statuses: list[tuple[int, int, str]] = []
        self._lock = threading.Lock()
        self.node.create_subscription(TorqueCommand, TORQUE_COMMAND.name, self._on_command, keep_all)
        self.node.create_subscription(VirtualSensors, VIRTUAL_SENSORS.name, self._on_sensors, keep_all)
        self.node.create_subscription(ControllerStatus, CONTROLLER_STATUS.name, self._on_status, latched)
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="resim-capture", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self._executor.spin_once(timeout_sec=0.05)

    def _on_command(self, m: Any) -> None:
        with self._lock:
            self.out.torque_nm.setdefault(int(m.step), float(m.torque_reference_nm))

    def _on_sensors(self, m: Any) -> None:
        with self._lock:
            self.out.t67_nm.setdefault(int(m.step), float(m.wheelset_shaft_torque_nm))
            self.out.vs_status.setdefault(int(m.step), int(m.status))

    def _on_status(self, m: Any) -> None:
        with self._lock:
            self.statuses.append((int(m.step), int(m.state), str(m.transition_cause)))

    def count(self) -> int:
        """The per-step outputs taken so far (``controller/status`` also comes on a timer: not counted)."""
        with self._lock:
            return len(self.out.torque_nm) + len(self.out.t67_nm)

    def close(self) -> Outputs:
        """Stop taking; the outputs, the state at each answered step from the statuses."""
        import numpy as np

        from traction_bringup.resim import state_at

        self._stop.set()
        self._thread.join(timeout=5.0)
        self._executor.remove_node(self.node)
        self._executor.shutdown()
        self.node.destroy_node()
        out = self.out
        out.transitions = status_changes(self.statuses)
        if self.statuses:
            steps = np.array(sorted(out.torque_nm), dtype=np.int64)
            level = state_at(self.statuses, steps)
            known = ~np.isnan(level)  # NaN: before the first status
            out.states = dict(zip(steps[known].tolist(), level[known].astype(int).tolist(), strict=True))
        return out


def _run_nodes(prep: Prepared, work: Path) -> Outputs:
    """Start the nodes, replay the bag's inputs to them, take their outputs (module docstring)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from traction_bringup import CLI_ARGS
    from traction_bringup.processes import NodeProcess, ros_isolation_env
    from traction_monitor.replay import ReplayOptions, replay

    env = ros_isolation_env()
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    os.environ.pop("ROS_LOCALHOST_ONLY", None)
    ns_args = ["-r", f"__ns:={prep.namespace}"] if prep.namespace else []
    nodes = {"controller": {**prep.controller, "feedback_timeout_s": 0.0}, "estimator": prep.estimator}
    procs = [
        NodeProcess(
            f"traction_{name}.node",
            ["--ros-args", "--params-file", str(_params(work, name, values)), *ns_args],
            env=env,
            name=name,
        )
        for name, values in nodes.items()
        if values is not None
    ]
    recorded = {raw.topic for t, raw, _ in prep.messages if t in REPLAYED}
    ns = prep.namespace
    # the controller's feedback reader and both nodes' writers; the estimator reads the feedback once the
    # replay offers it (transient local: a late match still takes every step)
    subscribers = {f"{ns}/{DRIVE_FEEDBACK.name}": 1}
    publishers = {f"{ns}/{TORQUE_COMMAND.name}": 1}
    if prep.estimator is not None:
        publishers[f"{ns}/{VIRTUAL_SENSORS.name}"] = 1
    options = ReplayOptions(fast=True, topics=sorted(recorded), wait_readers_s=STARTUP_S, recover=bool(prep.damage))
    rclpy.init(args=CLI_ARGS, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node("resim_replay", namespace=ns or None)
        capture = _Capture(node.context, ns)
        try:
            for p in procs:
                p.start()
            procs[0].wait_for_topics(node, publishers, subscribers, timeout_s=STARTUP_S)
            for p in procs:
                p.check_alive()
            result = replay(node, prep.path, options)
            _settle(capture)
            for p in procs:
                p.check_alive()
        except TractionError as exc:
            outputs = "\n".join(f"--- {p.name} ---\n{p.output(2000)}" for p in procs)
            raise ThroughNodesError(f"bag {prep.path}: --through-nodes failed: {exc}\n{outputs}") from exc
        finally:
            for p in procs:
                p.close()
            out = capture.close()
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
    if not result.lossless:
        r = next(iter(result.replies.values()))
        raise ThroughNodesError(
            f"bag {prep.path}: the controller node left {len(r.unanswered)} feedback steps unanswered (the first "
            f"{r.unanswered[0]}){'; ' + r.gave_up if r.gave_up else ''}"
        )
    return out


def _settle(capture: _Capture, quiet_s: float = 0.5, timeout_s: float = 30.0) -> None:
    """Wait until the capture has taken nothing new for ``quiet_s`` (bounded)."""
    deadline, seen, since = time.monotonic() + timeout_s, -1, time.monotonic()
    while time.monotonic() < deadline:
        n = capture.count()
        if n != seen:
            seen, since = n, time.monotonic()
        elif time.monotonic() - since >= quiet_s:
            return
        time.sleep(0.05)


def resim_through_nodes(
    bag: str | Path,
    overrides: Any = None,
    tolerance_nm: float | Tolerances = DEFAULT_TOLERANCE_NM,
    drivetrain: str | None = None,
    recover: bool = False,
    namespace: str | None = None,
) -> ResimResult:
    """:func:`traction_bringup.resim.resim` through the controller and estimator nodes (module docstring).

    Raises
    ------
    BagError, ParameterError
        As :func:`~traction_bringup.resim.resim`.
    ThroughNodesError
        A node did not come up within :data:`STARTUP_S`, left before the end (its output included), or left
        feedback steps unanswered.
    """
    tol = Tolerances.of_value(tolerance_nm)
    return through_nodes(prepare(bag, overrides, drivetrain, recover, namespace), tol)


def through_nodes(prep: Prepared, tolerance_nm: float | Tolerances = DEFAULT_TOLERANCE_NM) -> ResimResult:
    """The nodes' answers for a bag already read (:func:`~traction_bringup.resim.prepare`), compared."""
    with tempfile.TemporaryDirectory(prefix="traction-resim-") as tmp:
        sim = _run_nodes(prep, Path(tmp))
    return compare(prep, sim, tolerance_nm)
