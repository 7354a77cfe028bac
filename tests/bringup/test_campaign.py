"""The Tab. 8.1 campaign: event distribution, event physics, table, resumable results, engines, CLI."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests._support.plots import assert_drawn_png
from traction_bringup.campaign import (
    CampaignScheme,
    EventDistribution,
    EventResult,
    EventSettings,
    draw_event,
    run_event,
    schemes_from,
    summarise,
)
from traction_bringup.campaign_runner import CampaignSpec, ResultsFile, plot_spectra, run_campaign, table_text
from traction_contract.errors import ParameterError

CURVED = "unbranched_curved_tooth"
TRACTION = [sys.executable, "-m", "traction_bringup.cli"]


# --- event distribution (Fig. 3.10b) --------------------------------------------------------------------
def test_gradient_distribution_matches_fig_3_10b() -> None:
    """None above -0.04, none below -0.13, mode near -0.06, mean near the seed's -0.071 s/m."""
    g = np.array([draw_event(7, i).gradient_s_m for i in range(4000)])
    assert g.max() <= -0.04 and g.min() >= -0.13
    assert abs(g.mean() - (-0.071)) < 0.003
    hist, edges = np.histogram(g, np.arange(-0.13, -0.0399, 0.005))
    mode = 0.5 * (edges[np.argmax(hist)] + edges[np.argmax(hist) + 1])
    assert -0.065 <= mode <= -0.05
    assert EventDistribution().gradient_mode_s_m == pytest.approx(-0.06, abs=0.001)


def test_events_do_not_depend_on_order_or_other_events() -> None:
    forward = [draw_event(3, i) for i in range(20)]
    shuffled = list(range(20))
    random.Random(1).shuffle(shuffled)
    assert [draw_event(3, i) for i in shuffled] == [forward[i] for i in shuffled]
    assert draw_event(4, 0) != draw_event(3, 0)
    d = EventDistribution()
    for e in forward:
        assert d.slip_m_s[0] <= e.slip_m_s <= d.slip_m_s[1]
        assert d.excursion_s[0] <= e.excursion_s <= d.excursion_s[1]


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("gradient_onset_s_m", 0.01, "gradient_onset_s_m"),
        ("gradient_worst_s_m", -0.03, "gradient_worst_s_m"),
        ("gradient_scale_s_m", float("nan"), "gradient_scale_s_m"),
        ("slip_m_s", (0.9, 0.6), "slip_m_s"),
        ("excursion_median_s", 10.0, "excursion_median_s"),
        ("recovered_gradient_s_m", -0.05, "recovered_gradient_s_m"),
    ],
)
def test_bad_distribution_is_refused_naming_the_field(field: str, value: object, words: str) -> None:
    with pytest.raises(ParameterError, match=words):
        EventDistribution(**{field: value})  # type: ignore[arg-type]


def test_bad_settings_and_schemes_are_refused() -> None:
    with pytest.raises(ParameterError, match="settle_s"):
        EventSettings(settle_s=3.0)
    with pytest.raises(ParameterError, match="kick_cycles"):
        EventSettings(kick_cycles=0)
    with pytest.raises(ParameterError, match=r"unknown campaign scheme 'fuzzy'.*standard_passive"):
        schemes_from(["standard", "fuzzy"])
    with pytest.raises(ParameterError, match="events"):
        CampaignSpec(events=0)
    with pytest.raises(ParameterError, match="nonexistent"):
        CampaignSpec(drivetrain="nonexistent")


# --- one event: the schemes differ the way the seed says ------------------------------------------------
@pytest.mark.slow
def test_one_steep_event_vibrates_with_standard_and_is_damped_by_modal_state() -> None:
    spec = dataclasses.replace(draw_event(0, 5), gradient_s_m=-0.10, excursion_s=1.5)
    std = run_event(CURVED, CampaignScheme.STANDARD, spec)
    pas = run_event(CURVED, CampaignScheme.STANDARD_PASSIVE, spec)
    mod = run_event(CURVED, CampaignScheme.MODAL_STATE_PASSIVE, spec)
    print(f"\n-0.10 s/m: standard {std.amplitude_nm:.0f}, passive {pas.amplitude_nm:.0f}, modal {mod.amplitude_nm:.0f}")
    assert std.vibrated and std.amplitude_nm > 30_000 and std.torque_lost_nms == 0
    assert pas.vibrated and pas.passive_intervened and pas.torque_lost_nms > 0
    assert pas.amplitude_nm < std.amplitude_nm  # the left shift
    assert pas.mean_tractive_torque_nm < std.mean_tractive_torque_nm  # at the expense of traction
    assert not mod.vibrated and mod.amplitude_nm < std.amplitude_nm / 3 and mod.torque_lost_nms == 0


# --- the table --------------------------------------------------------------------------------------------
def _result(scheme: str, index: int, g: float, amp: float, vib: bool) -> EventResult:
    return EventResult(scheme, index, g, 0.7, amp, 0.0, vib, False, 0.0, 8000.0)


def test_summary_is_order_independent_and_scaled_by_the_standard_maximum() -> None:
    rows = [
        _result("standard", 0, -0.05, 20_000.0, True),
        _result("standard", 1, -0.08, 40_000.0, True),
        _result("standard", 2, -0.12, 50_000.0, True),
        _result("modal_state_passive", 0, -0.05, 4_000.0, False),
        _result("modal_state_passive", 1, -0.08, 5_000.0, False),
        _result("modal_state_passive", 2, -0.12, 25_000.0, True),
    ]
    t1 = summarise(rows)
    shuffled = rows[:]
    random.Random(0).shuffle(shuffled)
    assert summarise(shuffled) == t1
    assert list(t1) == ["standard", "modal_state_passive"]  # Tab. 8.1's column order
    s, m = t1["standard"], t1["modal_state_passive"]
    assert s["amplitude_maximum"] == 1.0 and s["amplitude_expected"] == pytest.approx((0.4 + 0.8 + 1.0) / 3)
    assert s["vibration_occurrence_pct"] == 100.0 and s["damping_limit_s_m"] == -0.05
    assert m["vibration_occurrence_pct"] == pytest.approx(100 / 3) and m["damping_limit_s_m"] == -0.12
    assert m["amplitude_maximum"] == pytest.approx(0.5)
    assert sum(s["gradient_histogram_pct"]) == pytest.approx(100.0)
    text = table_text(t1)
    assert "(0.44)" in text and "(-0.109)" in text  # the seed's values beside ours
    with pytest.raises(ParameterError, match="no event results"):
        summarise([])


def test_spectra_plot_is_a_png(tmp_path: Path) -> None:
    rows = [_result("standard", i, -0.05 - 0.01 * i, 10_000.0 * (i + 1), True) for i in range(5)]
    path = plot_spectra(summarise(rows), tmp_path / "spectra.png")
    assert_drawn_png(path)


# --- resumable results file -----------------------------------------------------------------------------
def test_results_file_resumes_drops_a_torn_line_and_refuses_another_campaign(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    f = ResultsFile(path, "abc", {"seed": 0})
    f.append(_result("standard", 0, -0.05, 1.0, True))
    f.append(_result("standard", 1, -0.06, 2.0, True))
    f.close()
    with path.open("a", encoding="utf-8") as fh:
        fh.write('{"scheme": "standard", "ind')  # killed mid-line
    again = ResultsFile(path, "abc", {"seed": 0})
    assert again.dropped_torn_line and set(again.done) == {("standard", 0), ("standard", 1)}
    again.close()
    assert path.read_text(encoding="utf-8").endswith("\n")
    with pytest.raises(ParameterError, match=r"another campaign \(digest 'abc', this one xyz"):
        ResultsFile(path, "xyz", {"seed": 1})
    path.write_text(path.read_text(encoding="utf-8") + '{"scheme": "standard"}\n', encoding="utf-8")
    with pytest.raises(ParameterError, match=r"results.jsonl:4: not an event result.*missing"):
        ResultsFile(path, "abc", {"seed": 0})


# --- engines: the same results bit for bit ----------------------------------------------------------------
SMALL = CampaignSpec(CURVED, (CampaignScheme.STANDARD, CampaignScheme.MODAL_STATE_PASSIVE), events=3, seed=11)


def _run(tmp: Path, name: str, **kw: object) -> list[EventResult]:
    f = ResultsFile(tmp / f"{name}.jsonl", SMALL.digest, SMALL.header())
    try:
        return run_campaign(SMALL, f, **kw)  # type: ignore[arg-type]
    finally:
        f.close()


@pytest.mark.slow
def _assert_close(a: Any, b: Any, where: str = "") -> None:
    """``a == b`` but for floats, which agree to 1e-9 relative (dataclasses, mappings and sequences recursively)."""
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            _assert_close(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for k in a:
            _assert_close(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, list | tuple):
        assert isinstance(b, list | tuple) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_close(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and not isinstance(a, bool):
        assert isinstance(b, float) and (a == b or math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)), (
            f"{where}: {a!r} != {b!r}"
        )
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


@pytest.mark.slow
def test_local_pool_in_process_and_dask_local_cluster_give_identical_results(tmp_path: Path) -> None:
    serial = _run(tmp_path, "serial", workers=1)
    pool = _run(tmp_path, "pool", workers=2)
    dask = _run(tmp_path, "dask", engine="dask", workers=2)
    # the same events, flags and figures; the floats to 1e-9: OpenBLAS splits a product across its threads by
    # the machine and the process (this one's and a worker's differ), and the split moves the last digits
    # (an AMD EPYC machine: 54907.346469 against 54907.346465 N*m; bit for bit with OPENBLAS_NUM_THREADS=1)
    _assert_close(serial, pool)
    _assert_close(serial, dask)
    _assert_close(summarise(serial), summarise(dask))
    with pytest.raises(ParameterError, match="unknown engine 'spark'"):
        _run(tmp_path, "spark", engine="spark")


# --- the command: killed and resumed, same table as one uninterrupted run ----------------------------------
@pytest.mark.slow
def test_killed_campaign_resumes_and_loses_at_most_the_events_in_flight(tmp_path: Path) -> None:
    args = [*TRACTION, "campaign", "--events", "4", "--schemes", "standard,standard_passive", "--seed", "5"]
    out_a = tmp_path / "a"
    proc = subprocess.Popen([*args, "--out", str(out_a), "--json", "--workers", "1"], start_new_session=True)
    results = out_a / "results.jsonl"
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline:
        if results.exists() and len(results.read_text(encoding="utf-8").splitlines()) >= 3:  # header + 2 events
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    kept = len(results.read_text(encoding="utf-8").splitlines()) - 1
    assert 2 <= kept < 8
    resumed = subprocess.run([*args, "--out", str(out_a), "--no-plot"], capture_output=True, text=True, check=True)
    assert f"({kept} events resumed)" in resumed.stdout
    lines = results.read_text(encoding="utf-8").splitlines()
    assert len(lines) == 1 + 8  # nothing redone twice, nothing missing
    whole = subprocess.run(
        [*args, "--out", str(tmp_path / "b"), "--json", "--no-plot"], capture_output=True, text=True, check=True
    )
    assert json.loads((out_a / "table.json").read_text(encoding="utf-8")) == json.loads(whole.stdout)


def test_campaign_command_refuses_an_unknown_scheme(tmp_path: Path) -> None:
    res = subprocess.run(
        [*TRACTION, "campaign", "--schemes", "standard,magic", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode == 2
    assert "unknown campaign scheme 'magic'" in res.stderr
    assert not (tmp_path / "results.jsonl").exists()


# --- acceptance: the ordering and magnitudes of Tab. 8.1 on a shortened campaign -------------------
@pytest.mark.slow
def test_shortened_campaign_shows_the_ordering_of_tab_8_1(tmp_path: Path) -> None:
    """Tab. 8.1's ordering on 40 events of the schemes it compares here: the standard PI, with passive
    readhesion, and modal state control with it (the campaign's other schemes: the benchmark's full run)."""
    schemes = (CampaignScheme.STANDARD, CampaignScheme.STANDARD_PASSIVE, CampaignScheme.MODAL_STATE_PASSIVE)
    spec = CampaignSpec(CURVED, schemes, events=40, seed=0)
    f = ResultsFile(tmp_path / "results.jsonl", spec.digest, spec.header())
    try:
        table = summarise(run_campaign(spec, f, workers=2))
    finally:
        f.close()
    print("\n" + table_text(table))
    std, pas, mod = table["standard"], table["standard_passive"], table["modal_state_passive"]
    assert std["vibration_occurrence_pct"] >= 90.0
    assert pas["vibration_occurrence_pct"] >= 90.0
    assert mod["vibration_occurrence_pct"] <= 15.0
    assert pas["amplitude_expected"] < std["amplitude_expected"]  # passive readhesion: left shift
    assert pas["torque_lost_nms"] > 0 and mod["torque_lost_nms"] < pas["torque_lost_nms"]
    mod_max = mod["amplitude_maximum"] or 0.0
    assert mod_max <= 0.75 * std["amplitude_maximum"]  # the active scheme cuts the maximum by >= 25 %


def test_the_digest_covers_the_code_and_the_controller_design_files(monkeypatch: pytest.MonkeyPatch) -> None:
    """A re-tuned controller makes earlier results another campaign's: a resume must not mix them in."""
    from traction_bringup import campaign
    from traction_controller.observer_absorber import ABSORBER_DIR

    dist, settings = EventDistribution(), EventSettings()
    campaign.code_digest.cache_clear()
    base = campaign.config_digest(CURVED, 0, dist, settings)
    target = ABSORBER_DIR / f"{CURVED}.yaml"
    original = Path.read_bytes

    def retuned(self: Path) -> bytes:
        return original(self) + (b"\n# re-tuned\n" if self == target else b"")

    monkeypatch.setattr(Path, "read_bytes", retuned)
    campaign.code_digest.cache_clear()
    try:
        assert campaign.config_digest(CURVED, 0, dist, settings) != base
    finally:
        monkeypatch.undo()
        campaign.code_digest.cache_clear()
    assert campaign.config_digest(CURVED, 0, dist, settings) == base  # and it is a pure function of the files
