"""The ``traction`` command: one entry point for every user-facing tool.

Subcommands register themselves in :data:`COMMANDS`; each one is a function
``(argparse.Namespace) -> int`` plus an argument-parser builder. Domain
errors end the command with exit code 2 and a one-line message, never a
traceback.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from traction_bringup import __version__
from traction_plant.errors import ParameterError, TractionError
from traction_plant.jsonout import dumps as json_dumps
from traction_plant.supervision import StopSignals
from traction_plant.timebase import ns_to_seconds

Handler = Callable[[argparse.Namespace], int]
Builder = Callable[[argparse.ArgumentParser], None]


def _cmd_interfaces(args: argparse.Namespace) -> int:
    """List the message types of the topic contract with their fields."""
    import traction_msgs.msg as m

    names = sorted(n for n in dir(m) if n[:1].isupper() and not n.startswith("_"))
    for name in names:
        cls = getattr(m, name)
        fields = cls.get_fields_and_field_types()
        print(f"traction_msgs/msg/{name}")
        if args.verbose:
            for field, typ in fields.items():
                print(f"    {typ} {field}")
    return 0


def _build_interfaces(p: argparse.ArgumentParser) -> None:
    p.add_argument("-v", "--verbose", action="store_true", help="also print every field")


def _add_drivetrain_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--drivetrain",
        default="branched",
        metavar="NAME|PATH",
        help="branched, unbranched_rubber, unbranched_curved_tooth, axle_hung, or a YAML file",
    )
    p.add_argument("--rw-ratio", type=float, default=1.0, help="wheel radius ratio r_w' (1 = new)")
    p.add_argument("--cr-ratio", type=float, default=1.0, help="rubber stiffness ratio c_r' (1 = new)")


def _build_modes(p: argparse.ArgumentParser) -> None:
    _add_drivetrain_args(p)
    p.add_argument("--json", action="store_true", help="print a JSON object")


def _cmd_modes(args: argparse.Namespace) -> int:
    """Eigenfrequencies and most-stressed stiffness per mode (seed Tab. 3.1)."""

    from traction_plant.drivetrain import DriveTrain
    from traction_plant.params_io import load_drivetrain

    params = load_drivetrain(args.drivetrain, args.rw_ratio, args.cr_ratio)
    modal = DriveTrain(params).modal_analysis()
    freqs = [round(float(f), 4) for f in modal.frequencies_hz]
    stressed = modal.most_stressed()
    if args.json:
        print(
            json_dumps(
                {
                    "drivetrain": params.name,
                    "wheel_radius_ratio": params.wheel_radius_ratio,
                    "rubber_stiffness_ratio": params.rubber_stiffness_ratio,
                    "frequencies_hz": freqs,
                    "most_stressed": stressed,
                }
            )
        )
        return 0
    rw, cr = params.wheel_radius_ratio, params.rubber_stiffness_ratio
    print(f"{params.name}  (r_w' = {rw:g}, c_r' = {cr:g})")
    print(f"{'mode':>4}  {'frequency/Hz':>12}  most stressed stiffness (energy share)")
    for i, (f, name) in enumerate(zip(freqs, stressed, strict=True), start=1):
        share = "" if name is None else f"{name}  ({modal.energy_shares[:, i - 1].max():.0%})"
        print(f"{i:>4}  {f:>12.2f}  {share or 'rigid body'}")
    return 0


def _build_inspect(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", help="an .mcap file")
    p.add_argument("--json", action="store_true", help="print a JSON object")
    p.add_argument("--recover", action="store_true", help="read a truncated bag up to the damage")


def _cmd_inspect(args: argparse.Namespace) -> int:
    """Topics, types, counts, duration, time range and step gaps of a bag."""

    from traction_monitor.bag import inspect_bag

    info = inspect_bag(args.bag, recover=args.recover)
    if args.json:
        print(json_dumps(info))
        return 0
    t0, t1 = info["start_ns"], info["end_ns"]
    span = "" if t0 is None else f" ({ns_to_seconds(t0):.3f} .. {ns_to_seconds(t1):.3f} s log time)"
    print(f"{info['path']}: {info['message_count']} messages, {info['duration_s']:.3f} s{span}")
    if info.get("recovered"):
        print(f"  recovered: readable up to byte {info['damage_at_byte']}, {info['lost_bytes']} bytes after it lost")
    for topic, t in info["topics"].items():
        steps = ""
        if "first_step" in t:
            gaps = t["step_gaps"]
            steps = f"  steps {t['first_step']}..{t['last_step']}" + (f", gaps {gaps}" if gaps else "")
        print(f"  {topic:32s} {t['type']:40s} {t['count']:8d}{steps}")
    return 0


def _build_record(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="output .mcap file")
    p.add_argument("--topics", nargs="*", default=[], help="topics to record (default: all)")
    p.add_argument("--namespace", default="", help="ROS namespace of the graph")


def _cmd_record(args: argparse.Namespace) -> int:
    """Record the running graph until Ctrl-C (the recorder node in this process)."""
    from traction_monitor.recorder_node import main as recorder_main

    ros_args = ["--ros-args", "-p", f"output:={args.out}"]
    if args.topics:
        ros_args += ["-p", f"topics:=[{','.join(args.topics)}]"]
    if args.namespace:
        ros_args += ["-r", f"__ns:={args.namespace}"]
    return recorder_main(ros_args, signal_exit_code=True)


def _build_replay(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", help="an .mcap file")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--rate", type=float, default=1.0, help="playback speed (1 = recorded timing)")
    mode.add_argument("--fast", action="store_true", help="ignore the timing, paced at --fast-rate")
    p.add_argument("--fast-rate", type=float, default=10_000.0, help="messages per second with --fast")
    p.add_argument("--topics", nargs="*", default=[], help="topics to replay (default: all)")
    p.add_argument("--remap", nargs="*", default=[], metavar="FROM:=TO", help="topic remappings")
    p.add_argument("--recover", action="store_true", help="replay a truncated bag up to the damage")
    p.add_argument(
        "--namespace", default="", help="replay the contract's per-axle topics under this namespace (e.g. /axle2)"
    )
    p.add_argument("--start-s", type=float, default=0.0, help="start of the window, s from the bag's first message")
    p.add_argument("--end-s", type=float, default=math.nan, help="end of the window, s (default: the bag's end)")
    p.add_argument(
        "--loop",
        type=int,
        nargs="?",
        const=0,
        default=1,
        metavar="N",
        help="replay the window N times (no N: until Ctrl-C); each pass republishes the recorded /clock",
    )
    p.add_argument("--no-clock", action="store_true", help="leave out the recorded /clock")
    p.add_argument(
        "--wait-for-subscribers",
        type=int,
        default=1,
        metavar="N",
        help="wait (up to 20 s) until a topic has N matched readers (0: do not wait)",
    )


def _cmd_replay(args: argparse.Namespace) -> int:
    """Publish a bag's topics (raw CDR), /clock included."""

    import rclpy

    from traction_monitor.replay import ReplayOptions, parse_remaps, replay

    opts = ReplayOptions(
        rate=args.rate,
        fast=args.fast,
        topics=args.topics,
        remap=parse_remaps(args.remap),
        recover=args.recover,
        fast_msgs_per_s=args.fast_rate,
        wait_for_subscribers=args.wait_for_subscribers,
        namespace=args.namespace,
        start_s=args.start_s,
        end_s=args.end_s,
        passes=args.loop,
        clock=not args.no_clock,
    )
    from rclpy.signals import SignalHandlerOptions

    from traction_bringup import CLI_ARGS

    rclpy.init(args=CLI_ARGS, signal_handler_options=SignalHandlerOptions.NO)  # SIGINT / SIGTERM: cli.main
    try:
        node = rclpy.create_node("replay", namespace=args.namespace or None)
        counts = replay(node, args.bag, opts)
        print(json_dumps({"replayed": counts}))
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return 0


def _build_scenarios(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print a JSON list")


def _cmd_scenarios(args: argparse.Namespace) -> int:
    """List the shipped scenarios with the seed figure each reproduces."""

    from traction_bringup.scenario import list_scenarios

    items = list_scenarios()
    if args.json:
        print(json_dumps([{"name": n, "figure": f, "description": d} for n, f, d in items]))
    else:
        for n, f, d in items:
            print(f"{n:32s} {f:10s} {d}")
    return 0


def _build_graphs(p: argparse.ArgumentParser) -> None:
    p.add_argument("check", nargs="*", metavar="NAME|PATH", help="validate these graph files (default: list)")
    p.add_argument("--json", action="store_true", help="print JSON")


def _cmd_graphs(args: argparse.Namespace) -> int:
    """List the shipped graph files, or validate the given ones (an error names the file, key and reason)."""
    from traction_bringup.graph import list_graphs, load_graph

    if args.check:
        shown = []
        for item in args.check:
            g = load_graph(item)
            shown.append(
                {
                    "name": g.name,
                    "path": str(g.path),
                    "processes": {p.name: [n.name for n in p.nodes] for p in g.processes},
                }
            )
        print(json_dumps(shown) if args.json else "\n".join(f"{g['path']}: ok {g['processes']}" for g in shown))
        return 0
    items = list_graphs()
    if args.json:
        print(json_dumps([{"name": n, "description": d} for n, d in items]))
    else:
        for n, d in items:
            print(f"{n:16s} {d}")
    return 0


def _build_run(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario name (traction scenarios) or YAML path")
    p.add_argument("--out", default=None, help="bag path (default bags/<scenario>-<UTC>.mcap)")
    p.add_argument("--namespace", default="", help="ROS namespace of the axle, e.g. /axle1")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--processes", action="store_true", help="one OS process per node (the default)")
    mode.add_argument("--single-process", action="store_true", help="all nodes in this process on one executor")
    mode.add_argument(
        "--graph",
        default="",
        metavar="NAME|PATH",
        help="a graph file: the processes and the nodes each hosts (traction graphs; --processes = one_per_node, "
        "--single-process = embedded, onboard = drive | control unit | diagnostics)",
    )
    p.add_argument("--realtime", action="store_true", help="wall-clock pacing with the plant's watchdog")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def _cmd_run(args: argparse.Namespace) -> int:
    """Run a scenario across the nodes, record it, print the summary."""
    from pathlib import Path

    from traction_bringup.graph import load_graph
    from traction_bringup.run import format_summary, run_scenario, run_scenario_single_process
    from traction_bringup.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    out = Path(args.out) if args.out else None
    if scenario.sweep:
        return _run_sweep(args, scenario, out)
    graph = load_graph(args.graph or ("embedded" if args.single_process else "one_per_node"))
    graph.single_axle()  # refused before anything starts: the file, the key, the reason
    if any(p.in_run for p in graph.processes):
        summary = run_scenario_single_process(
            scenario, out=out, namespace=args.namespace, realtime=args.realtime, graph=graph
        )
    else:
        summary = run_scenario(scenario, out=out, namespace=args.namespace, realtime=args.realtime, graph=graph)
    print(json_dumps(summary) if args.json else format_summary(summary))
    if summary["error"]:
        print(f"traction run: error: {summary['error']}", file=sys.stderr)
    return int(summary["exit_code"])


def _run_sweep(args: argparse.Namespace, scenario: Any, out: Path | None) -> int:
    """A ``sweep:`` scenario: one run (and bag) per value, then identified vs. plant per run."""

    from traction_bringup.run import format_summary, run_scenario, run_scenario_single_process, sweep_row

    rows = []
    summaries = []
    for variant in scenario.variants():
        bag = (
            None if out is None else out.with_name(f"{out.stem}-{variant.name.removeprefix(scenario.name + '-')}.mcap")
        )
        if args.single_process:
            s = run_scenario_single_process(variant, out=bag, namespace=args.namespace, realtime=args.realtime)
        else:
            s = run_scenario(variant, out=bag, namespace=args.namespace, realtime=args.realtime)
        summaries.append(s)
        rows.append(sweep_row(variant, s))
        if not args.json:
            print(format_summary(s))
        if s["interrupted"]:
            break
    result = {"scenario": scenario.name, "sweep": rows, "runs": summaries}
    if args.json:
        print(json_dumps(result))
    else:
        print("sweep: identified vs. plant (natural identification, Sec. 4.5; estimation, Sec. 4.4)")
        for r in rows:
            print("  " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in r.items()))
    return max((int(s["exit_code"]) for s in summaries), default=0)


def _build_report(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", help="an .mcap file")
    p.add_argument("--out", required=True, help="output directory for the PNG plots and report.md")
    p.add_argument("--recover", action="store_true", help="report on a truncated bag up to the damage")


def _cmd_report(args: argparse.Namespace) -> int:
    """PNG plots (time series, spectra, load cycles) and a Markdown summary of a bag."""

    from traction_monitor.report import write_report

    print(json_dumps(write_report(args.bag, args.out, recover=args.recover)))
    return 0


def _build_identify(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", help="MCAP bag with drive/feedback (any namespace)")
    p.add_argument("--topic", default="", help="feedback topic (default: the one ending in drive/feedback)")
    p.add_argument("--start-s", type=float, default=0.0, help="skip this much of the record first, s")
    p.add_argument("--duration-s", type=float, default=0.0, help="use at most this much after --start-s (0 = all)")
    p.add_argument("--band-hz", type=float, nargs=2, default=(8.0, 150.0), metavar=("F_MIN", "F_MAX"))
    p.add_argument("--min-snr", type=float, default=3.0, help="peak / median spectrum a mode must exceed")
    p.add_argument("--smoothing-hz", type=float, default=2.0, help="Savitzky-Golay width on the spectrum, Hz")
    p.add_argument("--drivetrain", default="", help="also estimate wear with this design stage (name or YAML)")
    p.add_argument("--recover", action="store_true", help="read a truncated bag up to the damage")
    p.add_argument("--json", action="store_true", help="print a JSON object")


#: the shortest record ``traction identify`` accepts: 0.5 Hz frequency resolution (about 2 % of omega2 at 22 Hz)
IDENTIFY_MIN_WINDOW_S = 2.0


def _cmd_identify(args: argparse.Namespace) -> int:
    """Natural identification (Sec. 4.5) of omega2, omega3 from a bag's motor speed."""

    import numpy as np

    from traction_estimator.estimation import load_design_stage
    from traction_estimator.identification import IdentificationSettings, natural_identification
    from traction_monitor.records import feedback_record

    rec = feedback_record(args.bag, args.topic, recover=args.recover)
    topic, st, w, dt = rec.topic, rec.steps, rec.motor_speed_rad_s, rec.dt_s
    t = rec.stamps_s
    span = float(t[-1] - t[0])
    if not 0.0 <= args.start_s < span:
        raise ParameterError(f"--start-s {args.start_s:g} is outside the record: {topic} covers {span:.2f} s")
    window = span - args.start_s if args.duration_s <= 0 else min(args.duration_s, span - args.start_s)
    if window < IDENTIFY_MIN_WINDOW_S:
        raise ParameterError(
            f"an identification window of {window:.2f} s is too short: its spectrum resolves 1/T = "
            f"{1 / window:.2f} Hz (a 0.5 s window put f2 20 % off); give at least {IDENTIFY_MIN_WINDOW_S:g} s "
            f"(0.5 Hz, about 2 % of omega2)"
        )
    sel = t - t[0] >= args.start_s
    if args.duration_s > 0:
        sel &= t - t[0] < args.start_s + args.duration_s
    gaps = int(np.count_nonzero(np.diff(st[sel]) != 1))
    settings = IdentificationSettings(
        band_hz=(args.band_hz[0], args.band_hz[1]), min_snr=args.min_snr, smoothing_hz=args.smoothing_hz
    )
    res = natural_identification(w[sel], dt, settings)
    out: dict[str, object] = {**res.as_dict(), "topic": topic, "dt_s": dt, "step_gaps": gaps}
    if args.drivetrain:
        stage = load_design_stage(args.drivetrain)
        out.update(stage.estimate(res.omega2_rad_s, res.omega3_rad_s).as_dict())
        out.update(stage.estimate_sigma(res.omega2_rad_s, res.omega3_rad_s, *res.sigma_rad_s))
        warning = stage.extrapolation(res.omega2_rad_s, res.omega3_rad_s)
        out["extrapolated"] = warning is not None
        if warning is not None:
            out["warning"] = warning
            print(f"traction identify: warning: {warning}", file=sys.stderr)
    if args.json:
        print(json_dumps(out))
    else:
        print(f"{topic}: {res.samples} samples ({res.duration_s:.2f} s, dt {dt * 1e3:.3f} ms, {gaps} step gaps)")
        for name, om, sd, snr in (
            ("omega2", res.omega2_rad_s, res.sigma_rad_s[0], res.snr[0]),
            ("omega3", res.omega3_rad_s, res.sigma_rad_s[1], res.snr[1]),
        ):
            tau = 2 * math.pi
            print(f"{name} = {om:.2f} +- {sd:.2f} rad/s ({om / tau:.2f} +- {sd / tau:.2f} Hz, 1 sigma), SNR {snr:.1f}")
        if args.drivetrain:
            print(
                f"J_t' = {out['jt_ratio']:.4f} +- {out['jt_ratio_sigma']:.4f}, "
                f"c_r' = {out['cr_ratio']:.3f} +- {out['cr_ratio_sigma']:.3f}, "
                f"r_w' = {out['rw_ratio']:.4f} +- {out['rw_ratio_sigma']:.4f} (1 sigma, from the frequencies')"
            )
    return 0


def _build_estimate(p: argparse.ArgumentParser) -> None:
    p.add_argument("--drivetrain", default="branched", metavar="NAME|PATH", help="design stage (name or YAML)")
    p.add_argument("--omega2", type=float, required=True, help="identified omega2, rad/s")
    p.add_argument("--omega3", type=float, required=True, help="identified omega3, rad/s")
    p.add_argument("--json", action="store_true", help="print a JSON object")


def _cmd_estimate(args: argparse.Namespace) -> int:
    """Parameter estimation (Sec. 4.4): J_t, c_r', r_w' and the reduced model from omega2, omega3."""

    from traction_estimator.estimation import load_design_stage

    stage = load_design_stage(args.drivetrain)
    est = stage.estimate(args.omega2, args.omega3)
    d: dict[str, Any] = dict(est.as_dict())
    warning = stage.extrapolation(args.omega2, args.omega3)
    d["extrapolated"] = warning is not None
    if warning is not None:
        d["warning"] = warning
        print(f"traction estimate: warning: {warning}", file=sys.stderr)
    if args.json:
        print(json_dumps(d))
    else:
        for k, v in d.items():
            if isinstance(v, float):
                print(f"{k:20s} {v:.6g}")
    return 0


def _build_damping_limit(p: argparse.ArgumentParser) -> None:
    from traction_controller.schemes import REGISTRY

    names = tuple(e.name for e in REGISTRY.values())
    p.add_argument("--drivetrain", default="unbranched_curved_tooth", metavar="NAME|PATH")
    p.add_argument("--scheme", default="standard", choices=names, help="control scheme (Tab. 6.5)")
    p.add_argument("--no-nonlinear", action="store_true", help="skip the two nonlinear-simulation limits (faster)")
    p.add_argument("--json", action="store_true", help="print a JSON object")


def _cmd_damping_limit(args: argparse.Namespace) -> int:
    """Damping limit of a scheme, linearised and in the nonlinear plant, and its encoder-noise torque.

    The scheme's controller is its registry entry's, in the form that faces an event (the virtual filters:
    the yellow pair); the nonlinear limits build a fresh one per run.
    """
    from traction_controller.limits import nonlinear_damping_limit, small_signal_damping_limit
    from traction_controller.linear_analysis import damping_limit, noise_torque_rms
    from traction_controller.schemes import lookup
    from traction_controller.speed import PIParameters
    from traction_controller.tuning import design_model_for
    from traction_plant.errors import ParameterError
    from traction_plant.params_io import load_drivetrain

    params = load_drivetrain(args.drivetrain)
    entry = lookup(args.scheme)
    pi = PIParameters()
    model = design_model_for(params)
    tunings = entry.tune(params, model, pi)
    linear = entry.build(tunings, model, pi).linear()

    def factory() -> object:
        return entry.build(tunings, model, pi).step  # an observer starts at the first measured speed

    out: dict[str, object] = {"drivetrain": params.name, "scheme": args.scheme}
    if entry.note:
        out["note"] = entry.note
    try:
        out["linear_limit_s_per_m"] = damping_limit(params, linear)
        out["noise_torque_rms_nm"] = noise_torque_rms(params, linear)
        out["stable_at_zero_gradient"] = True
    except ParameterError as exc:
        out.update(linear_limit_s_per_m=None, noise_torque_rms_nm=None, stable_at_zero_gradient=False, note=str(exc))
    # small signal (ideal encoder, 500 N*m kick: the linearisation's counterpart) and a large started event
    # with the plant's encoder (4 kN*m kick: clipped at the torque limit, the campaigns' regime); limits.py
    for key, measure in (
        ("nonlinear_limit_s_per_m", small_signal_damping_limit),
        ("nonlinear_limit_with_encoder_s_per_m", nonlinear_damping_limit),
    ):
        out[key] = None
        if args.no_nonlinear or not out["stable_at_zero_gradient"]:
            continue
        try:
            out[key] = measure(params, factory)  # type: ignore[arg-type]
        except ParameterError as exc:
            out["note"] = f"{key}: {exc}"
    if args.json:
        print(json_dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:38s} {v}")
    return 0


def _build_watch(p: argparse.ArgumentParser) -> None:
    p.add_argument("--namespace", default="", help="axle namespace, e.g. /axle1")
    p.add_argument("--rate-hz", type=float, default=5.0, help="screen refresh rate (>= 5 Hz)")
    p.add_argument("--duration-s", type=float, default=0.0, help="stop after this long (0 = until Ctrl-C)")
    p.add_argument("--plain", action="store_true", help="no live screen: print the final view once (logs, tests)")


def _cmd_watch(args: argparse.Namespace) -> int:
    """Live terminal view of the running graph (or of a replay)."""
    from traction_bringup.watch import run_watch

    if args.rate_hz < 5.0:
        from traction_plant.errors import ParameterError

        raise ParameterError(f"--rate-hz must be >= 5, got {args.rate_hz}")
    run_watch(args.namespace, args.rate_hz, args.duration_s, live=not args.plain)
    return 0


def _build_campaign(p: argparse.ArgumentParser) -> None:
    from traction_bringup.campaign import CampaignScheme

    names = ", ".join(s.value for s in CampaignScheme)
    p.add_argument("--events", type=int, default=300, help="slip-stick events per scheme (default 300)")
    p.add_argument("--schemes", default=",".join(s.value for s in CampaignScheme), help=f"comma-separated: {names}")
    p.add_argument("--drivetrain", default="unbranched_curved_tooth", help="drive-train series (default highly-stiff)")
    p.add_argument("--seed", type=int, default=0, help="campaign seed: the event sequence (default 0)")
    p.add_argument("--out", type=Path, default=None, help="output directory (default bags/campaign-<drive>-seed<N>)")
    p.add_argument("--engine", choices=("local", "dask"), default="local", help="local process pool or dask")
    p.add_argument("--scheduler", default=None, help="dask scheduler address (default: a LocalCluster)")
    p.add_argument("--workers", type=int, default=None, help="processes (local) / LocalCluster workers (dask)")
    p.add_argument("--no-plot", action="store_true", help="skip the spectra plot")
    p.add_argument("--json", action="store_true", help="print the table as JSON keyed by scheme")


def _cmd_campaign(args: argparse.Namespace) -> int:
    """Tab. 8.1: N slip-stick events per scheme, resumable, table + spectra (issue 8)."""

    from traction_bringup.campaign import schemes_from, summarise
    from traction_bringup.campaign_runner import CampaignSpec, ResultsFile, plot_spectra, run_campaign, table_text

    spec = CampaignSpec(
        drivetrain=args.drivetrain,
        schemes=tuple(schemes_from([s.strip() for s in args.schemes.split(",") if s.strip()])),
        events=args.events,
        seed=args.seed,
    )
    out = args.out if args.out is not None else Path("bags") / f"campaign-{spec.drivetrain}-seed{spec.seed}"
    results = ResultsFile(out / "results.jsonl", spec.digest, spec.header())
    resumed = len(results.done)
    progress = _campaign_progress(quiet=args.json)
    try:
        with progress as report:
            rows = run_campaign(spec, results, args.engine, args.workers, args.scheduler, report)
    finally:
        results.close()
    table = summarise(rows)
    (out / "table.json").write_text(json_dumps(table, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    plot = None if args.no_plot else plot_spectra(table, out / "spectra.png")
    if args.json:
        print(json_dumps(table, sort_keys=True))
    else:
        print(table_text(table))
        print(f"results: {out / 'results.jsonl'} ({resumed} events resumed), table: {out / 'table.json'}")
        if plot is not None:
            print(f"spectra: {plot}")
    return 0


class _campaign_progress:  # noqa: N801 - used as a context manager factory
    """A rich progress bar with the estimated finish time on stderr (silent with --json or off a terminal)."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet or not sys.stderr.isatty()
        self._bar: Any = None
        self._task: Any = None

    def __enter__(self) -> Callable[[int, int, float], None]:
        if not self.quiet:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn, TimeRemainingColumn

            self._bar = Progress(
                "campaign",
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                "eta",
                TimeRemainingColumn(),
                console=Console(stderr=True),
            )
            self._bar.start()
        return self._report

    def _report(self, done: int, total: int, elapsed_s: float) -> None:
        if self._bar is None:
            return
        if self._task is None:
            self._task = self._bar.add_task("events", total=total, completed=done)
        self._bar.update(self._task, completed=done)

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.stop()


COMMANDS: dict[str, tuple[str, Builder, Handler]] = {
    "report": ("PNG plots and a Markdown summary of a bag", _build_report, _cmd_report),
    "run": ("run a scenario across the nodes, record a bag, print a summary", _build_run, _cmd_run),
    "scenarios": ("list the scenarios", _build_scenarios, _cmd_scenarios),
    "graphs": ("list the graph files, or validate some", _build_graphs, _cmd_graphs),
    "replay": ("publish a bag's topics onto the graph", _build_replay, _cmd_replay),
    "inspect": ("topics, counts, duration and step gaps of a bag", _build_inspect, _cmd_inspect),
    "record": ("record the running graph to MCAP until Ctrl-C", _build_record, _cmd_record),
    "interfaces": ("list the traction_msgs message types", _build_interfaces, _cmd_interfaces),
    "modes": ("modal analysis of a drive-train (Tab. 3.1)", _build_modes, _cmd_modes),
    "identify": (
        "natural identification of omega2, omega3 from a recorded bag (Sec. 4.5)",
        _build_identify,
        _cmd_identify,
    ),
    "watch": (
        "live terminal view of one axle: state, torques, virtual T67, histograms, diagnostics",
        _build_watch,
        _cmd_watch,
    ),
    "damping-limit": (
        "damping limit of a control scheme, two ways, and its noise torque",
        _build_damping_limit,
        _cmd_damping_limit,
    ),
    "estimate": ("wear/ageing and reduced model from omega2, omega3 (Sec. 4.4)", _build_estimate, _cmd_estimate),
    "campaign": (
        "test-run campaign of Tab. 8.1: N slip-stick events per control scheme, table and spectra",
        _build_campaign,
        _cmd_campaign,
    ),
}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="traction", description="Traction control node graph for electric locomotives."
    )
    parser.add_argument("--version", action="version", version=f"traction {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (help_text, builder, handler) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        builder(p)
        p.set_defaults(handler=handler)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``traction`` command; returns the process exit code."""
    args = build_parser().parse_args(argv)
    handler: Handler = args.handler
    # SIGINT and SIGTERM always stop a command, even one started in the background of a script (which
    # inherits SIGINT ignored): `traction run` and `traction record` stop in order and return 130 / 143
    # themselves; the others get KeyboardInterrupt, finish their files in `finally`, and exit 130 / 143
    with StopSignals(raise_first=True) as stop:
        try:
            code = handler(args)
            # a command that caught the interrupt itself (watch) still reports which signal ended it
            return stop.exit_code if stop.requested and code == 0 else code
        except TractionError as exc:
            print(f"traction {args.command}: error: {exc}", file=sys.stderr)
            if getattr(args, "json", False):  # a script reading --json gets the error as JSON too
                print(json_dumps({"status": "error", "command": args.command, "error": str(exc), "exit_code": 2}))
            return 2
        except KeyboardInterrupt:
            print(f"traction {args.command}: interrupted ({stop.name or 'SIGINT'})", file=sys.stderr)
            return stop.exit_code or 130


if __name__ == "__main__":
    sys.exit(main())
