"""The graph's Fast DDS profile: what it sets, that every graph process gets it (unless one is named already),
and that this Fast DDS reads it (a broken copy is refused by name, the shipped one silently taken)."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from traction_bringup.processes import FASTDDS_PROFILE, ros_isolation_env

NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
#: a writer's whole life in a child process: created, one message, gone
PUBLISH_ONCE = (
    "import rclpy\nfrom std_msgs.msg import String\nrclpy.init()\nn = rclpy.create_node('profile_probe')\n"
    "n.create_publisher(String, 'profile_probe', 10).publish(String())\nn.destroy_node()\nrclpy.shutdown()\n"
)


def test_every_writer_heartbeats_every_50_ms() -> None:
    root = ET.parse(FASTDDS_PROFILE).getroot()
    (writer,) = root.findall("f:data_writer", NS)
    assert writer.get("is_default_profile") == "true"
    period = writer.find("f:times/f:heartbeatPeriod", NS)
    assert period is not None
    assert (period.findtext("f:sec", namespaces=NS), period.findtext("f:nanosec", namespaces=NS)) == ("0", "50000000")


def test_graph_processes_get_it_unless_one_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("FASTRTPS_DEFAULT_PROFILES_FILE", raising=False)
    assert ros_isolation_env(7)["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(FASTDDS_PROFILE)
    monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", "/etc/integrator/profile.xml")
    assert ros_isolation_env(7)["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/etc/integrator/profile.xml"


@pytest.mark.ros
def test_this_fast_dds_reads_it(tmp_path: Path, ros_env: dict[str, str]) -> None:
    broken = tmp_path / "broken.xml"
    broken.write_text(FASTDDS_PROFILE.read_text().replace("</times>", "<times>"))
    seen = {}
    for name, path in (("shipped", FASTDDS_PROFILE), ("broken", broken)):
        env = {**ros_env, "FASTRTPS_DEFAULT_PROFILES_FILE": str(path)}
        res = subprocess.run(
            [sys.executable, "-c", PUBLISH_ONCE], env=env, capture_output=True, text=True, timeout=120, check=False
        )
        assert res.returncode == 0, res.stderr[-2000:]
        seen[name] = res.stdout + res.stderr
    assert "XMLPARSER" not in seen["shipped"], seen["shipped"][-2000:]
    assert f"Error parsing '{broken}'" in seen["broken"], seen["broken"][-2000:]
