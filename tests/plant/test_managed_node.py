"""A managed node's run-time hygiene (what stalled the real-time loop). ``NodeLogger``: its log
reaches the console and ``/rosout`` as rclpy's did, with the caller's function, file and line, without rclpy's
per-message source lookup (``inspect``); configuration freezes the start-up heap (``settle_heap``). In a
subprocess: the console format, the logger's level and the collector are process-wide."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import pytest

SCRIPT = textwrap.dedent(
    """
    import inspect, json, sys, time
    import rclpy
    from rcl_interfaces.msg import Log
    from rclpy.logging import LoggingSeverity
    from traction_runtime.lifecycle import ManagedNode

    rclpy.init()

    class Probe(ManagedNode):
        def configure_node(self):
            pass

    node = Probe("probe", namespace="/axle1")
    got = []
    node.create_subscription(Log, "/rosout", got.append, 100)

    def refuse(*a, **k):
        raise AssertionError("inspect.getframeinfo called: the per-message source lookup is back")

    inspect.getframeinfo = refuse  # rclpy's logger calls it for every message
    lines = {}

    def transition():
        lines["warning"] = sys._getframe().f_lineno + 1
        node.get_logger().warning("STOP: T_p* 659 N*m")

    transition()
    for k in range(5):  # one call site, throttled to one message a second
        lines["throttled"] = sys._getframe().f_lineno + 1
        node.get_logger().error(f"rejected {k}", throttle_duration_sec=60.0)
    node.get_logger().set_level(LoggingSeverity.WARN)
    node.get_logger().info("below the level")
    node.get_logger().set_level(LoggingSeverity.INFO)
    lines["info"] = sys._getframe().f_lineno + 1
    node.get_logger().info("news")
    deadline = time.monotonic() + 20.0
    while len(got) < 3 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    mine = [m for m in got if m.name == "axle1.probe"]
    import gc
    frozen_before = gc.get_freeze_count()
    node.trigger_configure()
    node.trigger_activate()
    print(json.dumps({"frozen": [frozen_before, gc.get_freeze_count()], "lines": lines, "rosout": [
        {"level": int(m.level), "msg": m.msg, "function": m.function, "file": m.file, "line": int(m.line)}
        for m in mine
    ]}))
    """
)


@pytest.mark.ros
def test_a_managed_nodes_log_reaches_console_and_rosout_with_its_call_site(
    tmp_path: Path, ros_env: dict[str, str]
) -> None:
    script = tmp_path / "probe.py"
    script.write_text(SCRIPT)
    env = {**ros_env, "RCUTILS_CONSOLE_OUTPUT_FORMAT": "{severity}|{name}|{function_name}|{line_number}|{message}"}
    cmd = [sys.executable, str(script)]
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120, check=False)
    assert res.returncode == 0, res.stderr[-3000:]
    out: dict[str, Any] = json.loads(res.stdout.splitlines()[-1])
    lines = out["lines"]
    console = [line for line in res.stderr.splitlines() if "|axle1.probe|" in line]
    assert console == [
        f"WARN|axle1.probe|transition|{lines['warning']}|STOP: T_p* 659 N*m",
        f"ERROR|axle1.probe|<module>|{lines['throttled']}|rejected 0",  # the throttle kept the other four back
        f"INFO|axle1.probe|<module>|{lines['info']}|news",  # "below the level" filtered
    ]
    rosout = out["rosout"]
    assert [(m["level"], m["msg"], m["function"], m["line"]) for m in rosout] == [
        (30, "STOP: T_p* 659 N*m", "transition", lines["warning"]),
        (40, "rejected 0", "<module>", lines["throttled"]),
        (20, "news", "<module>", lines["info"]),
    ]
    assert all(m["file"] == str(script) for m in rosout)
    # configuration settled the heap: what start-up left is frozen, out of the run's full collections' scans
    before, after = out["frozen"]
    assert before == 0 and after > 10_000, out["frozen"]


def test_a_node_configured_again_keeps_the_earlier_sessions_in_its_summary() -> None:
    """After cleanup and configure, the controller's exit summary counted only the steps since then. The
    summary is the current session's, and the earlier ones are kept beside it (``earlier_configurations``)."""
    import rclpy
    from rclpy.context import Context

    from traction_runtime.lifecycle import ManagedNode

    class Counted:
        def __init__(self, steps: int) -> None:
            self.steps = steps

        def findings(self) -> list[Any]:
            return []

        def summary(self) -> dict[str, Any]:
            return {"steps": self.steps}

    class Probe(ManagedNode[Any]):
        built = 0

        def configure_node(self) -> None:
            Probe.built += 1
            self.session = Counted(100 * Probe.built)

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = Probe("probe", context=ctx, parameter_overrides=[])
        assert node.summary() == {"error": "", "exit_code": 0}  # never configured
        node.trigger_configure()
        assert node.summary() == {"steps": 100, "error": "", "exit_code": 0}
        node.trigger_cleanup()
        node.trigger_configure()
        assert node.summary() == {
            "steps": 200,
            "earlier_configurations": [{"steps": 100}],
            "error": "",
            "exit_code": 0,
        }
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
