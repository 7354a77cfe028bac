"""``traction lifecycle``, ``param`` and ``trigger``: the installed equivalents of ``ros2 lifecycle``, ``ros2
param`` and ``ros2 service call`` (the README used the ``ros2`` CLI, which this environment does not install:
``ModuleNotFoundError: No module named 'ros2cli'``), against a hand-started controller and estimator."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

pytestmark = pytest.mark.ros
EXE = str(Path(sys.executable).parent / "traction")


def _traction(env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([EXE, *args], env=env, capture_output=True, text=True, timeout=120, check=False)


def _json(res: subprocess.CompletedProcess[str]) -> dict[str, Any]:
    return dict(json.loads(res.stdout.splitlines()[-1]))


def test_lifecycle_param_and_trigger_drive_a_running_graph(ros_node: Any, ros_env: dict[str, str]) -> None:
    from traction_bringup.processes import NodeProcess

    ns = ["--ros-args", "-r", "__ns:=/axle1"]
    # the controller waits unconfigured for a manager (autostart false): this command is the manager
    managed = [*ns, "-p", "autostart:=false", "-p", "feedback_timeout_s:=0.0"]
    with (
        NodeProcess("traction_controller.node", managed, env=ros_env) as ctrl,
        NodeProcess("traction_estimator.node", ns, env=ros_env) as est,
    ):
        est.wait_for_topics(ros_node, publishers={"/axle1/estimator/reduced_model": 1})
        state = _traction(ros_env, "lifecycle", "/axle1/controller", "--json")
        assert state.returncode == 0 and _json(state)["state"] == "unconfigured", state.stdout + state.stderr
        for transition, after in (("configure", "inactive"), ("activate", "active")):
            res = _traction(ros_env, "lifecycle", "/axle1/controller", transition)
            assert res.returncode == 0 and res.stdout.strip() == f"/axle1/controller: {after}", res.stdout + res.stderr
        got = _traction(ros_env, "param", "/axle1/controller", "get", "scheme", "--json")
        assert got.returncode == 0 and _json(got)["value"] == "standard_pi", got.stderr
        # a [run time] parameter is switched; a read-only one is refused with the node's reason
        switched = _traction(ros_env, "param", "/axle1/controller", "set", "scheme", "modal_state")
        assert switched.returncode == 0, switched.stdout + switched.stderr
        again = _traction(ros_env, "param", "/axle1/controller", "get", "scheme")
        assert again.stdout.strip() == "modal_state"
        refused = _traction(ros_env, "param", "/axle1/controller", "set", "dt_s", "0.002", "--json")
        assert refused.returncode == 1 and not _json(refused)["success"] and _json(refused)["reason"], refused.stdout
        listed = _traction(ros_env, "param", "/axle1/controller", "list", "--json")
        assert {"scheme", "dt_s", "autostart"} <= set(_json(listed)["parameters"]), listed.stdout
        # a transition the state machine does not allow from here is refused, named
        wrong = _traction(ros_env, "lifecycle", "/axle1/controller", "configure")
        assert wrong.returncode == 1 and "configure refused in state active" in wrong.stdout, wrong.stdout
        down = _traction(ros_env, "lifecycle", "/axle1/controller", "deactivate")
        assert down.returncode == 0 and down.stdout.strip() == "/axle1/controller: inactive", down.stdout
        # the estimator's natural identification on the running graph: no drive, so no record to identify
        trig = _traction(ros_env, "trigger", "/axle1/estimator/identify", "--json")
        assert trig.returncode in (0, 1) and _json(trig)["message"], trig.stdout + trig.stderr
        assert _json(trig)["success"] is (trig.returncode == 0)
        assert ctrl.returncode is None  # the managed controller still runs, inactive
    # a node that does not run: one line naming the service, exit 2
    missing = _traction(ros_env, "lifecycle", "/axle9/nobody", "--timeout-s", "1")
    assert missing.returncode == 2, missing.stdout + missing.stderr
    assert "/axle9/nobody/get_state: no such service within 1 s" in missing.stderr and "Traceback" not in missing.stderr
