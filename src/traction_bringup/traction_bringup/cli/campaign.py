"""``traction campaign``: test-run campaign of Tab. 8.1: N slip-stick events per control scheme, table and spectra."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from traction_bringup.cli._common import make_output_directory, output_directory
from traction_runtime.strict_json import dumps as json_dumps

HELP = "test-run campaign of Tab. 8.1: N slip-stick events per control scheme, table and spectra"


def build(p: argparse.ArgumentParser) -> None:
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


def run(args: argparse.Namespace) -> int:
    """Tab. 8.1: N slip-stick events per scheme, resumable, table + spectra."""

    from traction_bringup.campaign import schemes_from, summarise
    from traction_bringup.campaign_runner import CampaignSpec, ResultsFile, plot_spectra, run_campaign, table_text

    spec = CampaignSpec(
        drivetrain=args.drivetrain,
        schemes=tuple(schemes_from([s.strip() for s in args.schemes.split(",") if s.strip()])),
        events=args.events,
        seed=args.seed,
    )
    out = output_directory(
        args.out if args.out is not None else Path("bags") / f"campaign-{spec.drivetrain}-seed{spec.seed}"
    )
    make_output_directory(out)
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
