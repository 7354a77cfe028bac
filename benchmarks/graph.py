"""The node graph against the middleware floor, in one run on this machine.

* ``ping_pong``: the raw rclpy round trip between two processes - this
  process publishes a ``DriveFeedback`` on ``bench/ping``, ``_skeleton_node.py echo``
  answers with a ``TorqueCommand`` on ``bench/pong`` (the lockstep exchange
  with no work in it); p50 / p99 over ``--round-trips``; on the
  EventsExecutor (the nodes' default) and on the SingleThreadedExecutor;
* ``skeleton``: the graph's messages with no work in them
  (``_skeleton_node.py``: the five processes, their topics, types and QoS,
  the lockstep exchange) - the floor of *this contract* with rclpy on this
  machine, which no implementation of the nodes can beat;
* ``processes`` / ``single_process``: ``traction run SCENARIO`` in both
  shapes (lockstep, as fast as it goes): the real-time factor (simulated /
  wall seconds, whole run and lockstep loop alone) and the wall time per
  1 kHz step of the loop, also as a multiple of the ping-pong p50 (the
  graph's step overhead over the floor); each shape on both executors;
* ``realtime`` / ``realtime_single_process``: ``traction run SCENARIO
  --realtime`` (wall-clock pacing, watchdog) in each shape with a probe node
  in this process: the latency from its receiving ``drive/feedback`` of a
  step to its receiving the ``drive/torque_command`` of the same step,
  p50 / p99, and the steps without a command.

* ``graph_<name>``: ``traction run SCENARIO --graph NAME`` for the graph files ``embedded``,
  ``one_per_node`` and ``onboard``: the lockstep loop's real-time factor and the CPU per control step summed
  over every process of the run (``/proc``, between its 1000th step and 1000 steps before its end);
  ``skeleton_<shape>``: the skeleton in that shape's process layout (the floor of its CPU per step;
  ``skeleton_embedded``: every role on the plant's executor in one process, the floor of the ``embedded`` rows);
  ``skeleton_onboard_realtime``: that skeleton with its plant on a 1 kHz wall-clock timer for
  ``--realtime-seconds`` (the real-time floor of the shape: latency at the plant, CPU per step);
  ``graph_onboard_realtime``: ``onboard`` in real time over ``--realtime-seconds`` (60 by default), the
  latency the drive's own (its publish of a step -> that step's command; no probe, which would add two
  readers), ``graph_onboard_slowed_diagnostics_realtime`` the same with the monitor sleeping 5 ms in every
  callback (``test_callback_delay_s``). Each real-time row also reports the share of the machine's CPU time
  the hypervisor stole during it (``steal_percent``, ``/proc/stat``): on a virtual machine a stolen CPU stalls
  whatever ran on it, a floor no node can move.

Targets: real-time factor >= 1.5 multi-process and >= 2 single-process,
step overhead <= 1.5x the round trip, p99 latency <= 2 ms. Usage:
``python benchmarks/graph.py [--json] [--scenario NAME] [--round-trips N] [--skeleton-steps N]
[--skeleton-repeats N] [--realtime-seconds S] [--graphs-only] [--external-drive-only [--graph G]
[--drive-slice-us US]]``. The graph targets are printed as ``graph targets``.

``external_drive`` (``--external-drive-only``: with the ping-pong and ``skeleton_control_unit_realtime``, the
floor of the same processes at the same nice values and scheduler slices, read from the graph file, its drive
``drive_rt``: the minimal drive's two topics, its latency counted as that drive counts it, from before its
publish calls, whose own time both rows print): the control unit, virtual sensors and diagnostics as shipped
(``--graph control_unit``) against
``examples/minimal_drive.py`` for ``--realtime-seconds``, the drive (and the floor's) at a 0.4 ms scheduler
slice (``--drive-slice-us``, 0 for the kernel's default); then ``skeleton_control_unit_loaded_realtime``, the
*loaded floor*: that skeleton again, each process spending on top, once a step, the CPU its graph process
spent beyond the skeleton's (``_skeleton_node.py``'s ``$SKELETON_WORK_US``; the drive's beyond the
skeleton plant's): what the messages allow at the graph's CPU per step, which tells a gap the nodes' CPU
makes from one their structure makes; targets
``external drive targets``: >= 99.5 % of the steps answered within 2 ms, p99 <= 2 ms, no watchdog trip while
commanded, in a run whose skeleton holds >= 99.9 %.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from _timing import machine_times_s, process_cpu_s, steal_percent

HERE = Path(__file__).resolve().parent
TRACTION = str(Path(sys.executable).parent / "traction")


def ping_pong(round_trips: int, env: dict[str, str]) -> dict[str, float]:
    """Round trips through the echo node in its own process, microseconds (both ends on ``$TRACTION_EXECUTOR``)."""
    import rclpy
    from traction_msgs.msg import DriveFeedback, TorqueCommand

    from traction_contract import COMMAND_SUB_QOS, CONTROL_QOS
    from traction_runtime.executor import EXECUTOR_ENV, make_executor

    echo = subprocess.Popen([sys.executable, str(HERE / "_skeleton_node.py"), "echo"], env=env)
    rclpy.init()
    node = rclpy.create_node("bench_ping")
    ex = make_executor(default=env[EXECUTOR_ENV])
    ex.add_node(node)
    got: dict[str, int] = {"step": -1}
    node.create_subscription(TorqueCommand, "bench/pong", lambda m: got.__setitem__("step", m.step), COMMAND_SUB_QOS)
    pub = node.create_publisher(DriveFeedback, "bench/ping", CONTROL_QOS)
    try:
        deadline = time.monotonic() + 60
        while pub.get_subscription_count() == 0 or node.count_publishers("bench/pong") == 0:
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise TimeoutError("the echo node did not come up in 60 s")
        rtt = np.empty(round_trips)
        warm = 200
        for k in range(-warm, round_trips):
            t0 = time.perf_counter_ns()
            pub.publish(DriveFeedback(step=k + warm, motor_speed_rad_s=1.0))
            while got["step"] != k + warm:
                ex.spin_once(timeout_sec=1.0)
            if k >= 0:
                rtt[k] = (time.perf_counter_ns() - t0) / 1e3
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        echo.terminate()
        echo.wait(10)
    return {"p50_us": float(np.median(rtt)), "p99_us": float(np.percentile(rtt, 99)), "round_trips": round_trips}


def skeleton(steps: int, env: dict[str, str]) -> dict[str, float]:
    """The contract's messages with no work (``_skeleton_node.py``), one process per role: lockstep step time."""
    return skeleton_shape(steps, env, "one_per_node")


#: the skeleton in a graph file's process layout: the passive processes (roles joined by +) and their nice
SKELETON_SHAPES: dict[str, tuple[tuple[str, int], ...]] = {
    "one_per_node": (("controller", 0), ("estimator", 0), ("monitor", 0), ("recorder", 0)),
    "onboard": (("controller+estimator", 0), ("monitor+recorder", 10)),
    "embedded": (),
}
#: the slice the drive process asks for (``traction_bringup.host.set_own_slice``), us: the skeleton's and
#: ``examples/minimal_drive.py``'s, as a drive's deployment sets it (the example itself, plain rclpy, sets none)
DRIVE_SLICE_US = 400
#: the drive's own publish calls (inside its latency): ``examples/minimal_drive.py``'s and ``drive_rt``'s keys
PUBLISH_KEYS = ("publish_p99_ms", "publish_max_ms", "publish_over_1ms_steps")
#: the roles composed with the plant in its own process
SKELETON_WITH_PLANT = {"embedded": "+controller+estimator+monitor+recorder"}


def external_drive_skeleton(graph: str) -> tuple[tuple[str, int, int], ...]:
    """The external drive's floor: the processes of graph file ``graph`` (``control_unit``) as skeleton roles,
    each with its nice value and scheduler slice (the plant_rt role is the drive)."""
    from traction_bringup.graph import load_graph

    return tuple(("+".join(n.kind for n in p.nodes), p.nice, p.slice_us) for p in load_graph(graph).processes)


def _with_slice(slice_us: int, cmd: list[str]) -> list[str]:
    """``cmd`` run at the scheduler slice ``slice_us`` (0: as it is), through ``traction_bringup.sliced``."""
    return [sys.executable, "-m", "traction_bringup.sliced", str(slice_us), *cmd] if slice_us else cmd


def skeleton_shape(
    steps: int,
    env: dict[str, str],
    shape: str,
    realtime: bool = False,
    layout: tuple[tuple[str, int, int], ...] | None = None,
    drive_slice_us: int = 0,
    work_us: tuple[float, ...] = (),
    drive_work_us: float = 0.0,
    realtime_role: str = "plant_rt",
) -> dict[str, Any]:
    """The skeleton (no work) in the process layout of graph file ``shape``: lockstep step time and the CPU
    per step summed over its processes (each passive process's ``/proc`` CPU over the plant's stepping).

    ``realtime``: the plant on a 1 kHz wall-clock timer (``realtime_role``: ``plant_rt``, or ``drive_rt`` for
    an external drive's floor), and its feedback -> command latency (p50, p99, the share of steps within 2 ms):
    the real-time floor of the shape. ``layout``: the passive
    processes as ``(roles, nice, slice_us)`` instead of ``shape``'s; ``drive_slice_us``: the plant's slice.
    ``work_us`` (one per passive process) and ``drive_work_us``: CPU time each spends a step on top of the
    messages (``_skeleton_node.py``'s ``$SKELETON_WORK_US``): the loaded floor. The row's
    ``cpu_ms_per_step_by_process`` has each process's share (by its roles; the plant's as ``drive``)."""
    roles_of = layout or tuple((roles, nice, 0) for roles, nice in SKELETON_SHAPES[shape])
    work = work_us or (0.0,) * len(roles_of)
    passive = [
        subprocess.Popen(
            ["nice", "-n", str(nice), *_with_slice(slice_us, [sys.executable, str(HERE / "_skeleton_node.py"), roles])],
            env={**env, "SKELETON_WORK_US": f"{w:.1f}"},
        )
        for (roles, nice, slice_us), w in zip(roles_of, work, strict=True)
    ]
    try:
        time.sleep(3.0 if passive else 0.0)  # their start-up is not the steps' cost
        before = [process_cpu_s(p.pid) for p in passive]
        machine_before = machine_times_s()
        plant = [
            sys.executable,
            str(HERE / "_skeleton_node.py"),
            (realtime_role if realtime else "plant") + SKELETON_WITH_PLANT.get(shape, ""),
            str(steps),
        ]
        res = subprocess.run(
            _with_slice(drive_slice_us, plant),
            env={**env, "SKELETON_WORK_US": f"{drive_work_us:.1f}"},
            capture_output=True,
            text=True,
            timeout=600,
            check=True,
        )
        after = [process_cpu_s(p.pid) for p in passive]
        stolen = steal_percent(machine_before, machine_times_s())
    finally:
        for p in passive:
            p.send_signal(signal.SIGINT)
        for p in passive:
            p.wait(20)
    got = json.loads(res.stdout.splitlines()[-1])
    cpu = float(got["cpu_s"]) + sum(a - b for a, b in zip(after, before, strict=True))
    wall = float(got["wall_s"])
    by_process = {r: 1e3 * (a - b) / steps for (r, _, _), a, b in zip(roles_of, after, before, strict=True)}
    row: dict[str, Any] = {
        "realtime_factor": steps * 1e-3 / wall,
        "step_us": 1e6 * wall / steps,
        "cpu_ms_per_step": 1e3 * cpu / steps,
        "cpu_ms_per_step_by_process": {**by_process, "drive": 1e3 * float(got["cpu_s"]) / steps},
        "steps": steps,
        "steal_percent": stolen,
    }
    keys = ("p50_ms", "p99_ms", "answered", "within_2_ms_percent", *PUBLISH_KEYS)
    row.update({k: float(got[k]) for k in keys if k in got})
    return row


def graph_run(scenario: str, mode: str, out: Path, env: dict[str, str]) -> dict[str, Any]:
    """``traction run`` in one shape; its summary."""
    res = subprocess.run(
        [TRACTION, "run", scenario, mode, "--out", str(out), "--json"],
        capture_output=True,
        text=True,
        env=env,
        timeout=1800,
        check=False,
    )
    if res.returncode not in (0, 130):
        raise RuntimeError(f"traction run {scenario} {mode} failed:\n{res.stderr[-3000:]}")
    return dict(json.loads(res.stdout.splitlines()[-1]))


def _tree_cpu_s(root: int) -> float:
    """CPU seconds (user + system) of ``root`` and every live descendant (``/proc``)."""
    parent: dict[int, int] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                parent[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
    tree, frontier = {root}, [root]
    while frontier:
        kids = [pid for pid, pp in parent.items() if pp in frontier and pid not in tree]
        tree.update(kids)
        frontier = kids
    total = 0.0
    for pid in tree:
        try:
            total += process_cpu_s(pid)
        except (OSError, ValueError, IndexError):
            continue
    return total


def realtime_latency(
    scenario: str,
    mode: str | list[str],
    out: Path,
    env: dict[str, str],
    realtime: bool = True,
    probe: bool = True,
) -> dict[str, Any]:
    """``traction run MODE [--realtime]``: feedback -> command latency, and the CPU per step of every process of
    the run, sampled between its 1000th step and 1000 steps before its end (start-up and shut-down excluded;
    this process's own CPU is not counted).

    With ``probe`` this process subscribes to both topics (the passive readers' QoS) and stamps each arrival
    with its own clock (latency = command arrival - feedback arrival of the same ``step``; the bag's log times
    are simulation time); it is two more readers of the control loop's topics, in a process of its own that
    competes for the cores. Without it the latency is the drive's own (the run summary's
    ``command_latency_ms``: its publish of a step -> the arrival of that step's command), and the CPU is
    sampled at the plant's 1 Hz ``/diagnostics`` (its ``step``), which adds no per-step reader.
    """
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from traction_msgs.msg import DriveFeedback, TorqueCommand

    from traction_bringup.scenario import load_scenario
    from traction_contract import DIAGNOSTICS, INPUT_QOS, STATUS_QOS
    from traction_runtime.executor import make_executor

    steps = round(load_scenario(scenario).duration_s / 1e-3)
    marks = (1000, max(1001, steps - 1000))
    rclpy.init()
    node = rclpy.create_node("bench_latency_probe")
    # the probe on the EventsExecutor: on the SingleThreadedExecutor it lags behind 2 kHz of arrivals itself
    # and stamps its own backlog (single-process graph: p99 13 ms with it, 0.9 ms without)
    ex = make_executor()
    ex.add_node(node)
    fb: dict[int, int] = {}
    cmd: dict[int, int] = {}
    cpu: dict[int, float] = {}
    shape = [mode] if isinstance(mode, str) else mode
    proc = subprocess.Popen(
        [TRACTION, "run", scenario, *shape, *(["--realtime"] if realtime else []), "--out", str(out), "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        env=env,
    )

    def on_feedback(m: Any) -> None:
        fb.setdefault(m.step, time.perf_counter_ns())
        if m.step in marks and m.step not in cpu:
            cpu[m.step] = _tree_cpu_s(proc.pid)

    seen: list[tuple[int, float]] = []  # (plant step, tree CPU) at each plant health report

    def on_diagnostics(m: Any) -> None:
        for status in m.status:
            values = {kv.key: kv.value for kv in status.values}
            if "published_steps" in values and "step" in values:
                seen.append((int(values["step"]), _tree_cpu_s(proc.pid)))

    if probe:
        node.create_subscription(DriveFeedback, "/drive/feedback", on_feedback, INPUT_QOS)
        node.create_subscription(
            TorqueCommand, "/drive/torque_command", lambda m: cmd.setdefault(m.step, time.perf_counter_ns()), INPUT_QOS
        )
    else:
        node.create_subscription(DiagnosticArray, DIAGNOSTICS.name, on_diagnostics, STATUS_QOS)
    machine_before = machine_times_s()
    try:
        stdout = ""
        while proc.poll() is None:
            ex.spin_once(timeout_sec=0.01)
        stolen = steal_percent(machine_before, machine_times_s())
        stdout = proc.stdout.read() if proc.stdout else ""
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    summary = json.loads(stdout.splitlines()[-1])
    if probe:
        lat = np.array([(cmd[k] - fb[k]) / 1e6 for k in fb if k in cmd])
        # in time: answered within 2 ms at the probe (the plant's watchdog trips at 10 ms: the summary then says
        # failed, with the watchdog's error)
        in_time = int(np.count_nonzero(lat <= 2.0)) if lat.size else 0
        per_step = (cpu[marks[1]] - cpu[marks[0]]) / (marks[1] - marks[0]) if len(cpu) == 2 else float("nan")
        row = {
            "p50_ms": float(np.median(lat)) if lat.size else float("nan"),
            "p99_ms": float(np.percentile(lat, 99)) if lat.size else float("nan"),
            "max_ms": float(lat.max()) if lat.size else float("nan"),
            "matched_steps": int(lat.size),
            "feedback_steps": len(fb),
            "answered_within_2_ms_percent": 100.0 * in_time / max(1, len(fb)),
        }
    else:
        window = [(k, c) for k, c in seen if marks[0] <= k <= marks[1]]
        (k0, c0), (k1, c1) = (window[0], window[-1]) if len(window) >= 2 else ((0, 0.0), (0, float("nan")))
        per_step = (c1 - c0) / (k1 - k0) if k1 > k0 else float("nan")
        drive = summary.get("command_latency_ms") or {}
        row = {
            "p50_ms": float(drive.get("p50_ms", float("nan"))),
            "p99_ms": float(drive.get("p99_ms", float("nan"))),
            "max_ms": float(drive.get("max_ms", float("nan"))),
            "matched_steps": int(drive.get("steps_answered", 0)),
            "feedback_steps": int(drive.get("steps_sent", 0)),
            "answered_within_2_ms_percent": float(drive.get("within_limit_percent", float("nan"))),
        }
    row.update(
        {
            "latency_at": "probe" if probe else "drive",
            # the machine's CPU time the hypervisor took over the run (a stolen virtual CPU stalls whatever ran)
            "steal_percent": stolen,
            "cpu_ms_per_step": 1e3 * per_step,
            "status": summary.get("status"),
            "error": summary.get("error"),
            # real time: the drive's watchdog trips (a trip that recovered fails the run too)
            "watchdog_trips": (summary.get("watchdog") or {}).get("trips"),
            "realtime_factor": summary["realtime_factor"],
            "stepping_realtime_factor": summary.get("stepping_realtime_factor"),
        }
    )
    return row


#: the graph files measured as rows
GRAPHS = ("embedded", "one_per_node", "onboard")


def _long_scenario(scenario: str, seconds: float, directory: Path) -> Path:
    """``scenario`` stretched to ``seconds`` of simulated time (its last adhesion and driver values held)."""
    import yaml

    from traction_bringup.scenario import load_scenario, scenario_dir

    load_scenario(scenario)
    data = yaml.safe_load((scenario_dir() / f"{scenario}.yaml").read_text())
    data["duration_s"] = seconds
    path = directory / f"{scenario}_{seconds:g}s.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _slowed_onboard(directory: Path, delay_s: float) -> Path:
    """``onboard.yaml`` with the monitor slowed on purpose: ``test_callback_delay_s`` in every callback."""
    import yaml

    from traction_bringup.graph import graph_dir

    data = yaml.safe_load((graph_dir() / "onboard.yaml").read_text())
    data["name"] = "onboard_slowed_diagnostics"
    for proc in data["processes"]:
        proc["nodes"] = [
            {"node": n, "parameters": {"test_callback_delay_s": delay_s}} if n == "monitor" else n
            for n in proc["nodes"]
        ]
    path = directory / "onboard_slowed_diagnostics.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def graph_rows(scenario: str, realtime_s: float, env: dict[str, str], floor_us: float) -> dict[str, Any]:
    """Each graph file: lockstep loop real-time factor and CPU per control step (all processes); ``onboard``
    in real time over ``realtime_s`` (plain, and with its diagnostics slowed on purpose)."""
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        for name in GRAPHS:
            lock = realtime_latency(scenario, ["--graph", name], t / f"{name}.mcap", env, realtime=False)
            out[f"graph_{name}"] = row = {
                "stepping_realtime_factor": lock["stepping_realtime_factor"],
                "realtime_factor": lock["realtime_factor"],
                "cpu_ms_per_step": lock["cpu_ms_per_step"],
                "status": lock["status"],
            }
            print(
                f"graph {name:24s} lockstep loop x{row['stepping_realtime_factor']:.2f} real time, "
                f"CPU {row['cpu_ms_per_step']:.3f} ms per step (all processes, steady state)"
            )
        long = _long_scenario(scenario, realtime_s, t)
        slowed = str(_slowed_onboard(t, 0.005))
        for key, graph in (("onboard", "onboard"), ("onboard_slowed_diagnostics", slowed)):
            # the drive's own latency (no probe: two more readers of the loop's topics would load it)
            lat = realtime_latency(str(long), ["--graph", graph], t / f"rt_{key}.mcap", env, probe=False)
            lat["p50_over_ping_pong_p50"] = 1e3 * lat["p50_ms"] / floor_us
            out[f"graph_{key}_realtime"] = lat
            print(
                f"graph {key:32s} real time {realtime_s:g} s: p50 {lat['p50_ms']:.2f} ms "
                f"({lat['p50_over_ping_pong_p50']:.1f}x ping-pong), p99 {lat['p99_ms']:.2f} ms, "
                f"max {lat['max_ms']:.1f} ms, "
                f"{lat['answered_within_2_ms_percent']:.2f} % of {lat['feedback_steps']} steps answered within 2 ms, "
                f"CPU {lat['cpu_ms_per_step']:.3f} ms per step, "
                f"watchdog trips {lat['watchdog_trips']}, status {lat['status']}, "
                f"{lat['steal_percent']:.1f} % of the machine's CPU time stolen by the hypervisor"
            )
    return out


def _children(root: int) -> dict[int, str]:
    """pid -> command line of ``root``'s live descendants (``/proc``)."""
    out: dict[int, str] = {}
    frontier = [root]
    while frontier:
        kids = []
        for d in Path("/proc").iterdir():
            if not d.name.isdigit():
                continue
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) in frontier:
                    kids.append(int(d.name))
                    out[int(d.name)] = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except (OSError, ValueError, IndexError):
                continue
        frontier = kids
    return out


DRIVE_ARGS = ("--until-controller-leaves",)


def graph_processes(graph: str) -> tuple[str, ...]:
    """The process names of graph file ``graph`` (each one's CPU is reported)."""
    from traction_bringup.graph import load_graph

    return tuple(p.name for p in load_graph(graph).processes)


def external_drive_row(
    scenario: str, seconds: float, env: dict[str, str], graph: str = "control_unit", drive_slice_us: int = 0
) -> dict[str, Any]:
    """``traction run SCENARIO --graph control_unit --duration SECONDS`` against ``examples/minimal_drive.py``
    (plain rclpy, 1 kHz on the wall clock, a process of its own): the drive's own latency (its publish of a
    step -> that step's command, over the commanded window), its watchdog trips while commanded, and the CPU
    per 1 ms step of each process: the control unit's host, the diagnostics' host, the run's supervisor and
    the drive, from ``/proc`` samples once a second, the slope between 15 s after the run's start and 5 s
    before its end (bring-up and teardown excluded). ``drive_slice_us``: the drive's scheduler slice."""
    drive_cmd = [sys.executable, str(HERE.parent / "examples" / "minimal_drive.py"), "--namespace", "/axle1"]
    drive = subprocess.Popen(
        _with_slice(drive_slice_us, [*drive_cmd, *DRIVE_ARGS, "--duration", str(seconds + 120)]),
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        env=env,
    )
    with tempfile.TemporaryDirectory() as tmp:
        run_cmd = [TRACTION, "run", scenario, "--graph", graph, "--namespace", "/axle1", "--json"]
        run = subprocess.Popen(
            [*run_cmd, "--duration", str(seconds), "--out", str(Path(tmp) / "external.mcap")],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            env=env,
        )
        names = graph_processes(graph)
        samples: list[tuple[float, dict[str, float]]] = []
        t0 = time.monotonic()
        machine_before = machine_times_s()
        while run.poll() is None:
            cpu: dict[str, float] = {"supervisor": process_cpu_s(run.pid)}
            for pid, cmdline in _children(run.pid).items():
                name = next((n for n in names if f"/{n}.json" in cmdline), None)
                if name is not None:
                    try:
                        cpu[name] = process_cpu_s(pid)
                    except (OSError, ValueError, IndexError):
                        continue
            samples.append((time.monotonic() - t0, cpu))
            time.sleep(1.0)
        stolen = steal_percent(machine_before, machine_times_s())
        summary = json.loads((run.stdout.read() if run.stdout else "").splitlines()[-1])
    out_text, _ = drive.communicate(timeout=120)
    report = json.loads(next(x for x in out_text.splitlines() if x.startswith("MINIMAL_DRIVE ")).split(" ", 1)[1])
    end = samples[-1][0]
    window = [(t, c) for t, c in samples if 15.0 <= t <= end - 5.0 and set(names) <= set(c)]
    (ta, ca), (tb, cb) = window[0], window[-1]
    per_step = {k: (cb[k] - ca[k]) / ((tb - ta) * 1e3) * 1e3 for k in (*names, "supervisor")}
    return {
        "p50_ms": report.get("p50_ms"),
        "p99_ms": report.get("p99_ms"),
        "max_ms": report.get("max_ms"),
        "answered_within_2_ms_percent": report.get("within_2ms_percent"),
        "window_steps": report.get("window_steps"),
        "unanswered_in_window": report.get("unanswered_in_window"),
        "watchdog_trips_while_commanded": report.get("watchdog_trips_recovered"),
        "cpu_ms_per_step": per_step,
        "drive_cpu_ms_per_step": report.get("cpu_ms_per_step"),
        "cpu_window_s": [ta, tb],
        "steal_percent": stolen,
        "status": summary.get("status"),
        "error": summary.get("error"),
        "unanswered_while_commanding": (summary.get("drive_steps") or {}).get("unanswered_while_commanding"),
        "stale_feedback_skipped": summary.get("stale_feedback_skipped"),
        # where they were: the controller's line when it answers again after a run of them
        "stale_notes": [w for w in summary.get("log_warnings", []) if "max_feedback_age_s" in w],
        "messages_lost": summary.get("messages_lost"),
        **{k: report.get(k) for k in PUBLISH_KEYS},
    }


def _publish_cost(row: dict[str, Any]) -> str:
    """The drive's own publish calls of a row (inside its latency): p99, maximum, the steps over 1 ms."""
    return (
        f"the drive's publish p99 {row.get('publish_p99_ms') or float('nan'):.2f} ms, max "
        f"{row.get('publish_max_ms') or float('nan'):.1f} ms, "
        f"{row.get('publish_over_1ms_steps') or 0:.0f} steps over 1 ms"
    )


#: ``(key, traction run mode, $TRACTION_EXECUTOR)``: every node runs rclpy's EventsExecutor by default; each shape
#: is measured with the SingleThreadedExecutor too, as the baseline.
RUNS = (
    ("processes", "--processes", "events"),
    ("processes_single_executor", "--processes", "single"),
    ("single_process", "--single-process", "events"),
    ("single_process_single_executor", "--single-process", "single"),
)


def _external_drive_rows(args: argparse.Namespace, env: dict[str, str], out: dict[str, Any], rt_steps: int) -> int:
    """``--external-drive-only``: the floor (the ``control_unit`` skeleton in real time: a no-work drive
    process, control unit, virtual sensors and diagnostics, the same processes at the same nice values) and the
    ``external drive`` row beside it, in one run."""
    layout = external_drive_skeleton(args.graph)
    out["skeleton_control_unit_realtime"] = skr = skeleton_shape(
        rt_steps, env, "control_unit", True, layout, args.drive_slice_us, realtime_role="drive_rt"
    )
    print(
        f"skeleton control_unit real time (no work, {args.realtime_seconds:g} s at 1 kHz): feedback -> command "
        f"p50 {skr['p50_ms']:.2f} ms, p99 {skr['p99_ms']:.2f} ms, {skr['within_2_ms_percent']:.2f} % within 2 ms, "
        f"{_publish_cost(skr)}, "
        f"CPU {skr['cpu_ms_per_step']:.3f} ms per step (all processes), {skr['steal_percent']:.1f} % stolen"
    )
    out["external_drive"] = ext = external_drive_row(
        args.scenario, args.realtime_seconds, env, args.graph, args.drive_slice_us
    )
    out["external_drive"]["graph"], out["external_drive"]["drive_slice_us"] = args.graph, args.drive_slice_us
    cpu = ext["cpu_ms_per_step"]
    print(
        f"external drive (control_unit graph + examples/minimal_drive.py, {args.realtime_seconds:g} s at 1 kHz): "
        f"p50 {ext['p50_ms']:.2f} ms, p99 {ext['p99_ms']:.2f} ms, max {ext['max_ms']:.1f} ms, "
        f"{ext['answered_within_2_ms_percent']:.2f} % of {ext['window_steps']} steps answered within 2 ms, "
        f"{_publish_cost(ext)}, "
        f"watchdog trips while commanded {ext['watchdog_trips_while_commanded']}; CPU per step: control unit "
        f"{cpu['control_unit']:.3f} ms, virtual sensors {cpu['virtual_sensors']:.3f} ms, diagnostics "
        f"{cpu['diagnostics']:.3f} ms, supervisor "
        f"{cpu['supervisor']:.3f} ms, drive {ext['drive_cpu_ms_per_step']:.3f} ms; status {ext['status']}, "
        f"{ext['steal_percent']:.1f} % stolen; {ext['stale_feedback_skipped']} feedback left unanswered as stale"
    )
    # the loaded floor: the same skeleton, each process spending on top the CPU its graph process spent more
    names = graph_processes(args.graph)
    extra = tuple(
        max(0.0, 1e3 * (cpu[n] - skr["cpu_ms_per_step_by_process"][roles]))
        for n, (roles, _, _) in zip(names, layout, strict=True)
    )
    drive_extra = max(0.0, 1e3 * ((ext["drive_cpu_ms_per_step"] or 0.0) - skr["cpu_ms_per_step_by_process"]["drive"]))
    out["skeleton_control_unit_loaded_realtime"] = lo = skeleton_shape(
        rt_steps, env, "control_unit", True, layout, args.drive_slice_us, extra, drive_extra, "drive_rt"
    )
    lo["work_us_per_step"] = {**dict(zip(names, extra, strict=True)), "drive": drive_extra}
    graph_cpu = sum(cpu[n] for n in names) + (ext["drive_cpu_ms_per_step"] or 0.0)
    # a floor at the graph's CPU only when it spent that CPU (on a busier phase its own CPU rose beyond it)
    lo["cpu_within_10_percent_of_graph"] = abs(lo["cpu_ms_per_step"] - graph_cpu) <= 0.1 * graph_cpu
    print(
        "loaded floor (the skeleton, each process spending the CPU per step its graph process spent beyond it: "
        + ", ".join(f"{k} {v:.0f} us" for k, v in lo["work_us_per_step"].items())
        + f"): p50 {lo['p50_ms']:.2f} ms, p99 {lo['p99_ms']:.2f} ms, {lo['within_2_ms_percent']:.2f} % within 2 ms, "
        f"{_publish_cost(lo)}, "
        f"CPU {lo['cpu_ms_per_step']:.3f} ms per step (all processes; the graph's {graph_cpu:.3f}: "
        f"{'matched' if lo['cpu_within_10_percent_of_graph'] else 'NOT matched, no floor at its CPU'}), "
        f"{lo['steal_percent']:.1f} % stolen"
    )
    out["external_drive_targets"] = targets = {
        "floor_holds_99_9_percent": skr["within_2_ms_percent"] >= 99.9,
        "answered_in_time_ge_99_5_percent": (ext["answered_within_2_ms_percent"] or 0.0) >= 99.5,
        "p99_le_2_ms": (ext["p99_ms"] or float("inf")) <= 2.0,
        "no_watchdog_trip": ext["watchdog_trips_while_commanded"] == 0,
    }
    print("external drive targets: " + ", ".join(f"{k} {'met' if v else 'NOT met'}" for k, v in targets.items()))
    if args.json:
        print(json.dumps(out))
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--scenario", default="fig6_8_kappa_switching")
    ap.add_argument("--round-trips", type=int, default=3000)
    ap.add_argument("--skeleton-steps", type=int, default=5000)
    ap.add_argument("--skeleton-repeats", type=int, default=3)
    ap.add_argument("--realtime-seconds", type=float, default=60.0, help="onboard real-time run length, s")
    ap.add_argument("--graphs-only", action="store_true", help="the ping-pong floor and the graph-file rows only")
    ap.add_argument(
        "--external-drive-only",
        action="store_true",
        help="the onboard real-time skeleton and the control unit against examples/minimal_drive.py only",
    )
    ap.add_argument(
        "--graph", default="control_unit", help="--external-drive-only: the control unit's graph file (name or path)"
    )
    ap.add_argument(
        "--drive-slice-us",
        type=int,
        default=DRIVE_SLICE_US,
        help="--external-drive-only: the drive's scheduler slice, us (0: the kernel's default)",
    )
    args = ap.parse_args()
    from traction_bringup.processes import ros_isolation_env
    from traction_runtime.executor import EXECUTOR_ENV

    env = ros_isolation_env()
    os.environ.update(env)  # this process talks on the same isolated graph as the echo node
    os.environ.pop(EXECUTOR_ENV, None)  # each measurement names its executor
    out: dict[str, Any] = {"scenario": args.scenario}
    for ex in ("events", "single"):
        key = "ping_pong" if ex == "events" else "ping_pong_single_executor"
        out[key] = pp = ping_pong(args.round_trips, {**env, EXECUTOR_ENV: ex})
        print(f"{key:30s} (2 processes): p50 {pp['p50_us']:.0f} us, p99 {pp['p99_us']:.0f} us")
    floor_us = out["ping_pong"]["p50_us"]
    rt_steps = round(args.realtime_seconds / 1e-3)
    if args.external_drive_only:
        return _external_drive_rows(args, env, out, rt_steps)
    for shape in SKELETON_SHAPES:
        runs = [skeleton_shape(args.skeleton_steps, env, shape) for _ in range(args.skeleton_repeats)]
        out[f"skeleton_{shape}"] = sk = min(runs, key=lambda r: r["step_us"])
        print(
            f"skeleton {shape:22s} (no work): lockstep x{sk['realtime_factor']:.2f} real time, "
            f"{sk['step_us']:.0f} us per step, CPU {sk['cpu_ms_per_step']:.3f} ms per step (all processes)"
        )
    out["skeleton_onboard_realtime"] = skr = skeleton_shape(rt_steps, env, "onboard", realtime=True)
    print(
        f"skeleton onboard real time      (no work, {args.realtime_seconds:g} s at 1 kHz): feedback -> command "
        f"p50 {skr['p50_ms']:.2f} ms, p99 {skr['p99_ms']:.2f} ms, {skr['within_2_ms_percent']:.2f} % within 2 ms, "
        f"CPU {skr['cpu_ms_per_step']:.3f} ms per step (all processes), {skr['steal_percent']:.1f} % stolen"
    )
    out.update(graph_rows(args.scenario, args.realtime_seconds, env, floor_us))
    rt, slow = out["graph_onboard_realtime"], out["graph_onboard_slowed_diagnostics_realtime"]
    graph_targets = {
        "onboard_answered_in_time_ge_99_9_percent": rt["answered_within_2_ms_percent"] >= 99.9 and rt["status"] == "ok",
        "onboard_p99_le_2_ms": rt["p99_ms"] <= 2.0,
        "onboard_p50_le_2x_ping_pong": rt["p50_over_ping_pong_p50"] <= 2.0,
        "onboard_slowed_diagnostics_p99_le_2_ms": slow["p99_ms"] <= 2.0,
        "onboard_cpu_le_0_6_ms_per_step": rt["cpu_ms_per_step"] <= 0.6,
    }
    graph_targets["onboard_lockstep_loop_ge_2"] = (out["graph_onboard"]["stepping_realtime_factor"] or 0.0) >= 2.0
    graph_targets["embedded_lockstep_loop_ge_3"] = (out["graph_embedded"]["stepping_realtime_factor"] or 0.0) >= 3.0
    out["graph_targets"] = graph_targets
    print("graph targets: " + ", ".join(f"{k} {'met' if v else 'NOT met'}" for k, v in graph_targets.items()))
    if args.graphs_only:
        if args.json:
            print(json.dumps(out))
        return 0
    for ex in ("events", "single"):
        key = "skeleton" if ex == "events" else "skeleton_single_executor"
        # the best of a few runs: the floor is what the machine allows at its quietest
        runs = [skeleton(args.skeleton_steps, {**env, EXECUTOR_ENV: ex}) for _ in range(args.skeleton_repeats)]
        out[key] = sk = min(runs, key=lambda r: r["step_us"])
        sk["step_us_all_runs"] = [r["step_us"] for r in runs]
        sk["step_over_round_trip"] = sk["step_us"] / floor_us
        print(
            f"{key:30s} (5 processes, no work): real-time factor {sk['realtime_factor']:.2f}, "
            f"{sk['step_us']:.0f} us per step = {sk['step_over_round_trip']:.1f}x the round trip "
            f"(best of {', '.join(f'{r:.0f}' for r in sk['step_us_all_runs'])})"
        )
    with tempfile.TemporaryDirectory() as tmp:
        for key, mode, ex in RUNS:
            s = graph_run(args.scenario, mode, Path(tmp) / f"{key}.mcap", {**env, EXECUTOR_ENV: ex})
            steps = round(s["simulated_s"] / 1e-3)
            loop_s = s.get("stepping_wall_s") or s["wall_s"]
            out[key] = {
                "realtime_factor": s["realtime_factor"],
                "wall_s": s["wall_s"],
                # the lockstep loop alone (start-up and shut-down excluded)
                "stepping_realtime_factor": s.get("stepping_realtime_factor"),
                "step_us": 1e6 * loop_s / steps,
                "step_over_round_trip": 1e6 * loop_s / steps / floor_us,
                "messages_lost": s["messages_lost"],
            }
            r = out[key]
            print(
                f"{key:30s} real-time factor {r['realtime_factor']:.2f} "
                f"(loop alone {r['stepping_realtime_factor']:.2f}), "
                f"{r['step_us']:.0f} us per step = {r['step_over_round_trip']:.1f}x the round trip"
            )
        for key, mode in (("realtime", "--processes"), ("realtime_single_process", "--single-process")):
            out[key] = lat = realtime_latency(args.scenario, mode, Path(tmp) / f"{key}.mcap", env)
            print(
                f"{key:30s} feedback -> command p50 {lat['p50_ms']:.2f} ms, p99 {lat['p99_ms']:.2f} ms "
                f"({lat['matched_steps']} of {lat['feedback_steps']} steps answered)"
            )
    targets = {
        "realtime_factor_processes_ge_1_5": out["processes"]["realtime_factor"] >= 1.5,
        "realtime_factor_processes_loop_ge_1_5": (out["processes"]["stepping_realtime_factor"] or 0.0) >= 1.5,
        "realtime_factor_single_ge_2": out["single_process"]["realtime_factor"] >= 2.0,
        "realtime_factor_single_loop_ge_2": (out["single_process"]["stepping_realtime_factor"] or 0.0) >= 2.0,
        "step_overhead_le_1_5x": out["processes"]["step_over_round_trip"] <= 1.5,
        "p99_latency_le_2_ms_processes": out["realtime"]["p99_ms"] <= 2.0,
        "p99_latency_le_2_ms_single_process": out["realtime_single_process"]["p99_ms"] <= 2.0,
    }
    for shape in ("processes", "single_process"):
        out[f"{shape}_speedup_by_events_executor"] = (
            out[shape]["stepping_realtime_factor"] / out[f"{shape}_single_executor"]["stepping_realtime_factor"]
        )
        print(f"{shape}: EventsExecutor x{out[f'{shape}_speedup_by_events_executor']:.2f} over single (loop)")
    out["targets"] = targets
    print("targets: " + ", ".join(f"{k} {'met' if v else 'NOT met'}" for k, v in targets.items()))
    if args.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
