"""`traction run`: scenario files, the multi-process graph, the bag and the summary."""

from __future__ import annotations

import itertools
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

from tests._support.runs import EXE, bag_series, host_of, run_json, shared_run, strict_json
from traction_bringup.scenario import list_scenarios, load_scenario, scenario_dir
from traction_contract.errors import ScenarioError


def test_shipped_scenarios_load_and_cite_a_figure() -> None:
    names = [n for n, _f, _d in list_scenarios()]
    assert {  # the scenarios the project reproduces
        "fig3_5_slip_levels",
        "fig3_6_gradients",
        "fig6_5_modal_state",
        "fig6_8_kappa_switching",
        "fig6_9_active_passive",
        "fig6_19_modal_state_passive",
        "fig6_20_mechanical_absorber",
        "fig6_21_virtual_absorber",
        "fig8_1_natural_identification",
        "wear_sweep",
    } <= set(names)
    assert [v.name for v in load_scenario("wear_sweep").variants()] == [
        "wear_sweep-wheel_radius_ratio-1",
        "wear_sweep-wheel_radius_ratio-0.949",
        "wear_sweep-wheel_radius_ratio-0.898",
    ]
    for n in names:
        sc = load_scenario(n)
        assert sc.figure.startswith("Fig.")
        assert sc.plant_parameters["duration_s"] == sc.duration_s


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ({"colour": "red"}, "unknown key(s) colour"),
        (
            {"adhesion": {"conditions": ["soapy"], "starts": [0.0]}},
            "adhesion.conditions[0] = 'soapy'",
        ),
        ({"adhesion": {"wetness": 1}}, "unknown key(s) adhesion.wetness"),
        ({"duration_s": -1}, "duration_s must be in (0, 3600] s, got -1"),
        (
            {"wheel_radius_ratio": 0.5},
            "parameter wheel_radius_ratio must be in [0.8, 1.0], got 0.5",
        ),
        ({"sweep": {"train_mass_kg": [1.0]}}, "sweep.train_mass_kg cannot be swept"),
        ({"sweep": {"wheel_radius_ratio": [1.0, 0.5]}}, "sweep.wheel_radius_ratio value 0.5"),
        ({"adhesion": {"conditions": ["gradient:-0.3"], "starts": [0.0]}}, "too steep"),
        (
            {"controller": {"scheme": "virtual_absorber_case3"}},
            "'virtual_absorber_case3' is an analysis-only scheme",
        ),
    ],
)
def test_bad_scenarios_name_file_key_and_reason(tmp_path: Path, edit: dict[str, object], message: str) -> None:
    data = yaml.safe_load((scenario_dir() / "fig3_5_slip_levels.yaml").read_text())
    data.update(edit)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    assert str(path) in str(exc.value) and message in str(exc.value)


def test_unknown_scenario_lists_the_known_ones() -> None:
    res = subprocess.run([EXE, "run", "fig9_9_teleport"], capture_output=True, text=True, check=False)
    assert res.returncode == 2
    assert "no scenario 'fig9_9_teleport'" in res.stderr and "fig3_5_slip_levels" in res.stderr


@pytest.mark.ros
def test_run_records_every_message_and_summarises(tmp_path: Path) -> None:
    data = yaml.safe_load((scenario_dir() / "fig3_5_slip_levels.yaml").read_text())
    data["duration_s"] = 2.5
    scen = tmp_path / "short.yaml"
    scen.write_text(yaml.safe_dump(data))
    bag = tmp_path / "run.mcap"
    s = run_json(str(scen), "--out", str(bag))
    assert s["messages_lost"] == {} and s["status"] == "ok" and s["exit_code"] == 0
    for topic in (
        "/plant/state",
        "/drive/feedback",
        "/drive/torque_command",
        "/vehicle/speed",
        "/clock",
    ):
        assert s["messages_recorded_per_topic"][topic] == 2501 == s["messages_published_per_topic"][topic]
    # traction run is the lifecycle manager: configure all, activate all with the plant last, shut down in reverse
    steps = [(r["node"], r["transition"]) for r in s["lifecycle"]]
    order = ["recorder", "monitor", "estimator", "controller", "plant"]
    assert steps[:10] == [(n, "configure") for n in order] + [(n, "activate") for n in order]
    assert [n for n, t in steps if t == "shutdown"] == order[::-1]
    bad = [r for r in s["lifecycle"] if not (r["success"] and r["duration_s"] >= 0.0 and "utc" in r)]
    assert not bad, bad
    assert s["vibration_events"] >= 1 and 30e3 < s["max_t67_amplitude_nm"] < 200e3
    assert 0.3 < s["mean_mu_utilisation"] <= 1.0
    # the standard scheme only reports: slip-stick on curve (III) ends in STOP, with the front end's cause
    assert [t["to"] for t in s["state_transitions"]][-1] == "STOP"
    assert "T_r reduction" in s["state_transitions"][-1]["cause"]
    assert s["torque_lost_to_passive_readhesion_nms"] == 0.0
    assert "/estimator/virtual_sensors" in s["messages_recorded_per_topic"]
    assert strict_json(bag.with_suffix(".summary.json").read_text())["bag"] == str(bag)
    from traction_monitor.bag import inspect_bag

    # every node stamps simulation time in a lockstep run (the estimator's model and diagnostics once had
    # the wall clock, and the bag "lasted" 57 years)
    assert inspect_bag(bag)["duration_s"] == pytest.approx(2.5)
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        assert {c.topic for c in reader.connections} >= {
            "/plant/state",
            "/controller/status",
            "/drive/info",
        }


@pytest.mark.serial
@pytest.mark.ros
@pytest.mark.parametrize("shape", ["--processes", "--single-process"])
def test_run_loses_nothing_under_cpu_load(tmp_path: Path, shape: str) -> None:
    """Two busy-looping processes at the same priority on the 2-core machine; the run's
    bag still holds every message the plant published (the manager drains the recorder before stopping it)."""
    data = yaml.safe_load((scenario_dir() / "fig3_5_slip_levels.yaml").read_text())
    data["duration_s"] = 2.5
    scen = tmp_path / "short.yaml"
    scen.write_text(yaml.safe_dump(data))
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        s = run_json(str(scen), shape, "--out", str(tmp_path / "run.mcap"))
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    assert s["messages_lost"] == {}, s["messages_recorded_per_topic"]
    for topic in ("/clock", "/drive/feedback", "/drive/torque_command", "/plant/state", "/estimator/virtual_sensors"):
        assert s["messages_recorded_per_topic"][topic] == 2501


def _commands(bag: Path) -> list[tuple[int, int, int, str, bool]]:
    """``drive/torque_command`` of a bag read by rosbags: step, stamp, T* (exact, as float.hex), saturated."""
    from rosbags.highlevel import AnyReader

    out = []
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic.endswith("drive/torque_command")]
        for conn, _, raw in reader.messages(connections=conns):
            m: Any = reader.deserialize(raw, conn.msgtype)
            stamp = m.header.stamp
            out.append((m.step, stamp.sec, stamp.nanosec, float(m.torque_reference_nm).hex(), bool(m.saturated)))
    return out


@pytest.mark.ros
def test_every_graph_file_gives_the_same_lockstep_run(tmp_path: Path) -> None:
    """Lockstep is deterministic in every shape: the same scenario in the embedded, the
    one-process-per-node and the onboard graph files gives a bit-identical drive/torque_command stream
    (rosbags reads each bag; T* compared as float.hex) and the same physics."""
    data = yaml.safe_load((scenario_dir() / "fig3_6_gradients.yaml").read_text())
    data["duration_s"] = 2.0
    scen = tmp_path / "short.yaml"
    scen.write_text(yaml.safe_dump(data))
    out, commands = {}, {}
    for shape in (["--single-process"], ["--processes"], ["--graph", "onboard"]):
        bag = tmp_path / f"run{'-'.join(shape)}.mcap"
        out[shape[-1]] = run_json(str(scen), *shape, "--out", str(bag))
        commands[shape[-1]] = _commands(bag)
    a, b, c = out["--single-process"], out["--processes"], out["onboard"]
    assert (a["mode"], b["mode"], c["mode"]) == ("single-process", "processes", "graph onboard")
    assert a["messages_lost"] == b["messages_lost"] == c["messages_lost"] == {}
    for key in ("vibration_events", "max_t67_amplitude_nm", "wheelset_shaft_damage", "mean_mu_utilisation"):
        assert a[key] == b[key] == c[key], key
    assert len(commands["onboard"]) == 2001
    assert commands["--single-process"] == commands["--processes"] == commands["onboard"]


@pytest.mark.serial
@pytest.mark.ros
def test_realtime_run_finishes_its_bag_and_says_so(tmp_path: Path) -> None:
    """``--realtime``: wall-clock pacing; whatever the machine keeps up with, the bag is finished and readable."""
    data = yaml.safe_load((scenario_dir() / "fig3_5_slip_levels.yaml").read_text())
    data["duration_s"] = 1.0
    scen = tmp_path / "rt.yaml"
    scen.write_text(yaml.safe_dump(data))
    bag = tmp_path / "rt.mcap"
    # the processes shape does not hold 1 kHz in real time on this 2-core machine: a late command
    # trips the drive's watchdog, which ramps the torque to zero and fails the run, as it must. Either way the
    # run says so and its bag is finished
    s = _realtime_run(scen, bag)
    assert s["mode"] == "processes, realtime"
    # what reaches the recorder in real time depends on the machine's load (discovery, a late start): no count here
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        assert sum(1 for _ in reader.messages()) == s["messages_recorded"]
    # the single-process graph keeps 1 kHz on its EventsExecutor on a quiet machine; on a loaded one a stall of
    # 10 ms trips the watchdog there too (CI 2026-12-21: 1 trip at step 766, the VM 2.5x slow that day), and
    # the run fails, named - whether it holds is the benchmark's figure (benchmarks/graph.py), not a test's
    one = _realtime_run(scen, tmp_path / "one.mcap", "--single-process")
    assert one["mode"] == "single-process, realtime"
    assert one["simulated_s"] == pytest.approx(data["duration_s"])  # a trip ramps the torque; the run goes on
    with AnyReader([tmp_path / "one.mcap"]) as reader:
        assert sum(1 for _ in reader.messages()) == one["messages_recorded"]
        conns = [c for c in reader.connections if c.topic == "/drive/torque_command"]
        commands = sum(1 for _ in reader.messages(connections=conns))
    assert commands >= 0.9 * round(data["duration_s"] / 1e-3)
    # one time base. The stamps were wall time beside a simulation-time /clock (inspect said
    # 1 797 316 173 s), and step 0 was never published (lost: 1 per control topic)
    from traction_monitor.bag import inspect_bag

    info = inspect_bag(tmp_path / "one.mcap")
    assert info["duration_s"] == pytest.approx(data["duration_s"], abs=1e-9), info["duration_s"]
    assert info["topics"]["/plant/state"]["first_step"] == 0 and one["messages_lost"] == {}


def _realtime_run(scenario: Path, bag: Path, *shape: str) -> dict[str, Any]:
    """``traction run SCENARIO --realtime [SHAPE]``: its summary, once it ended ok or failed for the one reason
    a real-time run may fail on a loaded machine - the drive's watchdog, named with its trips and the steps
    ramped (anything else fails the test, with the run's stderr)."""
    cmd = [EXE, "run", str(scenario), "--realtime", *shape, "--out", str(bag), "--json"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    s = dict(strict_json(res.stdout.splitlines()[-1]))
    error = str(s["error"] or "")
    tripped = res.returncode == 2 and s["status"] == "failed" and error.startswith("watchdog: torque commands late")
    assert (res.returncode == 0 and s["status"] == "ok") or tripped, res.stderr[-3000:]
    assert not tripped or (s.get("watchdog") or {}).get("trips", 0) >= 1, s
    return s


def test_a_run_that_named_no_error_still_says_what_went_wrong() -> None:
    """A watchdog trip that recovered (the final health is OK again) and a drive that stopped short of the
    scenario (another run's drive said 'done' on the same domain) each fail the run, named."""
    from traction_bringup.summary import _unfinished

    complete = {"steps": 3000, "watchdog": {"trips": 0, "late_steps": 0, "first_trip_step": None}}
    assert _unfinished(complete, 1e-3, 3.0) == ""
    assert _unfinished({"steps": 3000, "watchdog": None}, 1e-3, 3.0) == ""  # lockstep: no watchdog
    tripped = {"steps": 3000, "watchdog": {"trips": 2, "late_steps": 171, "first_trip_step": 1200}}
    assert _unfinished(tripped, 1e-3, 3.0) == (
        "watchdog: torque commands late, torque ramped to zero: 2 trips (first at step 1200 (1.200 s)), "
        "171 steps ramped toward zero"
    )
    short = _unfinished({"steps": 1, "watchdog": complete["watchdog"]}, 1e-3, 30.0)
    assert short.startswith("the drive stopped at step 1 (0.001 s) of the scenario's 30000 (30 s)"), short


def _commands_recorded(bag: Path) -> int:
    """The ``/drive/torque_command`` messages in the finished chunks of a bag still being written."""
    from traction_contract.errors import TractionError
    from traction_monitor.bag import read_messages

    if not bag.exists() or bag.stat().st_size == 0:
        return 0
    try:
        return sum(1 for m in read_messages(bag, recover=True) if m.topic == "/drive/torque_command")
    except TractionError:  # nothing complete yet
        return 0


def _stalled_run(tmp_path: Path, attempt: int) -> tuple[subprocess.Popen[str], str, str, Path, int]:
    """One real-time onboard run whose control unit is stopped for 0.2 s (SIGSTOP, as a stall would) once the
    bag holds 200 commands; returns the finished process, its output, the bag and its size after the stall."""
    import os
    import signal
    import time

    data = yaml.safe_load((scenario_dir() / "fig3_5_slip_levels.yaml").read_text())
    data["duration_s"] = 8.0
    scen = tmp_path / "rt.yaml"
    scen.write_text(yaml.safe_dump(data))
    bag = tmp_path / f"rt-{attempt}.mcap"
    cmd = [EXE, "run", str(scen), "--graph", "onboard", "--realtime", "--out", str(bag), "--json"]
    run = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        # the stall must come once the controller answers: a watchdog arms on the first command (the start
        # is the no-command-source grace's), and a loaded machine's controller can answer its first step
        # more than a second after the drive's first period. So the recorded part of the bag must hold 200
        # commands (read as a bag still being written, --recover); the scenario's 8 s leave the stall inside
        while _commands_recorded(bag) < 200:
            assert run.poll() is None and time.monotonic() < deadline, run.communicate()[1][-3000:]
            time.sleep(0.05)
        unit = host_of(run.pid, "control_unit")
        assert unit is not None
        os.kill(unit, signal.SIGSTOP)
        time.sleep(0.2)
        os.kill(unit, signal.SIGCONT)
        before = bag.stat().st_size
        assert run.poll() is None, "the run ended before the control unit's stall"
        out, err = run.communicate(timeout=300)
    finally:
        if run.poll() is None:
            run.kill()
    return run, out, err, bag, before


#: stalled runs tried before the test gives up on one whose drive stepped through the stall (below)
STALL_ATTEMPTS = 4


@pytest.mark.serial
@pytest.mark.ros
def test_a_watchdog_trip_that_recovers_still_fails_the_realtime_run(tmp_path: Path) -> None:
    """The control unit stopped for 0.2 s mid-run: the drive's watchdog trips and ramps the torque, the
    commands come back and the run goes on to its end. The final health is OK again, but the run says it
    failed, with the trips counted (it said "ok" before).

    A stopped reader can stop the drive with it: when the control unit's backlog fills the transport's queue
    of its process (seen here in about one run of seven on an idle machine, three of seven with one core
    busy), the drive's publish waits, the drive takes no period during the stall and its watchdog sees no
    late command. Such a run tests nothing of the watchdog; it is recognised by its few late periods and run
    again, up to ``STALL_ATTEMPTS`` times."""
    for attempt in range(STALL_ATTEMPTS):
        run, out, err, bag, before = _stalled_run(tmp_path, attempt)
        summary = dict(strict_json(out.splitlines()[-1]))
        if int(summary.get("watchdog", {}).get("late_steps") or 0) >= 100:
            break
    else:
        pytest.fail(
            f"in {STALL_ATTEMPTS} runs the drive never stepped through the control unit's stall (the last: "
            f"{summary.get('watchdog')}): a stopped control unit stops the drive's publishing"
        )
    s = dict(strict_json(out.splitlines()[-1]))
    assert run.returncode == 2 and s["status"] == "failed", (s.get("watchdog"), err[-3000:])
    assert s["error"].startswith("watchdog: torque commands late, torque ramped to zero: "), s["error"]
    dog = s["watchdog"]
    # how many drive periods the stall spans depends on the machine's scheduling of the drive's timer (a
    # control unit's backlog is answered late after it): the ramp itself is read in the bag
    assert dog["trips"] >= 1 and dog["late_steps"] >= 1 and dog["first_trip_step"] is not None, dog
    assert s["simulated_s"] == pytest.approx(8.0)  # the run went on to its end
    assert bag.stat().st_size > before
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        assert sum(1 for _ in reader.messages()) == s["messages_recorded"]
    # the ramp in the plant's air-gap torque after the first trip (another, shorter trip may come before the
    # stall's): at least 10 steps in a row falling by the watchdog's 50 kN*m/s x 1 ms = 50 N*m, within
    # 30-70 N*m (the actuator's 200 Hz lag takes a few steps to follow a ramp; T_e is no mechanical state)
    te = bag_series(bag, "/plant/state", ("electromagnetic_torque_nm",))["electromagnetic_torque_nm"]
    k0 = int(dog["first_trip_step"])
    longest = streak = 0
    for a, b in itertools.pairwise(te[k0:]):
        streak = streak + 1 if 30.0 <= a - b <= 70.0 else 0
        longest = max(longest, streak)
    assert longest >= 10, (longest, te[k0 : k0 + 60])
    # traction diff against the lockstep run of the same scenario: every step aligned (by the header's step),
    # and the ramp is the difference it shows in the air-gap torque: the real-time drive's far below the
    # lockstep one's after the first trip (the two part within a few steps anyway: a real-time drive takes a
    # command when it comes)
    from traction_bringup.diff import diff

    lockstep = tmp_path / "lockstep.mcap"
    subprocess.run([EXE, "run", str(tmp_path / "rt.yaml"), "--single-process", "--out", str(lockstep)], check=True)
    result = diff(lockstep, bag)
    assert not result.within
    for name, _, d in result.signals:
        if name.startswith(("/drive/torque_command.", "/estimator/virtual_sensors.")):
            # a loaded machine's control unit may take up its first real-time steps late (see _stalled_run):
            # those steps have no answer in the real-time bag, every other one is aligned
            assert d.steps_compared + d.missing_steps == 8001 and d.extra_steps == 0 and d.steps_compared > 4000, d
        else:
            assert d.steps_compared == 8001 and d.missing_steps == d.extra_steps == 0, d
    steps, te_lockstep, te_realtime = result.series["/plant/state.electromagnetic_torque_nm"]
    dte = te_realtime - te_lockstep
    after = dte[steps >= k0]
    # (no bound on the difference before the trip: on a loaded machine the real-time drive's late commands put
    # its T_e kN*m away from the lockstep one's already, -5.5 kN*m in one fresh-clone run; the ramp itself is
    # asserted on the bag above)
    assert after.min() <= -2000.0, after.min()


@pytest.mark.ros
def test_fig3_5_bag_shows_slip_stick_growing_with_slip() -> None:
    """For fig3_5, on the recorded bag: slip-stick at the 2nd mode, amplitude grows with slip."""
    import numpy as np

    bag, _ = shared_run("fig3_5_slip_levels", "--single-process")
    data = bag_series(bag, "/plant/state", ("wheelset_shaft_torque_nm", "indirect_wheel_slip_m_s"))
    t67 = np.array(data["wheelset_shaft_torque_nm"])
    assert t67.size == 9001
    amps = []
    for start in (2.0, 5.0, 8.0):  # the settled end of each slip level (0.6, 0.75, 0.9 m/s)
        seg = t67[round(start * 1000) : round(start * 1000) + 900]
        seg = seg - seg.mean()
        amps.append(0.5 * float(np.ptp(seg)))
        spec = np.abs(np.fft.rfft(seg * np.hanning(seg.size), n=8192))
        f = np.fft.rfftfreq(8192, 1e-3)
        assert float(f[np.argmax(spec)]) == pytest.approx(65.3, rel=0.03)  # the 2nd mode (Tab. 3.1)
    assert amps[0] < amps[1] < amps[2]
    assert amps[0] > 30e3
