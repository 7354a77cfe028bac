"""``traction resim``: a bag of the current code resimulates bit for bit under every runtime scheme, a changed
parameter is found from the step it acts, and bad input gets one line and exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests._support.runs import run_json, shared_run
from traction_bringup.cli import main as traction_main
from traction_bringup.scenario import scenario_dir

pytestmark = pytest.mark.ros


def _resim(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, dict[str, object]]:
    code = traction_main(["resim", *args, "--json"])
    out = capsys.readouterr().out
    return code, json.loads(out) if out.strip() else {}


def _short_bag(tmp_path: Path, scenario: str, duration_s: float = 3.0) -> Path:
    """A shortened run of a shipped scenario, single process."""
    data = yaml.safe_load((scenario_dir() / f"{scenario}.yaml").read_text())
    data["duration_s"] = duration_s
    path = tmp_path / f"{scenario}.yaml"
    path.write_text(yaml.safe_dump(data))
    bag = tmp_path / f"{scenario}.mcap"
    run_json(str(path), "--single-process", "--out", str(bag))
    return bag


@pytest.mark.parametrize(
    "scenario",
    [
        "fig3_5_slip_levels",  # standard PI
        "fig6_9_active_passive",  # modal state + passive readhesion
        "fig6_9_passive_only",  # passive readhesion only
        "fig6_21_virtual_absorber",
        "fig6_17_virtual_filters",
    ],
)
def test_a_bag_of_the_current_code_resimulates_bit_for_bit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], scenario: str
) -> None:
    if scenario in ("fig3_5_slip_levels", "fig6_9_active_passive"):
        bag, _ = shared_run(scenario, "--single-process")
    else:
        bag = _short_bag(tmp_path, scenario)
    code, out = _resim(capsys, str(bag))
    torque = out["torque_command"]
    assert isinstance(torque, dict)
    assert code == 0, out
    assert torque["max_abs_nm"] == 0.0 and torque["first_step_beyond"] is None
    assert torque["missing_steps"] == 0 and torque["extra_steps"] == 0 and torque["steps_compared"] > 2000
    assert out["transitions_recorded"] == out["transitions_resimulated"] and out["assumed"] == []
    assert out["parameters_from"] == "the bag's provenance"
    # the estimator too: the recorded feedback through today's estimator gives the recorded virtual sensors
    vs = out["virtual_sensors"]
    assert isinstance(vs, dict)
    assert vs["max_abs_nm"] == 0.0 and vs["first_step_beyond"] is None and vs["missing_steps"] == 0
    assert vs["steps_compared"] == torque["steps_compared"] and out["virtual_sensor_status_differs"] == 0


def test_a_changed_parameter_is_found_from_the_step_it_acts(capsys: pytest.CaptureFixture[str]) -> None:
    """fig6_9 runs modal state control from the start (kappa_start_s 0): starting it at 3 s instead makes the
    resimulated T* differ from the first step after step 0 on; the recorded value itself changes nothing."""
    bag, _ = shared_run("fig6_9_active_passive", "--single-process")
    code, out = _resim(capsys, str(bag), "--set", "kappa_start_s=3.0")
    torque = out["torque_command"]
    assert isinstance(torque, dict)
    assert code == 1 and out["verdict"] == "different" and out["overrides"] == {"kappa_start_s": 3.0}
    assert torque["first_step_beyond"] == 1 and torque["max_abs_nm"] > 1000.0
    code, out = _resim(capsys, str(bag), "--set", "kappa_start_s=0.0")
    assert code == 0 and out["verdict"] == "within tolerance"
    # a looser tolerance than the difference makes it pass: the verdict follows --tolerance
    code, out = _resim(capsys, str(bag), "--set", "kappa_start_s=3.0", "--tolerance", "1e9")
    assert code == 0
    # per signal: T*'s alone loosened passes (T~67 is the same, open loop); T~67's alone does not
    code, out = _resim(capsys, str(bag), "--set", "kappa_start_s=3.0", "--tolerance", "torque_command=1e9")
    torque, vs = out["torque_command"], out["virtual_sensors"]
    assert isinstance(torque, dict) and isinstance(vs, dict)
    assert code == 0 and torque["tolerance_nm"] == 1e9 and vs["tolerance_nm"] == 1e-6
    code, out = _resim(capsys, str(bag), "--set", "kappa_start_s=3.0", "--tolerance", "virtual_sensors=1e9")
    assert code == 1


def test_a_changed_estimator_parameter_is_found_in_the_virtual_sensors(capsys: pytest.CaptureFixture[str]) -> None:
    """--set estimator.observer.zeta=0.9 (the bag ran the default): the resimulated T~67 differs from step 1 on,
    while T* (open loop: the controller reads the recorded feedback) stays the same; the verdict is different."""
    bag, _ = shared_run("fig3_5_slip_levels", "--single-process")
    code, out = _resim(capsys, str(bag), "--set", "estimator.observer.zeta=0.9")
    vs, torque = out["virtual_sensors"], out["torque_command"]
    assert isinstance(vs, dict) and isinstance(torque, dict)
    assert code == 1 and out["verdict"] == "different" and out["overrides"] == {"estimator.observer.zeta": 0.9}
    assert vs["first_step_beyond"] == 1 and vs["max_abs_nm"] > 1000.0
    assert torque["max_abs_nm"] == 0.0


def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from rclpy.serialization import serialize_message

    from tests._support.samples import make_sample
    from traction_monitor.bag import BagWriter

    bag, _ = shared_run("fig3_5_slip_levels", "--single-process")
    assert traction_main(["resim", str(bag), "--set", "no_such_key=1"]) == 2
    assert "no_such_key: no such controller parameter" in capsys.readouterr().err
    assert traction_main(["resim", str(bag), "--set", "estimator.no_such_key=1"]) == 2
    assert "estimator.no_such_key: no such estimator parameter" in capsys.readouterr().err
    assert traction_main(["resim", str(bag), "--tolerance", "-1"]) == 2
    assert "--tolerance must be a finite number >= 0, got -1.0" in capsys.readouterr().err
    assert traction_main(["resim", str(bag), "--tolerance", "t67=1"]) == 2
    assert "no signal 't67'; the signals: drive/torque_command, estimator/virtual_sensors" in capsys.readouterr().err
    assert traction_main(["resim", str(bag), "--tolerance", "torque_command=nan"]) == 2
    assert "--tolerance torque_command=VALUE must be a finite number >= 0, got nan" in capsys.readouterr().err
    only_feedback = tmp_path / "feedback.mcap"
    with BagWriter(only_feedback) as w:  # no provenance, no commands
        w.add_topic("/drive/feedback", "traction_msgs/msg/DriveFeedback")
        for k in range(3):
            msg = make_sample("DriveFeedback")
            msg.step = k
            w.write("/drive/feedback", serialize_message(msg), k * 1_000_000)
    assert traction_main(["resim", str(only_feedback)]) == 2
    assert "holds no drive/torque_command" in capsys.readouterr().err
    gapped = tmp_path / "gapped.mcap"
    with BagWriter(gapped) as w:  # steps 3 and 4 lost
        w.add_topic("/drive/feedback", "traction_msgs/msg/DriveFeedback")
        w.add_topic("/drive/torque_command", "traction_msgs/msg/TorqueCommand")
        for k in (0, 1, 2, 5, 6):
            fb, cmd = make_sample("DriveFeedback"), make_sample("TorqueCommand")
            fb.step = cmd.step = k
            w.write("/drive/feedback", serialize_message(fb), k * 1_000_000)
            w.write("/drive/torque_command", serialize_message(cmd), k * 1_000_000)
    assert traction_main(["resim", str(gapped)]) == 2
    err = capsys.readouterr().err
    assert "gapped.mcap: drive/feedback jumps from step 2 to step 5 (2 steps missing)" in err
    assert len(err.strip().splitlines()) == 1
    # a bag without provenance (traction record's, or one from before) is resimulated with the defaults, and
    # says so
    old = tmp_path / "old.mcap"
    with BagWriter(old) as w:
        w.add_topic("/drive/feedback", "traction_msgs/msg/DriveFeedback")
        w.add_topic("/drive/torque_command", "traction_msgs/msg/TorqueCommand")
        for k in range(3):
            fb, cmd = make_sample("DriveFeedback"), make_sample("TorqueCommand")
            fb.step = cmd.step = k
            w.write("/drive/feedback", serialize_message(fb), k * 1_000_000)
            w.write("/drive/torque_command", serialize_message(cmd), k * 1_000_000)
    code, out = _resim(capsys, str(old))
    assert code in (0, 1) and out["parameters_from"] == "the controller's defaults"
    assumed = out["assumed"]
    assert isinstance(assumed, list)
    assert any("records no parameters" in a for a in assumed) and any("no drive/info" in a for a in assumed)
    assert traction_main(["resim", str(tmp_path / "missing.mcap")]) == 2
    assert "missing.mcap" in capsys.readouterr().err


def test_plot_draws_recorded_against_resimulated(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--plot DIR writes T*, T~67 and the state as PNG; what it draws is the recording (read here from the bag
    on its own) against the resimulation, which parts from it at the first step beyond the tolerance."""
    from matplotlib.image import imread

    from traction_bringup.resim import resim
    from traction_contract import TORQUE_COMMAND
    from traction_monitor.bag import decoded

    bag, _ = shared_run("fig6_9_active_passive", "--single-process")
    code, out = _resim(capsys, str(bag), "--set", "kappa_start_s=3.0", "--plot", str(tmp_path / "plots"))
    assert code == 1
    plots = out["plots"]
    assert isinstance(plots, list)
    assert [Path(p).name for p in plots] == ["torque_command.png", "wheelset_shaft_torque.png", "state.png"]
    for p in plots:
        assert Path(p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and imread(p).shape[0] > 300
    result = resim(bag, {"kappa_start_s": "3.0"})
    steps, rec, sim = result.series["torque_command"]
    commands = {int(m.step): float(m.torque_reference_nm) for _, _, m in decoded(bag, TORQUE_COMMAND)}
    assert steps.size == len(commands) and rec.tolist() == [commands[int(k)] for k in steps]
    first = result.torque.first_step_beyond
    assert first is not None
    gap = np.abs(sim - rec)
    assert np.all(gap[steps < first] <= result.torque.tolerance) and gap[steps == first] > result.torque.tolerance
    same = resim(bag)
    for key, (_, a, b) in same.series.items():
        assert np.array_equal(a, b), key  # an unchanged resimulation draws one line over the other
    assert set(np.unique(same.series["state"][1])) <= {0.0, 1.0, 2.0}  # GO, CAUTION, STOP: no FAULT, no NaN


def test_scheme_drivetrain_and_a_truncated_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--scheme is --set scheme=...; --drivetrain refuses a bag of another drive-train, naming both; a truncated
    bag needs --recover and is then compared up to its last answered step."""
    bag, _ = shared_run("fig3_5_slip_levels", "--single-process")
    code, by_scheme = _resim(capsys, str(bag), "--scheme", "virtual_absorber")
    code_set, by_set = _resim(capsys, str(bag), "--set", "scheme=virtual_absorber")
    assert code == code_set == 1 and by_scheme["torque_command"] == by_set["torque_command"]
    assert traction_main(["resim", str(bag), "--drivetrain", "axle_hung"]) == 2
    err = capsys.readouterr().err
    assert "is from drive-train 'branched' (its provenance), not 'axle_hung' (--drivetrain)" in err
    code, out = _resim(capsys, str(bag), "--drivetrain", "branched")
    assert code == 0 and out["assumed"] == []
    full = out["torque_command"]
    assert isinstance(full, dict)
    cut = tmp_path / "cut.mcap"
    data = bag.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    assert traction_main(["resim", str(cut)]) == 2
    assert "truncated" in capsys.readouterr().err
    code, out = _resim(capsys, str(cut), "--recover")
    torque, assumed = out["torque_command"], out["assumed"]
    assert isinstance(torque, dict) and isinstance(assumed, list)
    assert code == 0 and torque["max_abs_nm"] == 0.0 and torque["extra_steps"] == 0
    assert 1000 < torque["steps_compared"] < full["steps_compared"]
    assert any(f"compared up to step {torque['steps_compared'] - 1}" in a for a in assumed), assumed


def test_a_bag_without_provenance_takes_the_drivetrain_of_its_drive_info(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from rclpy.serialization import serialize_message

    from tests._support.samples import make_sample
    from traction_monitor.bag import BagWriter

    old = tmp_path / "old.mcap"
    with BagWriter(old) as w:
        for topic, kind in (("drive/info", "DriveTrainInfo"), ("drive/feedback", "DriveFeedback")):
            w.add_topic(f"/{topic}", f"traction_msgs/msg/{kind}")
        w.add_topic("/drive/torque_command", "traction_msgs/msg/TorqueCommand")
        info = make_sample("DriveTrainInfo")
        info.drivetrain, info.control_period_s = "branched", 0.001
        w.write("/drive/info", serialize_message(info), 0)
        for k in range(3):
            fb, cmd = make_sample("DriveFeedback"), make_sample("TorqueCommand")
            fb.step = cmd.step = k
            w.write("/drive/feedback", serialize_message(fb), (k + 1) * 1_000_000)
            w.write("/drive/torque_command", serialize_message(cmd), (k + 1) * 1_000_000)
    code, out = _resim(capsys, str(old))
    assumed = out["assumed"]
    assert isinstance(assumed, list) and code in (0, 1)
    assert "the controller and estimator designed for drive-train 'branched' (the bag's drive/info)" in assumed
    assert traction_main(["resim", str(old), "--drivetrain", "axle_hung"]) == 2
    assert "is from drive-train 'branched' (its drive/info), not 'axle_hung'" in capsys.readouterr().err


def test_controller_params_go_over_the_recording_and_under_set(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--controller-params FILE (a ROS 2 parameter file, nested names as the shipped controller.yaml's) gives
    the answer --set gives; --set goes over it; an unknown name or a missing file is refused by name."""
    bag, _ = shared_run("fig6_9_active_passive", "--single-process")
    params = tmp_path / "controller.yaml"
    params.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"kappa_start_s": 3.0, "autostart": True}}}))
    code, by_file = _resim(capsys, str(bag), "--controller-params", str(params))
    _, by_set = _resim(capsys, str(bag), "--set", "kappa_start_s=3.0")
    assert code == 1 and by_file["torque_command"] == by_set["torque_command"]
    code, out = _resim(capsys, str(bag), "--controller-params", str(params), "--set", "kappa_start_s=0.0")
    assert code == 0 and out["overrides"] == {"kappa_start_s": 0.0}
    nested = tmp_path / "nested.yaml"
    slips = {"slip_reference": {"slips_m_s": [0.0, 0.5]}}
    nested.write_text(yaml.safe_dump({"controller": {"ros__parameters": slips}}))
    code, out = _resim(capsys, str(bag), "--controller-params", str(nested))
    assert code == 1 and out["overrides"] == {"slip_reference.slips_m_s": [0.0, 0.5]}
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"kp": 1.0}}}))
    assert traction_main(["resim", str(bag), "--controller-params", str(bad)]) == 2
    assert "--controller-params: kp: no such controller parameter" in capsys.readouterr().err
    assert traction_main(["resim", str(bag), "--controller-params", str(tmp_path / "none.yaml")]) == 2
    assert "none.yaml: cannot read it" in capsys.readouterr().err
