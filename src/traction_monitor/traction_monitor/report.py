"""``traction report BAG --out DIR``: PNG plots and a Markdown summary of a recorded run.

* ``timeseries.png``: omega_1, T45, omega_6, T67, omega_7, dv_i, T_e and the
  state-machine state on a shared time axis (like Fig. 3.5 / 6.19); the
  monitor's vibration events shaded on T67 (with a legend), the adhesion
  condition's changes marked on every axis and named, the state transitions
  numbered on the state axis;
* ``spectra.png``: amplitude and gradient spectra of the vibration events (Fig. 8.5);
* ``load_cycles.png``: rainflow cycles of T67, amplitude over wheel slip (Fig. 8.4);
* ``report.md``: the run's figures in words: the events; the **segments**
  (:func:`~traction_monitor.analysis.slip_segments`: one adhesion condition
  at one slip level each, with its saturated T67 amplitude - Fig. 3.5's three
  slip levels are one event but three segments); the adhesion-condition
  changes; the state transitions with their causes (``controller/status``).

The analysis is the monitor's core run once over the whole bag.
"""

from __future__ import annotations

import math
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from traction_contract import CONTROLLER_STATUS, DRIVE_INFO, PLANT_STATE
from traction_contract.errors import BagError, ParameterError
from traction_monitor.analysis import (
    VibrationEventDetector,
    amplitude_spectrum,
    gradient_spectrum,
    slip_segments,
)
from traction_monitor.bag import decoded, inspect_bag
from traction_monitor.fatigue import LoadCycleCounter
from traction_runtime.timebase import ns_to_seconds


def _namespace(resolved: str, relative: str) -> str:
    """The namespace of ``resolved`` as a contract topic ``relative``: ``/axle2`` of ``/axle2/plant/state``."""
    return resolved[: -len(relative) - 1]


def _load(bag: Path, recover: bool, namespace: str | None = None) -> dict[str, Any]:
    """The plant's state, the controller's transitions and the drive's info, in one pass over the bag, of the
    axle in ``namespace`` (``None``: the bag's only one; a vehicle's bag names its axles in the error)."""
    rows: list[tuple[float, ...]] = []
    inertia_speeds: list[Any] = []
    states: list[tuple[float, int, str]] = []
    info = None
    seen: set[str] = set()
    for topic, m, msg in decoded(bag, PLANT_STATE, CONTROLLER_STATUS, DRIVE_INFO, recover=recover):
        ns = _namespace(m.topic, topic.name)
        seen.add(ns)
        if namespace is not None and ns != namespace.rstrip("/"):
            continue
        if topic is PLANT_STATE:
            w = msg.inertia_speeds_rad_s
            inertia_speeds.append(w)
            rows.append(
                (
                    ns_to_seconds(m.log_time_ns),
                    w[0],
                    msg.hollow_shaft_torque_nm,
                    msg.wheelset_shaft_torque_nm,
                    msg.indirect_wheel_slip_m_s,
                    msg.electromagnetic_torque_nm,
                    msg.indirect_adhesion_gradient_s_m,
                    msg.step,
                    msg.adhesion_condition,
                )
            )
        elif topic is CONTROLLER_STATUS:
            if not states or states[-1][1] != msg.state:  # a transition (status repeats every period)
                states.append((ns_to_seconds(m.log_time_ns), int(msg.state), str(msg.transition_cause)))
        else:
            info = msg
    if namespace is None and len(seen) > 1:
        axles = ", ".join(sorted(seen))
        raise BagError(f"bag {bag} holds several axles ({axles}): choose one (traction report --axle N)")
    if not rows:
        where = f" in {namespace}" if namespace is not None else ""
        raise BagError(f"bag {bag} has no plant/state messages{where} to report on")
    arr = np.array(rows)
    # wheel speeds: the direct and indirect wheels are named in drive/info; default seed numbers 6, 7
    wheels = {"direct": 5, "indirect": 6}
    if info is not None:
        for i, name in enumerate(info.inertia_names):
            if "direct-driven" in name and "indirect" not in name:
                wheels["direct"] = i
            elif "indirect-driven" in name:
                wheels["indirect"] = i
    speeds = [(w[wheels["direct"]], w[wheels["indirect"]]) for w in inertia_speeds]
    return {"data": arr, "wheels": np.array(speeds), "states": states, "info": info, "wheel_index": wheels}


#: DriveTrainState.ADHESION_* by value
CONDITIONS = {0: "dry", 1: "curve I", 2: "curve II", 3: "curve III", 255: "custom"}
STATE_NAMES = {0: "GO", 1: "PROCEED WITH CAUTION", 2: "STOP", 3: "FAULT"}


def _condition_label(condition: int, t_s: Any, gradient_s_m: Any, start_s: float, end_s: float) -> str:
    """A segment's rail: the named curve, or for a curve from a parameter file (CUSTOM) the median adhesion
    gradient the plant reported over the segment (``dmu/dDv -0.150 s/m``)."""
    if condition in CONDITIONS and condition != 255:
        return CONDITIONS[condition]
    grad = np.asarray(gradient_s_m)[(np.asarray(t_s) >= start_s) & (np.asarray(t_s) <= end_s)]
    return f"dμ/dΔv {float(np.median(grad)):+.3f} s/m" if grad.size else CONDITIONS.get(condition, str(condition))


def condition_changes(t_s: Any, condition: Any) -> list[tuple[float, int, int]]:
    """``(time, from, to)`` wherever the recorded adhesion condition changes."""
    c = np.asarray(condition).astype(int)
    idx = np.flatnonzero(np.diff(c)) + 1
    return [(float(t_s[i]), int(c[i - 1]), int(c[i])) for i in idx]


def format_measured(value: float | None, spec: str) -> str:
    """``value`` by ``spec``, or ``n/a`` where it was not measured (NaN, or ``null`` read back from JSON).

    An event's ``sigma`` is not measured when its envelope rose from 20 % to 80 % of the peak in fewer than
    10 samples (:class:`~traction_monitor.analysis.VibrationEventDetector`).
    """
    return format(value, spec) if value is not None and math.isfinite(value) else "n/a"


def write_report(
    bag: str | Path, out_dir: str | Path, recover: bool = False, namespace: str | None = None
) -> dict[str, Any]:
    """Write the plots and ``report.md`` of the axle in ``namespace`` (``None``: the bag's only axle; a
    vehicle's bag needs one, ``/axle2``); returns the paths and the figures."""
    bag, out = Path(bag), Path(out_dir)
    loaded = _load(bag, recover, namespace)  # a bag that cannot be read leaves no output directory behind
    with report_directory(out):
        return _write(bag, loaded, out, recover)


@contextmanager
def report_directory(out: Path) -> Iterator[Path]:
    """``out``, made if need be (:class:`ParameterError` naming it if it cannot be), and removed again if this
    made it and the report written into it fails: a failed report leaves nothing behind."""
    made = not out.is_dir()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError(f"cannot make the report directory {out}: {exc.strerror or exc}") from exc
    try:
        yield out
    except BaseException:
        if made:
            shutil.rmtree(out, ignore_errors=True)
        raise


def _write(bag: Path, loaded: dict[str, Any], out: Path, recover: bool) -> dict[str, Any]:
    """The plots and ``report.md`` of a loaded bag (:func:`_load`) into the existing directory ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = loaded["data"]
    t, w1, t45, t67, dv, te, grad = (d[:, i] for i in range(7))
    cond = d[:, 8].astype(int)
    wd, wi = loaded["wheels"][:, 0], loaded["wheels"][:, 1]
    det = VibrationEventDetector()
    det.feed(t67, dv, grad)
    det.finish()
    cyc = LoadCycleCounter()
    cyc.feed(t67, dv)
    cyc.finish()

    fig, axes = plt.subplots(8, 1, figsize=(11, 14), sharex=True)
    wi_num = loaded["wheel_index"]
    series = [
        (w1, r"$\omega_1$ [rad/s]", "motor speed"),
        (t45 / 1e3, r"$T_{45}$ [kN·m]", "hollow-shaft torque"),
        (wd, rf"$\omega_{wi_num['direct'] + 1}$ [rad/s]", "direct-driven wheel"),
        (t67 / 1e3, r"$T_{67}$ [kN·m]", "wheelset-shaft torque"),
        (wi, rf"$\omega_{wi_num['indirect'] + 1}$ [rad/s]", "indirect-driven wheel"),
        (dv, r"$\Delta v_i$ [m/s]", "slip, indirect-driven wheel"),
        (te / 1e3, r"$T_e$ [kN·m]", "electromagnetic torque"),
    ]
    for ax, (y, label, title) in zip(axes, series, strict=False):
        ax.plot(t, y, lw=0.6)
        ax.set_ylabel(label)
        ax.set_title(title, fontsize=9, loc="left")
        ax.grid(alpha=0.3)
    st = loaded["states"]
    if st:
        ts, ss, _ = zip(*st, strict=True)
        axes[7].step([*ts, t[-1]], [*ss, ss[-1]], where="post")
    axes[7].set_yticks([0, 1, 2, 3], ["GO", "CAUTION", "STOP", "FAULT"])
    axes[7].set_ylabel("state")
    axes[7].set_xlabel("time [s]")
    for k, ev in enumerate(det.events):
        span = "vibration event (monitor's detector)" if k == 0 else None
        axes[3].axvspan(ev.start_s + t[0], ev.end_s + t[0], color="orange", alpha=0.15, label=span)
    changes = condition_changes(t, cond)
    for k, (tc, _, _to) in enumerate(changes):
        for ax in axes:
            ax.axvline(tc, color="purple", ls="--", lw=0.8, label="adhesion condition changes" if k == 0 else None)
    # each condition named inside the top axis, right of where it starts
    starts = [(float(t[0]), int(cond[0]))] + [(tc, to) for tc, _, to in changes] if changes else []
    for tc, to in starts:
        axes[0].annotate(
            CONDITIONS.get(to, str(to)),
            (tc, 0.95),
            xycoords=("data", "axes fraction"),
            xytext=(3, 0),
            textcoords="offset points",
            fontsize=8,
            color="purple",
            va="top",
        )
    for k, (ts_k, state_k, _) in enumerate(st):
        axes[7].annotate(str(k + 1), (ts_k, state_k), fontsize=7, xytext=(2, 2), textcoords="offset points")
    if det.events or changes:
        axes[3].legend(loc="upper left", fontsize=8)
    segments = slip_segments(t, dv, t67, cond)
    for k, g in enumerate(segments):
        axes[5].hlines(
            g.mean_slip_m_s, g.start_s, g.end_s, color="red", lw=2, label="segment: slip level" if k == 0 else None
        )
    if segments:
        axes[5].legend(loc="upper left", fontsize=8)
    fig.suptitle(f"{bag.name}: time series")
    fig.tight_layout()
    ts_path = out / "timeseries.png"
    fig.savefig(ts_path, dpi=90)
    plt.close(fig)

    amp = amplitude_spectrum(det.events)
    gsp = gradient_spectrum(det.events)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    a1.bar(amp.bin_edges[:-1], amp.occurrence_percent, width=0.1, align="edge", edgecolor="k")
    a1.set_xlabel(r"$T_{67}$ peak amplitude relative to the largest event's")
    a1.set_ylabel("occurrence [%]")
    a1.set_title(f"amplitude spectrum ({amp.events} events, E = {amp.expected_value:.2f})")
    a2.bar(gsp.bin_edges[:-1], gsp.occurrence_percent, width=0.01, align="edge", edgecolor="k")
    a2.set_xlabel(r"adhesion gradient $\delta\mu/\delta(\Delta v)$ [s/m]")
    a2.set_ylabel("occurrence [%]")
    a2.set_title(
        f"gradient spectrum ({gsp.events} events; outside: {gsp.below} below {gsp.bin_edges[0]:g}, "
        f"{gsp.above} above {gsp.bin_edges[-1]:g} s/m)"
    )
    fig.tight_layout()
    sp_path = out / "spectra.png"
    fig.savefig(sp_path, dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 5))
    h = cyc.load_histogram.T
    mesh = ax.pcolormesh(cyc.slip_edges_m_s, cyc.amplitude_edges_nm / 1e3, np.where(h > 0, h, np.nan), shading="flat")
    fig.colorbar(mesh, ax=ax, label="cycles")
    ax.set_xlabel(r"wheel slip $\Delta v_i$ [m/s]")
    ax.set_ylabel(r"$T_{67}$ cycle amplitude [kN·m]")
    ax.set_title(f"load-cycle histogram (rainflow, {int(cyc.cycles)} cycles)")
    fig.tight_layout()
    lc_path = out / "load_cycles.png"
    fig.savefig(lc_path, dpi=90)
    plt.close(fig)

    info = inspect_bag(bag, recover=recover)
    lines = [
        f"# Run report: {bag.name}",
        "",
        f"- duration: {info['duration_s']:.3f} s, {info['message_count']} messages on {len(info['topics'])} topics",
        f"- vibration events: {len(det.events)}; T67 amplitude max "
        f"{max((e.peak_amplitude_nm for e in det.events), default=0) / 1e3:.1f} kN·m",
        f"- rainflow cycles of T67: {int(cyc.cycles)}, Miner damage {cyc.damage:.3e}",
        f"- gradient spectrum: {gsp.events} events, {gsp.events - gsp.below - gsp.above} in its bins "
        f"({gsp.bin_edges[0]:g}..{gsp.bin_edges[-1]:g} s/m), {gsp.below} below, {gsp.above} above",
        "",
        "| start [s] | end [s] | peak T67 [kN·m] | f [Hz] | σ [1/s] | gradient [s/m] |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for e in det.events:
        lines.append(
            f"| {e.start_s:.2f} | {e.end_s:.2f} | {e.peak_amplitude_nm / 1e3:.1f} | {e.frequency_hz:.1f} | "
            f"{format_measured(e.sigma_1_s, '.2f')} | {format_measured(e.gradient_s_m, '+.3f')} |"
        )
    lines += [
        "",
        "## Segments (one adhesion condition at one slip level each)",
        "",
        "| start [s] | end [s] | condition | mean slip [m/s] | mean T67 [kN·m] | T67 amplitude [kN·m] | peak [kN·m] |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for g in segments:
        lines.append(
            f"| {g.start_s:.2f} | {g.end_s:.2f} | {_condition_label(g.condition, t, grad, g.start_s, g.end_s)} | "
            f"{g.mean_slip_m_s:.3f} | {g.mean_t67_nm / 1e3:.1f} | {g.amplitude_nm / 1e3:.1f} | {g.peak_nm / 1e3:.1f} |"
        )
    lines += ["", "The amplitude is the median of the T67 envelope over the segment's second half (saturated)."]
    lines += ["", "## Adhesion condition changes", ""]
    lines += [f"- {tc:.3f} s: {CONDITIONS.get(a, str(a))} -> {CONDITIONS.get(b, str(b))}" for tc, a, b in changes]
    if not changes:
        lines.append(f"- none: {CONDITIONS.get(int(cond[0]), str(int(cond[0])))} throughout")
    lines += [
        "",
        "## State transitions (controller/status)",
        "",
        "| # | time [s] | state | cause |",
        "| --- | --- | --- | --- |",
    ]
    for k, (ts_k, state_k, cause) in enumerate(st):
        lines.append(f"| {k + 1} | {ts_k:.3f} | {STATE_NAMES.get(state_k, str(state_k))} | {cause or '-'} |")
    if not st:
        lines.append("| - | - | no controller/status in the bag | - |")
    lines += [
        "",
        "![time series](timeseries.png)",
        "",
        "![spectra](spectra.png)",
        "",
        "![load cycles](load_cycles.png)",
    ]
    md = out / "report.md"
    md.write_text("\n".join(lines) + "\n")
    return {
        "timeseries": str(ts_path),
        "spectra": str(sp_path),
        "load_cycles": str(lc_path),
        "markdown": str(md),
        "events": len(det.events),
        "gradient_spectrum": {"events": gsp.events, "underflow": gsp.below, "overflow": gsp.above},
        "segments": [asdict(g) for g in segments],
        "condition_changes": [{"time_s": tc, "from": a, "to": b} for tc, a, b in changes],
        "transitions": [{"time_s": ts_k, "state": state_k, "cause": c} for ts_k, state_k, c in st],
    }
