"""``/diagnostics`` by one convention from every node (REP-107).

``name`` = ``<node fully qualified name>: <finding>``, ``hardware_id`` = the axle from the namespace,
``component`` and ``lifecycle`` among the values (:mod:`traction_runtime.findings`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from traction_runtime.findings import axle_of


def test_the_axle_comes_from_the_namespace() -> None:
    assert axle_of("/axle2") == "axle2" and axle_of("/train/axle3/") == "axle3"
    assert axle_of("/") == "axle1" and axle_of("") == "axle1" and axle_of("/axle2", "front") == "front"


@pytest.mark.ros
def test_every_node_reports_under_its_name_with_the_axle_as_hardware_id(
    ros_node: Any, ros_env: dict[str, str], tmp_path: Path
) -> None:
    from diagnostic_msgs.msg import DiagnosticArray

    from traction_bringup.processes import NodeProcess, spin_until
    from traction_contract import STATUS_QOS

    seen: dict[str, Any] = {}
    ros_node.create_subscription(
        DiagnosticArray, "/diagnostics", lambda m: seen.update({s.name: s for s in m.status}), STATUS_QOS
    )
    ns = ["--ros-args", "-r", "__ns:=/axle2"]
    procs = [
        NodeProcess("traction_plant.node", ns, env=ros_env, name="plant"),  # waits for a controller: "waiting"
        NodeProcess("traction_controller.node", [*ns, "-p", "feedback_timeout_s:=0.0"], env=ros_env, name="ctrl"),
        NodeProcess("traction_estimator.node", ns, env=ros_env, name="estimator"),
        NodeProcess("traction_monitor.node", [*ns, "-p", "publish_period_s:=0.2"], env=ros_env, name="monitor"),
        NodeProcess(
            "traction_monitor.recorder_node", [*ns, "-p", f"output:={tmp_path / 'r.mcap'}"], env=ros_env, name="rec"
        ),
    ]
    wanted = {
        "/axle2/plant: plant": "simulation",
        "/axle2/controller: controller": "standard",  # Scheme.STANDARD.value
        "/axle2/estimator: estimator": "branched",
        "/axle2/monitor: monitor": None,
        "/axle2/recorder: recorder": None,
    }
    for p in procs:
        p.start()
    try:
        spin_until(ros_node, lambda: set(wanted) <= set(seen), 60, "a status of every node", procs)
    finally:
        for p in procs:
            p.stop()
    for name, component in wanted.items():
        st = seen[name]
        values = {kv.key: kv.value for kv in st.values}
        assert st.hardware_id == "axle2", (name, st.hardware_id)
        assert values.get("component") == component and values["lifecycle"] == "active", (name, values)
