"""The report of a locomotive's bag: one panel set per axle, and the vehicle's totals (``traction report``).

Each axle ``/axle<i>`` of the bag gets the one-axle report (:func:`traction_monitor.report.write_report`) in
``<out>/axle<i>/``; the vehicle gets ``vehicle.png`` (from ``vehicle/traction``: the tractive effort demanded,
applied and available, each axle's load and tractive force over time) and ``report.md``, a table of the axles
(events, peak T67 envelope, rainflow damage, transitions) that links each axle's report.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from traction_contract import PLANT_STATE, VEHICLE_TRACTION
from traction_contract.errors import BagError
from traction_runtime.timebase import ns_to_seconds


def axle_namespaces(bag: str | Path, recover: bool = False) -> list[str]:
    """The namespaces of the bag's ``plant/state`` topics, axle by axle (``/axle1``, ``/axle2``, ...; a one-axle
    bag's single one, possibly ``""``)."""
    from traction_monitor.bag import index_bag

    found = [t[: -len(PLANT_STATE.name) - 1] for t in index_bag(bag, recover=recover).topics if PLANT_STATE.matches(t)]

    def order(ns: str) -> tuple[int, str]:
        digits = "".join(c for c in ns if c.isdigit())
        return int(digits) if digits else 0, ns

    return sorted(found, key=order)


def write_vehicle_report(bag: str | Path, out_dir: str | Path, recover: bool = False) -> dict[str, Any]:
    """Every axle's report and the vehicle's (module docstring); returns the paths and each axle's figures.

    Raises
    ------
    BagError
        The bag holds no ``vehicle/traction`` (not a vehicle's bag) or cannot be read.
    ParameterError
        The output directory cannot be made.
    """
    from traction_monitor.report import report_directory, write_report

    bag, out = Path(bag), Path(out_dir)
    totals = _traction(bag, recover)  # read first: a bag that is no vehicle's leaves no directory behind
    axles = axle_namespaces(bag, recover)
    with report_directory(out):
        per_axle = {ns.strip("/"): write_report(bag, out / ns.strip("/"), recover, ns) for ns in axles}
        png = _plot(totals, out / "vehicle.png")
        md = _markdown(bag, per_axle, totals, out / "report.md")
    return {"vehicle": str(png), "markdown": str(md), "axles": per_axle}


def _traction(bag: Path, recover: bool) -> dict[str, Any]:
    from traction_monitor.bag import decoded

    t, demanded, applied, available, loads, forces = [], [], [], [], [], []
    for _, raw, m in decoded(bag, VEHICLE_TRACTION, recover=recover):
        t.append(ns_to_seconds(raw.log_time_ns))
        demanded.append(m.tractive_effort_demanded_n)
        applied.append(m.tractive_effort_applied_n)
        available.append(m.tractive_effort_available_n)
        loads.append(np.asarray(m.axle_loads_n))
        forces.append(np.asarray(m.axle_tractive_forces_n))
    if not t:
        raise BagError(f"bag {bag} holds no vehicle/traction: not a vehicle's bag (traction report --axle N)")
    return {
        "t_s": np.asarray(t),
        "demanded_n": np.asarray(demanded),
        "applied_n": np.asarray(applied),
        "available_n": np.asarray(available),
        "loads_n": np.asarray(loads),
        "forces_n": np.asarray(forces),
    }


def _plot(totals: dict[str, Any], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = totals["t_s"]
    fig, axes = plt.subplots(3, 1, figsize=(11, 9), sharex=True)
    for key, label in (
        ("demanded_n", "demanded"),
        ("applied_n", "applied"),
        ("available_n", r"available $\sum\mu_{max}N$"),
    ):
        axes[0].plot(t, totals[key] / 1e3, label=label)
    axes[0].set_ylabel("tractive effort [kN]")
    axes[0].legend(loc="lower right")
    for i in range(totals["loads_n"].shape[1]):
        axes[1].plot(t, totals["loads_n"][:, i] / 1e3, label=f"axle {i + 1}")
        axes[2].plot(t, totals["forces_n"][:, i] / 1e3, label=f"axle {i + 1}")
    axes[1].set_ylabel("axle load N [kN]")
    axes[2].set_ylabel("tractive force F [kN]")
    axes[1].legend(loc="lower left", ncol=4)
    axes[2].set_xlabel("t [s]")
    axes[0].set_title("vehicle/traction")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _markdown(bag: Path, per_axle: dict[str, dict[str, Any]], totals: dict[str, Any], path: Path) -> Path:
    applied, available = totals["applied_n"], totals["available_n"]
    dt = float(np.median(np.diff(totals["t_s"]))) if len(totals["t_s"]) > 1 else 0.0
    lines = [
        f"# Vehicle report: {bag.name}",
        "",
        f"- axles: {len(per_axle)}; tractive effort mean {applied.mean() / 1e3:.0f} kN applied of "
        f"{available.mean() / 1e3:.0f} kN available ({applied.sum() / available.sum():.1%}); impulse "
        f"{applied.sum() * dt / 1e3:.0f} kN·s",
        "",
        "| axle | vibration events | transitions | report |",
        "| --- | --- | --- | --- |",
    ]
    for name, rep in per_axle.items():
        lines.append(f"| {name} | {rep['events']} | {len(rep['transitions'])} | [{name}]({name}/report.md) |")
    lines += ["", "![vehicle](vehicle.png)"]
    path.write_text("\n".join(lines) + "\n")
    return path
