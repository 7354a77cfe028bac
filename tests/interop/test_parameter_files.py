"""Shipped parameter files and parameter declarations.

Every shipped file is keyed ``/**`` (it applies under any namespace) and lists every parameter; every node
started in a namespace with a non-default file reads it; start-up parameters are read-only at run time (a set is
refused with the reason, not accepted and ignored); parameters are statically typed (an integer for a float is
that float) and carry their description and range.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml

from tests._support.contract import flatten

ROOT = Path(__file__).resolve().parents[2]


def _tables() -> dict[str, tuple[str, str, dict[str, Any]]]:
    from traction_controller.session import PARAMETERS as CONTROLLER
    from traction_estimator.session import PARAMETERS as ESTIMATOR
    from traction_monitor.recorder_node import PARAMETERS as RECORDER
    from traction_monitor.session import PARAMETERS as MONITOR
    from traction_plant.config import PLANT_PARAMETER_DEFAULTS
    from traction_plant.vehicle_node import vehicle_parameter_table

    def defaults(table: dict[str, tuple[Any, str]]) -> dict[str, Any]:
        return {k: v for k, (v, _d) in table.items()}

    return {
        "plant": ("traction_plant.node", "src/traction_plant/config/plant.yaml", dict(PLANT_PARAMETER_DEFAULTS)),
        "estimator": ("traction_estimator.node", "src/traction_estimator/config/estimator.yaml", defaults(ESTIMATOR)),
        "controller": (
            "traction_controller.node",
            "src/traction_controller/config/controller.yaml",
            defaults(CONTROLLER),
        ),
        "monitor": ("traction_monitor.node", "src/traction_monitor/config/monitor.yaml", defaults(MONITOR)),
        "recorder": ("traction_monitor.recorder_node", "src/traction_monitor/config/recorder.yaml", defaults(RECORDER)),
        "vehicle": (
            "traction_plant.vehicle_node",
            "src/traction_plant/config/vehicle.yaml",
            defaults(vehicle_parameter_table()),
        ),
    }


#: one non-default value per node, read back over the parameter services
CHANGED = {
    "plant": ("duration_s", 7.5),
    "estimator": ("identification.window_s", 8.0),
    "controller": ("kp_nms_per_rad", 1234.5),
    "monitor": ("publish_period_s", 0.7),
    "recorder": ("depth", 777),
    "vehicle": ("rail.gradient_improvement_s_m_per_axle", 0.03),
}


@pytest.mark.parametrize("name", list(CHANGED))
def test_every_shipped_file_is_keyed_for_any_namespace_and_lists_every_parameter(name: str) -> None:
    _module, path, defaults = _tables()[name]
    data = yaml.safe_load((ROOT / path).read_text())
    assert list(data) == ["/**"], f"{path} is keyed {list(data)}: it would not apply under -r __ns:=/axle1"
    values = flatten(data["/**"]["ros__parameters"])
    assert set(values) == set(defaults), path


def test_the_generated_files_are_current() -> None:
    from tests._support.tools import load_tool

    assert load_tool("param_files").main(["--check"]) == 0


@pytest.mark.ros
@pytest.mark.parametrize("name", list(CHANGED))
def test_a_namespaced_node_reads_its_shipped_file_and_refuses_run_time_sets_of_start_up_parameters(
    name: str, ros_node: Any, ros_env: dict[str, str], tmp_path: Path
) -> None:
    from rcl_interfaces.msg import ParameterType
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    from traction_bringup.processes import GraphTimeoutError, NodeProcess, spin_until

    module, path, _defaults = _tables()[name]
    key, value = CHANGED[name]
    data = yaml.safe_load((ROOT / path).read_text())
    tree = data["/**"]["ros__parameters"]
    leaf = key
    if key not in tree:  # nested groups (plant.yaml) rather than dotted names (estimator.yaml)
        *groups, leaf = key.split(".")
        for g in groups:
            tree = tree[g]
    assert tree[leaf] != value
    tree[leaf] = value
    changed = tmp_path / f"{name}.yaml"
    changed.write_text(yaml.safe_dump(data))
    args = ["--ros-args", "-r", "__ns:=/axle1", "--params-file", str(changed), "-p", "autostart:=false"]
    node = "plant" if name == "vehicle" else name  # a vehicle's drives are its plant node
    with NodeProcess(module, args, env=ros_env, name=name) as proc:
        client = AsyncParameterClient(ros_node, f"/axle1/{node}")
        spin_until(ros_node, client.services_are_ready, 30, f"/axle1/{name} parameter services", [proc])

        def call(request: Callable[[], Any]) -> Any:
            # a request sent before the server's response writer has matched this client is answered into the
            # void (discovery is asymmetric; CI once waited 60 s for one answer): re-sent every 5 s for 60 s
            # (a node coming up on a loaded 2-core machine once needed more than 20). The requests are
            # idempotent: gets, describes, and sets of the same value
            deadline = time.monotonic() + 60.0
            while True:
                future = request()
                try:
                    spin_until(ros_node, future.done, 5, f"/axle1/{name} parameter service", [proc])
                    return future.result()
                except GraphTimeoutError:
                    proc.check_alive()  # a dead node is the failure, not a lost answer
                    if time.monotonic() > deadline:
                        raise

        (got,) = call(lambda: client.get_parameters([key])).values
        read = got.double_value if got.type == ParameterType.PARAMETER_DOUBLE else got.integer_value
        assert read == value, f"{key} read {read!r} under /axle1, the file says {value!r}"
        (described,) = call(lambda: client.describe_parameters([key])).descriptors
        assert described.description and described.read_only == (name != "controller")
        assert described.floating_point_range or described.integer_range, f"{key} has no range"
        if name == "controller":  # a run-time parameter: an integer is taken as the float, a bad value refused
            (ok,) = call(lambda: client.set_parameters([Parameter(key, value=2000)])).results
            assert ok.successful, ok.reason
            (got,) = call(lambda: client.get_parameters([key])).values
            assert got.type == ParameterType.PARAMETER_DOUBLE and got.double_value == 2000.0
            (bad,) = call(lambda: client.set_parameters([Parameter(key, value=-5.0)])).results
            assert (not bad.successful and key in bad.reason) or "range" in bad.reason, bad.reason
            startup = "dt_s"
        else:
            startup = key
        (refused,) = call(lambda: client.set_parameters([Parameter(startup, value=value)])).results
        assert not refused.successful and "read-only" in refused.reason, refused.reason
        proc.check_alive()
