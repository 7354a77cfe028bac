"""The summary of a locomotive's ``traction run``: the run's record check, one row per axle, the vehicle's
tractive effort used against the adhesion available.

Per axle (from its monitor's and controller's own summaries, and its ``/axle<i>/plant/state`` in the bag):
vibration events and when the first began, the peak T67 envelope, the largest indirect-wheel slip, the
torque its passive readhesion took away, its controller's state transitions, the wheelset shaft's Miner
damage. For the vehicle (from
``vehicle/traction``): the mean tractive effort demanded, applied and available (``sum mu_max,i N_i``), the
share of the available one applied, and the tractive impulse ``int sum F_i dt`` (what moved the train).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from traction_bringup.scenario import Scenario
from traction_bringup.summary import record_check, run_fields, status_text
from traction_contract import PLANT_STATE, VEHICLE_TRACTION
from traction_runtime.strict_json import dumps as json_dumps


def _from_bag(bag: Path, n_axles: int, dt_s: float) -> tuple[list[float], dict[str, float]]:
    """Each axle's largest ``|indirect slip|`` and the vehicle's tractive-effort figures, read from ``bag``."""
    from traction_monitor.bag import decoded

    slip = [0.0] * n_axles
    demanded: list[float] = []
    applied: list[float] = []
    available: list[float] = []
    for topic, raw, m in decoded(bag, PLANT_STATE, VEHICLE_TRACTION):
        if topic is VEHICLE_TRACTION:
            demanded.append(m.tractive_effort_demanded_n)
            applied.append(m.tractive_effort_applied_n)
            available.append(m.tractive_effort_available_n)
            continue
        axle = int(raw.topic.split("/")[1].removeprefix("axle"))
        slip[axle - 1] = max(slip[axle - 1], abs(m.indirect_wheel_slip_m_s))
    a, av = np.asarray(applied), np.asarray(available)
    te = {
        "mean_demanded_kn": float(np.mean(demanded)) / 1e3 if demanded else 0.0,
        "mean_applied_kn": float(a.mean()) / 1e3 if a.size else 0.0,
        "mean_available_kn": float(av.mean()) / 1e3 if av.size else 0.0,
        "used_of_available": float(a.sum() / av.sum()) if av.size and av.sum() > 0 else 0.0,
        "impulse_kns": float(a.sum()) * dt_s / 1e3,
    }
    return slip, te


def _groups(scenario: Scenario) -> dict[int, int]:
    """Under group axle control each axle's inverter group (1-based), else empty."""
    if not scenario.n_groups:
        return {}
    from traction_plant.vehicle import load_vehicle

    vehicle = load_vehicle(str(scenario.vehicle_parameters["vehicle"]))
    return {a: g for g, members in enumerate(vehicle.groups, start=1) for a in members}


def summarise_vehicle(
    scenario: Scenario,
    bag: Path,
    plant_params: dict[str, Any],
    wall: float,
    outcome: dict[str, Any],
    summaries: dict[str, dict[str, Any]],
    mode: str,
    lifecycle: list[dict[str, Any]],
    topics: list[str],
) -> dict[str, Any]:
    """The summary of a vehicle's run (module docstring), written next to the bag as ``<bag>.summary.json``;
    ``summaries`` are the nodes' own, by label (``plant``, ``axle<i>/monitor``, ``axle<i>/controller``)."""
    plant = summaries.get("plant", {})
    dt_s = float(plant_params.get("dt_s", 1e-3))
    rec = record_check(scenario, bag, plant_params, outcome, plant, topics)
    n = scenario.n_axles
    slips, tractive = _from_bag(bag, n, dt_s) if rec["status"] != "failed" or rec["recorded"] else ([0.0] * n, {})
    axles = []
    group_of = _groups(scenario)
    for i in range(1, n + 1):
        unit = f"group{group_of[i]}" if group_of else f"axle{i}"  # under group control: its inverter's
        mon, ctrl = summaries.get(f"axle{i}/monitor", {}), summaries.get(f"{unit}/controller", {})
        events = mon.get("event_list", [])
        axles.append(
            {
                "axle": i,
                **({"group": group_of[i]} if group_of else {}),
                "vibration_events": mon.get("events", 0),
                "first_event_s": events[0]["start_s"] if events else None,
                "max_t67_amplitude_nm": mon.get("max_t67_amplitude_nm", 0.0),
                "max_indirect_slip_m_s": slips[i - 1],
                "torque_lost_to_passive_readhesion_nms": ctrl.get("passive_torque_reduction_nms", 0.0),
                "state_transitions": len(ctrl.get("transitions", [])),
                "wheelset_shaft_damage": mon.get("t67_damage", 0.0),
            }
        )
    summary: dict[str, Any] = {
        **run_fields(scenario, bag, outcome, rec, mode, wall, plant, dt_s),
        "vehicle": scenario.vehicle_parameters.get("vehicle"),
        "axles": n,
        "control": "group" if scenario.n_groups else "individual",
        "per_axle": axles,
        "tractive_effort": tractive,
        "messages_published_per_topic": rec["expected"],
        "messages_recorded": rec["info"]["message_count"],
        "messages_recorded_per_topic": rec["recorded"],
        "messages_lost": rec["lost"],
        "lifecycle": lifecycle,
    }
    bag.with_suffix(".summary.json").write_text(json_dumps(summary, indent=2))
    return summary


def _seconds(value: float | None) -> str:
    return "      -" if value is None else f"{value:7.2f}"


def format_vehicle_summary(s: dict[str, Any]) -> list[str]:
    """The lines of a vehicle's summary: the run, the per-axle table, the vehicle's tractive effort."""
    status = status_text(s)
    lines = [
        f"{s['scenario']} ({s['figure']}): {s['vehicle']}, {s['axles']} axles ({s.get('control', 'individual')} "
        f"control), {s['simulated_s']:.1f} s simulated "
        f"in {s['wall_s']:.1f} s ({s['realtime_factor']:.2f}x real time); {status}",
        f"  bag: {s['bag']}  ({s['messages_recorded']} messages, lost: {s['messages_lost'] or 'none'})",
        "  axle  events  first s  T67 max kN*m  slip max m/s  passive N*m*s  transitions  damage"
        + ("  group" if s.get("control") == "group" else ""),
    ]
    for a in s["per_axle"]:
        lines.append(
            f"  {a['axle']:4d}  {a['vibration_events']:6d}  {_seconds(a['first_event_s'])}  "
            f"{a['max_t67_amplitude_nm'] / 1e3:12.1f}  "
            f"{a['max_indirect_slip_m_s']:12.2f}  {a['torque_lost_to_passive_readhesion_nms']:13.0f}  "
            f"{a['state_transitions']:11d}  {a['wheelset_shaft_damage']:.2e}"
            + (f"  {a['group']:5d}" if "group" in a else "")
        )
    te = s.get("tractive_effort") or {}
    if te:
        lines.append(
            f"  tractive effort: mean {te['mean_applied_kn']:.0f} kN applied of {te['mean_available_kn']:.0f} kN "
            f"available ({te['used_of_available']:.1%}), {te['mean_demanded_kn']:.0f} kN demanded; impulse "
            f"{te['impulse_kns']:.0f} kN*s"
        )
    return lines
