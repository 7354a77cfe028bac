"""``traction resim --through-nodes``: the real controller and estimator nodes, fed the bag's inputs over DDS
step by step, give the core path's answer, bit for bit, with and without a changed parameter."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
EXE = str(Path(sys.executable).parent / "traction")
GOLDEN = ROOT / "bags" / "golden"


def _resim(env: dict[str, str], *args: str) -> tuple[int, dict[str, object]]:
    res = subprocess.run(
        [EXE, "resim", *args, "--json"], capture_output=True, text=True, env=env, timeout=300, check=False
    )
    assert res.returncode in (0, 1), res.stderr[-3000:]
    return res.returncode, json.loads(res.stdout)


@pytest.mark.parametrize(
    "args",
    [
        ("virtual_absorber.mcap",),
        ("modal_state.mcap", "--set", "kappa_start_s=0.5"),  # modal state from 0.5 s instead of the start
        ("bobo_vehicle.mcap", "--axle", "3", "--set", "estimator.observer.zeta=0.9"),
    ],
    ids=["virtual_absorber", "modal_state_changed", "vehicle_axle3_estimator_changed"],
)
def test_through_the_nodes_is_the_core_path(ros_env: dict[str, str], args: tuple[str, ...]) -> None:
    bag, *rest = args
    code_core, core = _resim(ros_env, str(GOLDEN / bag), *rest)
    code_nodes, nodes = _resim(ros_env, str(GOLDEN / bag), *rest, "--through-nodes")
    assert code_core == code_nodes
    if "axles" in core:  # a vehicle's bag, one axle asked for
        assert isinstance(core["axles"], dict) and isinstance(nodes["axles"], dict)
        core, nodes = core["axles"]["/axle3"], nodes["axles"]["/axle3"]
    for key in ("torque_command", "virtual_sensors", "transitions_resimulated", "virtual_sensor_status_differs"):
        assert nodes[key] == core[key], key
    torque = core["torque_command"]
    assert isinstance(torque, dict) and torque["steps_compared"] > 1000 and torque["missing_steps"] == 0
    if len(args) == 1:
        assert code_nodes == 0 and torque["max_abs_nm"] == 0.0
    else:  # the change is found, and found alike: the same first step, the same largest and RMS difference
        assert code_nodes == 1
        changed = torque if "kappa" in args[-1] else core["virtual_sensors"]
        assert isinstance(changed, dict) and changed["max_abs_nm"] > 100.0 and changed["first_step_beyond"] is not None
