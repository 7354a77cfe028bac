"""Record the golden bags: short runs of every runtime scheme and of a four-axle vehicle, in ``bags/golden/``.

``python tools/make_golden.py`` first resimulates the bags already there with the current code and prints
that report (``traction resim`` of each: what a deliberate change of the controller or estimator did, for the
commit message), then records each run of :data:`GOLDEN` afresh (``traction run`` of the shipped scenario cut
to its duration, single process, lockstep) and keeps of it only what a resimulation reads
(:data:`traction_bringup.resim.TOPICS`, every axle) and its provenance, so that all of them stay small.
``--check`` only resimulates and exits 1 if one differs (what ``tests/bringup/test_golden.py`` asserts).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
GOLDEN_DIR = ROOT / "bags" / "golden"
#: ``(bag name, shipped scenario, duration_s)``: each runtime scheme once, and the Bo'Bo' of individual control
GOLDEN = (
    ("standard_pi", "fig3_5_slip_levels", 1.5),
    ("modal_state", "fig6_9_active_passive", 1.5),
    ("virtual_absorber", "fig6_21_virtual_absorber", 1.5),
    ("virtual_filters", "fig6_17_virtual_filters", 1.5),
    ("bobo_vehicle", "bobo_wet_rail_standard", 1.0),
)
#: the most the golden bags may hold in all, bytes
BUDGET_BYTES = 3 * 2**20


def keep_for_resim(source: Path, target: Path) -> int:
    """Copy ``source``'s provenance and the messages a resimulation reads into the new bag ``target``, in the
    source's log-time order, each channel with its recorded QoS; returns the messages copied."""
    from mcap.reader import make_reader

    from traction_bringup.resim import TOPICS
    from traction_monitor.bag import BagWriter, read_messages
    from traction_monitor.provenance import read_provenance

    with open(source, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None, source  # a bag traction run has just finished
    schemas = {sid: s.name for sid, s in summary.schemas.items()}

    def wanted(topic: str) -> bool:
        return any(t.matches(topic) for t in TOPICS)

    n = 0
    with BagWriter(target) as w:
        provenance = read_provenance(source)
        if provenance is not None:
            w.add_provenance(provenance)
        for c in sorted(summary.channels.values(), key=lambda c: c.id):
            if wanted(c.topic):
                w.add_topic(c.topic, schemas[c.schema_id], c.metadata.get("offered_qos_profiles"))
        for m in read_messages(source, topics=wanted):
            w.write(m.topic, m.data, m.log_time_ns)
            n += 1
    return n


def record(name: str, scenario: str, duration_s: float, work: Path) -> Path:
    """``traction run`` of ``scenario`` cut to ``duration_s`` (its name kept), into ``work``; the bag's path."""
    from traction_bringup.scenario import scenario_dir

    data = yaml.safe_load((scenario_dir() / f"{scenario}.yaml").read_text())
    data["duration_s"] = duration_s
    path = work / f"{scenario}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    bag = work / f"{name}.mcap"
    exe = Path(sys.executable).parent / "traction"
    subprocess.run([str(exe), "run", str(path), "--single-process", "--out", str(bag)], check=True, timeout=600)
    return bag


def check(paths: list[Path]) -> bool:
    """``traction resim`` of each golden bag, printed; whether every one is within tolerance."""
    exe = Path(sys.executable).parent / "traction"
    ok = True
    for path in paths:
        ok = subprocess.run([str(exe), "resim", str(path)], check=False, timeout=600).returncode == 0 and ok
    return ok


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only resimulate the golden bags; exit 1 if one differs")
    args = ap.parse_args(argv)
    existing = sorted(GOLDEN_DIR.glob("*.mcap"))
    if existing:
        print(f"== resimulated with the current code, before they are replaced ({len(existing)} bags)")
        same = check(existing)
        print(f"== {'all within tolerance' if same else 'DIFFERENT: put this report in the commit message'}")
    if args.check:
        return 0 if existing and same else 1
    GOLDEN_DIR.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for name, scenario, duration_s in GOLDEN:
            full = record(name, scenario, duration_s, Path(tmp))
            target = GOLDEN_DIR / f"{name}.mcap"
            target.unlink(missing_ok=True)
            n = keep_for_resim(full, target)
            print(f"{target.relative_to(ROOT)}: {scenario} {duration_s:g} s, {n} messages, {target.stat().st_size} B")
    total = sum(p.stat().st_size for p in GOLDEN_DIR.glob("*.mcap"))
    print(f"{len(GOLDEN)} golden bags, {total / 2**20:.2f} MiB in all (budget {BUDGET_BYTES / 2**20:.0f} MiB)")
    return 0 if total <= BUDGET_BYTES else 1


if __name__ == "__main__":
    sys.exit(main())
