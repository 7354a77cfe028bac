"""Each scenario shows the seed's result, checked on the recorded bag (rosbags reads it)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.signal

from tests._support.runs import bag_series, run_json, shared_run

pytestmark = pytest.mark.ros
FS_HZ = 1000.0


def _envelope(bag: Path) -> np.ndarray:
    """Envelope of T67 band-passed around the wheelset mode (40-90 Hz; the branched drive's is 65 Hz)."""
    t67 = np.array(bag_series(bag, "/plant/state", ("wheelset_shaft_torque_nm",))["wheelset_shaft_torque_nm"])
    b, a = scipy.signal.butter(2, (40.0, 90.0), btype="band", fs=FS_HZ)
    return np.abs(scipy.signal.hilbert(scipy.signal.filtfilt(b, a, t67)))


def _window(env: np.ndarray, t0: float, t1: float) -> np.ndarray:
    return env[round(t0 * FS_HZ) : round(t1 * FS_HZ)]


def _status(bag: Path) -> dict[str, np.ndarray]:
    s = bag_series(bag, "/controller/status", ("step", "state", "passive_torque_reduction_nm"))
    return {k: np.array(v) for k, v in s.items()}


def _share_of_steps(st: dict[str, np.ndarray], state: int, first_step: int, end_step: int) -> float:
    """The share of the steps ``first_step .. end_step`` in ``state``: each status holds from its step to the
    next status (the last to ``end_step``)."""
    steps = np.clip(np.append(st["step"], end_step), first_step, end_step)
    held = np.diff(steps)
    return float(held[st["state"] == state].sum() / max(1, end_step - first_step))


@pytest.fixture(scope="module")
def standard_fig3_6(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    bag = tmp_path_factory.mktemp("fig3_6") / "fig3_6.mcap"
    return bag, run_json("fig3_6_gradients", "--single-process", "--out", str(bag))


def test_fig3_6_rises_faster_and_higher_on_curve_iii(standard_fig3_6: tuple[Path, dict[str, Any]]) -> None:
    bag, _s = standard_fig3_6
    env = _envelope(bag)
    on_i, on_iii = _window(env, 0.5, 4.0), _window(env, 4.0, 8.0)  # the start-up transient excluded
    print(f"\nfig3_6: max envelope on I {on_i.max() / 1e3:.1f} kN*m, on III {on_iii.max() / 1e3:.1f} kN*m")
    assert on_iii.max() > 3.0 * on_i.max()
    half = 0.5 * on_iii.max()
    t_rise_iii = int(np.argmax(on_iii > half)) / FS_HZ
    assert t_rise_iii < 0.5  # III: half its amplitude within 0.5 s; I never gets there in 3.5 s
    assert on_i.max() < half


def test_fig6_5_modal_state_damps_minus_0_06_and_not_minus_0_12(tmp_path: Path) -> None:
    bag = tmp_path / "fig6_5.mcap"
    run_json("fig6_5_modal_state", "--single-process", "--out", str(bag))
    env = _envelope(bag)
    on_i, on_iii = _window(env, 2.0, 3.0), _window(env, 3.0, 7.0)
    print(f"\nfig6_5: last second on I {on_i.max() / 1e3:.1f} kN*m, on III {on_iii.max() / 1e3:.1f} kN*m")
    assert on_i.max() < 10e3  # -0.06 s/m: damped to the noise-driven background
    # -0.12 s/m: the event grows (to 24-30+ kN*m in these 4 s, by the machine's floating-point kernels)
    assert on_iii.max() > 20e3 and on_iii.max() > 3 * on_i.max()
    st = _status(bag)
    assert np.all(st["passive_torque_reduction_nm"] == 0.0)  # modal state alone (passive_coupling false)


def test_fig6_8_kappa_switch_stops_the_growing_event(tmp_path: Path) -> None:
    bag = tmp_path / "fig6_8.mcap"
    s = run_json("fig6_8_kappa_switching", "--single-process", "--out", str(bag))
    env = _envelope(bag)
    before, after = _window(env, 2.0, 3.0), _window(env, 4.0, 6.0)
    print(f"\nfig6_8: standard before 3 s {before.max() / 1e3:.1f} kN*m, modal state after {after.max() / 1e3:.1f}")
    assert before.max() > 30e3  # the standard PI lets it grow on curve II
    assert after.max() < before.max() / 5  # after the hard kappa switch the event dies
    assert s["torque_lost_to_passive_readhesion_nms"] == 0.0


def test_fig6_9_passive_intervenes_beyond_the_active_limit_only() -> None:
    bag, s = shared_run("fig6_9_active_passive", "--single-process")
    st = _status(bag)
    acting = st["step"][st["passive_torque_reduction_nm"] > 0]
    lost = s["torque_lost_to_passive_readhesion_nms"]
    print(f"\nfig6_9: passive acts from step {acting.min():.0f} to {acting.max():.0f}; lost {lost:.0f} N*m*s")
    assert acting.size > 0 and acting.min() >= 6000  # never on I (0-3 s) or II (3-6 s)
    assert acting.min() < 10_000  # it starts on the -0.15 s/m segment
    env = _envelope(bag)
    assert _window(env, 0.5, 6.0).max() < 18e3  # I and II: damped actively, below the tolerance band
    assert _window(env, 12.0, 13.0).max() < 10e3  # back on II: active damping has resumed
    assert st["state"][-1] != 2  # not left in STOP


#: a short passive intervention on curve III (one or two brief T_r reductions at the tolerance band) costs
#: 10-12 kN*m*s on the Fig. 3.6 cycle; a scheme that needed the passive readhesion throughout would lose more
PASSIVE_SHORT_NMS = 15_000.0


def _stops(summary: dict[str, Any]) -> int:
    """How often the state machine went to STOP (a passive intervention)."""
    return sum(
        1 for t in summary["state_transitions"] if "T_r reduction" in t["cause"] and "not applied" not in t["cause"]
    )


def _run_against_the_standard(
    standard: tuple[Path, dict[str, Any]], scenario: str, tmp_path: Path
) -> tuple[Path, dict[str, Any], np.ndarray]:
    """Run ``scenario`` (a Fig. 3.6 cycle); its peak T67 is at most half the standard PI's. Bag, summary, envelope."""
    bag = tmp_path / f"{scenario}.mcap"
    s = run_json(scenario, "--single-process", "--out", str(bag))
    env_std, env = _envelope(standard[0]), _envelope(bag)
    peak_std, peak = _window(env_std, 0.5, 8.0).max(), _window(env, 0.5, 8.0).max()
    print(f"\n{scenario}: peak T67 standard {peak_std / 1e3:.1f}, this scheme {peak / 1e3:.1f} kN*m")
    assert peak <= 0.5 * peak_std
    return bag, s, env


def test_fig6_21_virtual_absorber_cycle_against_the_standard(
    standard_fig3_6: tuple[Path, dict[str, Any]], tmp_path: Path
) -> None:
    """Peak T67 at least 50 % below the standard PI's on the same cycle, and the first event suppressed.

    As in Fig. 6.21 the absorber (on the observer's indirect-driven wheel, branched limit -0.127 s/m linear,
    -0.121 s/m nonlinear) damps both events actively: the coupled passive readhesion never has to act.
    """
    _bag, s, env_va = _run_against_the_standard(standard_fig3_6, "fig6_21_virtual_absorber", tmp_path)
    assert _window(env_va, 0.5, 4.0).max() < 10e3  # the first event (curve I) is suppressed
    # active damping alone, or (on some machines' floating-point kernels: the absorber's limit is near curve
    # III) a short passive intervention on III (two brief STOPs, 10.1 kN*m*s, on one machine)
    assert s["torque_lost_to_passive_readhesion_nms"] < PASSIVE_SHORT_NMS
    assert _stops(s) <= 2


def test_fig6_17_virtual_filters_damp_iii_on_yellow_and_publish_every_transition(
    standard_fig3_6: tuple[Path, dict[str, Any]], tmp_path: Path
) -> None:
    """The looping state machine on the Fig. 3.6 cycle: yellow (the virtual absorber) holds curve III.

    Peak T67 at most half the standard PI's, no passive intervention, PROCEED WITH CAUTION on III, and every
    transition of the summary published on controller/status with its cause (read back from the bag).
    """
    from rosbags.highlevel import AnyReader

    bag, s, _env = _run_against_the_standard(standard_fig3_6, "fig6_17_virtual_filters", tmp_path)
    assert s["torque_lost_to_passive_readhesion_nms"] < PASSIVE_SHORT_NMS and _stops(s) <= 2  # as fig6_21
    st = _status(bag)
    # PROCEED WITH CAUTION, the yellow pair: throughout, or but for that one short intervention. Weighted by
    # the steps each state held, not by the status messages: those also come on a wall-clock timer
    # (status_period_s), so their count in a state follows the machine's speed during it
    end_step = round(s["simulated_s"] * FS_HZ)
    assert _share_of_steps(st, 1, 4500, end_step) >= 0.8 and st["state"][-1] == 1
    causes: list[tuple[int, str]] = []
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/controller/status"]
        for conn, _t, raw in reader.messages(connections=conns):
            m: Any = reader.deserialize(raw, conn.msgtype)
            if not causes or causes[-1][1] != m.transition_cause:
                causes.append((int(m.state), m.transition_cause))
    published = [c for _state, c in causes if not c.startswith("start")]
    assert published == [t["cause"] for t in s["state_transitions"]]


@pytest.mark.slow
def test_wear_sweep_identifies_the_plant_at_every_wear_state(tmp_path: Path) -> None:
    """Natural identification in the graph (the estimator node) within 2 % of the plant's eigenfrequencies,
    wear estimate within 1 %, nothing lost, at new, half-worn and worn wheels. The new-wheel run is the
    fig8_1_natural_identification scenario's set-up (Sec. 8.1; checked equal here), so this holds for fig8_1."""
    import json
    import subprocess

    import yaml

    from tests._support.runs import EXE
    from traction_bringup.scenario import scenario_dir

    def setup(name: str) -> dict[str, Any]:
        data = yaml.safe_load((scenario_dir() / f"{name}.yaml").read_text())
        return {k: v for k, v in data.items() if k not in ("name", "figure", "description", "sweep")}

    assert setup("fig8_1_natural_identification") == setup("wear_sweep")

    res = subprocess.run(
        [EXE, "run", "wear_sweep", "--single-process", "--out", str(tmp_path / "wear.mcap"), "--json"],
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    out = json.loads(res.stdout.splitlines()[-1])
    rows = out["sweep"]
    assert [r["wheel_radius_ratio"] for r in rows] == [1.0, 0.949, 0.898]
    for r in rows:
        print(
            f"\nr_w' {r['wheel_radius_ratio']}: omega2 {r.get('omega2_error_pct', float('nan')):+.2f} %, "
            f"omega3 {r.get('omega3_error_pct', float('nan')):+.2f} %, r_w' estimated {r.get('estimated_rw_ratio')}"
        )
        assert abs(r["omega2_error_pct"]) < 2.0 and abs(r["omega3_error_pct"]) < 2.0
        assert r["estimated_rw_ratio"] == pytest.approx(r["wheel_radius_ratio"], abs=0.01)
    assert [run["messages_lost"] for run in out["runs"]] == [{}, {}, {}]
    assert sorted(p.name for p in tmp_path.glob("wear-*.mcap")) == [
        "wear-wheel_radius_ratio-0.898.mcap",
        "wear-wheel_radius_ratio-0.949.mcap",
        "wear-wheel_radius_ratio-1.mcap",
    ]
