"""What produced a bag: the recorder writes its provenance as MCAP metadata and attachments, inspect reads it
back, a bag cut short keeps it, rosbags still opens the file, and a bad provenance file leaves no bag."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from tests._support.runs import shared_run
from traction_bringup.cli import main as traction_main
from traction_contract.errors import ParameterError
from traction_monitor.bag import BagWriter
from traction_monitor.provenance import (
    SCENARIO,
    Provenance,
    load_provenance_file,
    read_provenance,
    write_provenance_file,
)
from traction_monitor.recording import RecorderSettings, Recording

pytestmark = pytest.mark.ros  # the writer reads message definitions from the ROS package index

PROVENANCE = Provenance(
    {"scenario": "fig6_9_active_passive", "version": "0.0.0"},
    {SCENARIO: "name: fig6_9_active_passive\nduration_s: 9.0\n", "parameters.yaml": "controller: {}\n"},
)


def _bag(path: Path, messages: int = 2000) -> Path:
    with BagWriter(path, chunk_size=4096) as bag:
        bag.add_provenance(PROVENANCE)
        bag.add_topic("/axle1/clock_like", "std_msgs/msg/String")
        for k in range(messages):
            bag.write("/axle1/clock_like", b"\x00\x01\x00\x00" + (9).to_bytes(4, "little") + b"step%04d\x00" % k, k)
    return path


def test_round_trip_and_rosbags_opens_the_file(tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader

    bag = _bag(tmp_path / "p.mcap")
    assert read_provenance(bag) == PROVENANCE
    with AnyReader([bag]) as reader:
        assert [c.topic for c in reader.connections] == ["/axle1/clock_like"]
        assert sum(1 for _ in reader.messages()) == 2000


def test_a_bag_cut_short_keeps_its_provenance(tmp_path: Path) -> None:
    bag = _bag(tmp_path / "p.mcap")
    data = bag.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    assert read_provenance(cut) == PROVENANCE


def test_a_bag_without_provenance_says_none(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "none.mcap") as bag:
        bag.add_topic("/t", "std_msgs/msg/String")
    assert read_provenance(tmp_path / "none.mcap") is None
    assert traction_main(["inspect", str(tmp_path / "none.mcap"), "--scenario"]) == 2


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (None, "cannot read it"),
        ("a: [", "not YAML"),
        ("metadata: {scenario: 3}\n", "metadata.scenario: must be a string"),
        ("other: 1\n", "must be a mapping with 'metadata' and 'attachments'"),
    ],
)
def test_bad_provenance_file_names_the_parameter_and_leaves_no_bag(
    tmp_path: Path, text: str | None, message: str
) -> None:
    path = tmp_path / "provenance.yaml"
    if text is not None:
        path.write_text(text)
    with pytest.raises(ParameterError, match="provenance_file") as err:
        load_provenance_file(path)
    assert message in str(err.value)
    out = tmp_path / "never.mcap"
    with pytest.raises(ParameterError):
        Recording(RecorderSettings(output=str(out), provenance_file=str(path)))
    assert not out.exists()


def test_recording_writes_the_provenance_file(tmp_path: Path) -> None:
    path = write_provenance_file(tmp_path / "provenance.yaml", PROVENANCE)
    assert load_provenance_file(path) == PROVENANCE
    rec = Recording(RecorderSettings(output=str(tmp_path / "r.mcap"), provenance_file=str(path)))
    rec.close()
    assert read_provenance(tmp_path / "r.mcap") == PROVENANCE


def test_a_run_bag_says_what_produced_it(capsys: pytest.CaptureFixture[str]) -> None:
    """A ``traction run`` bag carries the scenario file, every node's parameters, the graph and drive-train
    files, the version and the source digest; ``inspect --scenario`` prints the scenario back."""
    from traction_bringup import __version__
    from traction_bringup.campaign import code_digest
    from traction_bringup.scenario import load_scenario

    bag, _ = shared_run("fig6_9_active_passive", "--single-process")
    scenario = load_scenario("fig6_9_active_passive")
    assert traction_main(["inspect", str(bag), "--scenario"]) == 0
    assert capsys.readouterr().out == scenario.path.read_text()
    assert traction_main(["inspect", str(bag), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    meta = info["provenance"]["metadata"]
    assert meta["scenario"] == "fig6_9_active_passive" and meta["drivetrain"] == "branched"
    assert meta["version"] == __version__ and meta["source_digest"] == code_digest()
    assert meta["graph"] == "embedded"
    prov = read_provenance(bag)
    assert prov is not None
    params = yaml.safe_load(prov.attachments["parameters.yaml"])
    assert set(params) == {"recorder", "monitor", "estimator", "controller", "plant"}
    for key, value in scenario.controller_parameters.items():
        assert params["controller"]["ros__parameters"][key] == value
    assert params["recorder"]["ros__parameters"]["output"] == str(bag.resolve())
    assert yaml.safe_load(prov.attachments["graph.yaml"])["name"] == "embedded"
    assert yaml.safe_load(prov.attachments["drivetrain.yaml"])["name"] == "branched"
    assert info["provenance"]["attachments"][SCENARIO] == len(scenario.path.read_bytes())
