"""Campaign throughput: events per minute per engine, against a one-process baseline in the same run.

Every engine runs the same events (``--events`` per scheme, every scheme of
:class:`traction_bringup.campaign.CampaignScheme`, seed 0, highly-stiff drive)
into its own results file:

* ``serial``: one process, the baseline;
* ``local``: the default engine, a process pool over both cores;
* ``dask``: ``dask.distributed`` on a ``LocalCluster`` of 2 worker processes
  (cluster start-up and the workers' design stage excluded, as a standing
  cluster would have them).

Printed per engine: wall time, events per minute, the ratio to ``serial``,
per-event wall-time percentiles (from ``serial``), and the projected wall
time of the 300-event campaign over all schemes (target: <= 10 min here). The
engines' results are compared: they must be identical. Usage:
``python benchmarks/campaign.py [--json] [--events N]``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from traction_bringup.campaign import CampaignScheme, EventResult, prepare
from traction_bringup.campaign_runner import CampaignSpec, ResultsFile, run_campaign


def _timed(spec: CampaignSpec, tmp: Path, name: str, **kw: object) -> tuple[float, list[EventResult], list[float]]:
    f = ResultsFile(tmp / f"{name}.jsonl", spec.digest, spec.header())
    stamps: list[float] = []
    t0 = time.perf_counter()
    try:
        rows = run_campaign(spec, f, progress=lambda d, t, e: stamps.append(e), **kw)  # type: ignore[arg-type]
    finally:
        f.close()
    return time.perf_counter() - t0, rows, stamps


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--events", type=int, default=8, help="events per scheme (default 8)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    spec = CampaignSpec(schemes=tuple(CampaignScheme), events=args.events, seed=0)
    n = args.events * len(spec.schemes)
    out: dict[str, object] = {"events": n, "schemes": [s.value for s in spec.schemes]}
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        _timed(CampaignSpec(schemes=tuple(CampaignScheme), events=1, seed=99), tmp, "warm", workers=1)  # design stage
        t_serial, ref, stamps = _timed(spec, tmp, "serial", workers=1)
        per_event = np.diff(np.asarray(stamps))
        t_local, local, _ = _timed(spec, tmp, "local", workers=2)
        from distributed import Client, LocalCluster

        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
        with cluster, Client(cluster) as client:
            client.run(prepare, spec.drivetrain, [x.value for x in spec.schemes])  # as a standing cluster has it
            t_dask, dask, _ = _timed(spec, tmp, "dask", engine="dask", scheduler=cluster.scheduler_address)
    identical = ref == local == dask
    full = 300 * 4  # the 300-event, 4-scheme campaign
    for name, t in (("serial", t_serial), ("local", t_local), ("dask", t_dask)):
        out[name] = {
            "wall_s": t,
            "events_per_min": 60.0 * n / t,
            "ratio_to_serial": t_serial / t,
            "projected_300x4_min": full * t / n / 60.0,
        }
    out["per_event_s"] = {
        "median": float(np.median(per_event)),
        "p90": float(np.percentile(per_event, 90)),
        "max": float(np.max(per_event)),
    }
    out["identical_results"] = identical
    for name in ("serial", "local", "dask"):
        r = out[name]
        assert isinstance(r, dict)
        print(
            f"{name:7s} {r['wall_s']:7.1f} s  {r['events_per_min']:6.1f} events/min  x{r['ratio_to_serial']:.2f} "
            f"vs serial  -> 300 events x 4 schemes in {r['projected_300x4_min']:.1f} min"
        )
    pe = out["per_event_s"]
    assert isinstance(pe, dict)
    print(f"per event (serial): median {pe['median']:.3f} s, p90 {pe['p90']:.3f} s, max {pe['max']:.3f} s")
    print(f"identical results across engines: {identical}")
    if args.json:
        print(json.dumps(out))
    return 0 if identical else 1


if __name__ == "__main__":
    raise SystemExit(main())
