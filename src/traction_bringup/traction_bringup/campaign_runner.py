"""Running a campaign: the resumable results file, the local and dask engines, the table and the spectra plot.

* :class:`ResultsFile` - JSON lines, one event result per line, after a header
  line with the campaign's :func:`~traction_bringup.campaign.config_digest`.
  Every line is flushed and ``fsync``-ed as its event finishes, so a killed
  campaign loses at most the events in flight; a restart reads the file back,
  drops a torn last line, refuses a file of a different campaign (naming both
  digests) and skips every finished ``(scheme, event)``.
* :func:`run_campaign` - the local engine (a process pool over the machine's
  cores; an event is a few thousand control steps of scalar plant + controller
  cores, so events, not steps, are the unit of parallelism) or
  ``dask.distributed`` on a scheduler address. Results do not depend on the
  engine: an event is fully defined by ``(seed, index, scheme)``
  (:func:`~traction_bringup.campaign.draw_event`), and the table is computed
  from results sorted by scheme and index.
* :func:`plot_spectra` - amplitude and gradient spectra per scheme like Fig.
  8.5-8.7, with the seed's Tab. 8.1 values beside ours.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from traction_bringup.campaign import (
    AMPLITUDE_BINS,
    GRADIENT_BINS,
    SEED_TABLE_8_1,
    CampaignScheme,
    EventDistribution,
    EventResult,
    EventSettings,
    config_digest,
    draw_event,
    prepare,
    run_event,
)
from traction_contract.errors import ParameterError
from traction_runtime.supervision import arm_parent_death

#: ``progress(done, total, elapsed_s)``, called after every finished event.
Progress = Callable[[int, int, float], None]


class ResultsFile:
    """Append-only JSON-lines results of one campaign (module docstring)."""

    def __init__(self, path: Path, digest: str, header: dict[str, Any]) -> None:
        self.path = path
        self.digest = digest
        self.done: dict[tuple[str, int], EventResult] = {}
        self.dropped_torn_line = False
        if path.exists() and path.stat().st_size > 0:
            self._read(header)
            self._fh: IO[str] = path.open("a", encoding="utf-8")
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = path.open("w", encoding="utf-8")
            self._write({"campaign": digest, **header})

    def _read(self, header: dict[str, Any]) -> None:
        text = self.path.read_text(encoding="utf-8")
        lines = text.split("\n")
        if not text.endswith("\n"):  # the last line was torn by a kill: drop it
            self.dropped_torn_line = True
            good = "\n".join(lines[:-1]) + ("\n" if len(lines) > 1 else "")
            self.path.write_text(good, encoding="utf-8")
            lines = lines[:-1]
        lines = [ln for ln in lines if ln.strip()]
        if not lines:
            raise ParameterError(f"{self.path}: no header line; delete the file to start afresh")
        try:
            head = json.loads(lines[0])
        except json.JSONDecodeError as exc:
            raise ParameterError(f"{self.path}:1: header is not JSON: {exc}") from exc
        if not isinstance(head, dict) or head.get("campaign") != self.digest:
            theirs = head.get("campaign") if isinstance(head, dict) else head
            raise ParameterError(
                f"{self.path}: results of another campaign (digest {theirs!r}, "
                f"this one {self.digest}: {header}); use another --out or delete the file"
            )
        for n, line in enumerate(lines[1:], start=2):
            try:
                res = EventResult.from_dict(json.loads(line))
            except (json.JSONDecodeError, TypeError, ParameterError) as exc:
                raise ParameterError(f"{self.path}:{n}: not an event result: {exc}") from exc
            self.done[(res.scheme, res.index)] = res

    def _write(self, obj: dict[str, Any]) -> None:
        self._fh.write(json.dumps(obj, sort_keys=True) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def append(self, res: EventResult) -> None:
        """Store one finished event (durable when this returns)."""
        self._write(res.as_dict())
        self.done[(res.scheme, res.index)] = res

    def close(self) -> None:
        """Close the file (every line is already on disk)."""
        self._fh.close()


@dataclass(frozen=True)
class CampaignSpec:
    """What a campaign runs."""

    drivetrain: str = "unbranched_curved_tooth"
    schemes: tuple[CampaignScheme, ...] = tuple(CampaignScheme)
    events: int = 300
    seed: int = 0
    distribution: EventDistribution = field(default_factory=EventDistribution)
    settings: EventSettings = field(default_factory=EventSettings)

    def __post_init__(self) -> None:
        if not (isinstance(self.events, int) and 1 <= self.events <= 10_000_000):
            raise ParameterError(f"CampaignSpec.events must be an int in [1, 1e7], got {self.events!r}")
        if not self.schemes or len(set(self.schemes)) != len(self.schemes):
            raise ParameterError(f"CampaignSpec.schemes must be distinct and not empty, got {self.schemes!r}")
        from traction_plant.params_io import load_drivetrain

        load_drivetrain(self.drivetrain)  # an unknown drive-train fails here, naming the known ones

    @property
    def digest(self) -> str:
        """:func:`config_digest` of the conditions (the schemes and the count may grow on resume)."""
        return config_digest(self.drivetrain, self.seed, self.distribution, self.settings)

    def header(self) -> dict[str, Any]:
        """The results file's header fields."""
        return {"drivetrain": self.drivetrain, "seed": self.seed}

    def tasks(self) -> Iterator[tuple[CampaignScheme, int]]:
        """``(scheme, event)`` pairs, event-major so that a partial campaign compares schemes on the same events."""
        for i in range(self.events):
            for s in self.schemes:
                yield s, i


def _task(
    drivetrain: str, scheme: str, seed: int, index: int, dist: EventDistribution, st: EventSettings
) -> EventResult:
    return run_event(drivetrain, scheme, draw_event(seed, index, dist), st)


def run_campaign(
    spec: CampaignSpec,
    results: ResultsFile,
    engine: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Progress | None = None,
) -> list[EventResult]:
    """Run every unfinished ``(scheme, event)`` of ``spec`` into ``results``; returns all results of ``spec``.

    ``engine``: ``"local"`` (a process pool of ``workers``, default the CPU
    count; 1 runs in this process) or ``"dask"`` (``dask.distributed.Client``
    on ``scheduler``, or a ``LocalCluster`` of ``workers`` when it is None).
    """
    todo = [(s, i) for s, i in spec.tasks() if (s.value, i) not in results.done]
    total = spec.events * len(spec.schemes)
    done0 = total - len(todo)
    t0 = time.perf_counter()
    count = 0

    def finish(res: EventResult) -> None:
        nonlocal count
        results.append(res)
        count += 1
        if progress is not None:
            progress(done0 + count, total, time.perf_counter() - t0)

    args = [(spec.drivetrain, s.value, spec.seed, i, spec.distribution, spec.settings) for s, i in todo]
    if progress is not None:
        progress(done0, total, 0.0)
    if engine == "local":
        n = (os.cpu_count() or 1) if workers is None else workers
        if n < 1:
            raise ParameterError(f"workers must be >= 1, got {n}")
        prepare(spec.drivetrain, spec.schemes)  # before the pool forks: the workers inherit the design stage
        if n == 1 or len(args) <= 1:
            for a in args:
                finish(_task(*a))
        else:
            _run_pool(args, n, finish)
    elif engine == "dask":
        _run_dask(args, scheduler, workers, finish)
    else:
        raise ParameterError(f"unknown engine {engine!r}; known: local, dask")
    return [results.done[(s.value, i)] for s, i in spec.tasks()]


def _run_pool(args: Sequence[tuple[Any, ...]], workers: int, finish: Callable[[EventResult], None]) -> None:
    # a bounded window of submitted events: a Ctrl-C loses only those in flight
    # every worker arms PR_SET_PDEATHSIG: none outlives the campaign, even one killed with SIGKILL
    with ProcessPoolExecutor(max_workers=workers, initializer=arm_parent_death, initargs=(os.getpid(),)) as pool:
        pending: set[Future[EventResult]] = set()
        it = iter(args)
        try:
            for a in it:
                pending.add(pool.submit(_task, *a))
                if len(pending) >= 2 * workers:
                    ready, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for f in ready:
                        finish(f.result())
            for f in list(pending):
                finish(f.result())
                pending.discard(f)
        except BaseException:
            for f in pending:
                f.cancel()
            raise


def _run_dask(
    args: Sequence[tuple[Any, ...]], scheduler: str | None, workers: int | None, finish: Callable[[EventResult], None]
) -> None:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError as exc:  # pragma: no cover - dask[distributed] is in requirements.lock
        raise ParameterError(f"--engine dask needs dask.distributed: {exc}") from exc
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        if args:
            client.run(prepare, args[0][0], sorted({a[1] for a in args}))  # the design stage once per worker
        futures = [client.submit(_task, *a, pure=False) for a in args]
        for fut in as_completed(futures):
            finish(fut.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def table_text(table: dict[str, dict[str, Any]]) -> str:
    """Tab. 8.1 as text: ours, and the seed's beside it (``ours (seed)``)."""
    rows = [
        ("amplitude expected value", "amplitude_expected", "{:.2f}"),
        ("amplitude maximum", "amplitude_maximum", "{:.2f}"),
        ("amplitude maximum occurrence", "amplitude_maximum_occurrence", "{:.2f}"),
        ("gradient expected value, s/m", "gradient_expected_s_m", "{:+.3f}"),
        ("damping up to, s/m", "damping_limit_s_m", "{:+.3f}"),
        ("vibration occurrence, %", "vibration_occurrence_pct", "{:.1f}"),
    ]
    order = {sch.value: k for k, sch in enumerate(CampaignScheme)}
    names = sorted(table, key=lambda n: (order.get(n, len(order)), n))  # Tab. 8.1's column order
    width = max(22, *(len(n) + 2 for n in names))
    lines = ["".ljust(31) + "".join(n.ljust(width) for n in names)]
    for label, key, fmt in rows:
        cells = []
        for n in names:
            ours = table[n].get(key)
            seed = SEED_TABLE_8_1.get(n, {}).get(key)
            cell = "-" if ours is None else fmt.format(ours)
            if key == "damping_limit_s_m" and table[n].get("damping_limit_is_bound"):
                cell = "<=" + cell
            if seed is not None:
                cell += f" ({fmt.format(seed)})"
            cells.append(cell.ljust(width))
        lines.append(label.ljust(31) + "".join(cells))
    lines.append("".ljust(31) + "".join(f"{table[n]['events']} events".ljust(width) for n in names))
    lines.append("(values in parentheses: the seed's Tab. 8.1; amplitudes scaled by the largest standard amplitude)")
    return "\n".join(lines)


def plot_spectra(table: dict[str, dict[str, Any]], path: Path) -> Path:
    """Amplitude (a) and gradient (b) spectra of every scheme, like Fig. 8.5-8.7; PNG at ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_a, ax_g) = plt.subplots(2, 1, figsize=(8, 7.5))
    names = list(table)
    wa = (AMPLITUDE_BINS[1] - AMPLITUDE_BINS[0]) / (len(names) + 1)
    wg = (GRADIENT_BINS[1] - GRADIENT_BINS[0]) / (len(names) + 1)
    for k, n in enumerate(names):
        t = table[n]
        ax_a.bar(AMPLITUDE_BINS[:-1] + (k + 0.5) * wa, t["amplitude_histogram_pct"], width=wa, label=n, align="edge")
        ax_g.bar(GRADIENT_BINS[:-1] + (k + 0.5) * wg, t["gradient_histogram_pct"], width=wg, label=n, align="edge")
    ax_a.set_xlabel("wheelset shaft torque T67 / max(T67)")
    ax_a.set_ylabel("occurrence in %")
    ax_a.set_title("(a) Mechanical load on the wheelset shaft")
    ax_g.set_xlabel("adhesion force gradient dmu/dDv [s/m]")
    ax_g.set_ylabel("occurrence in %")
    ax_g.set_title("(b) Wheel-rail contact condition")
    ax_g.invert_xaxis()
    for ax in (ax_a, ax_g):
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    lines = []
    for n in names:
        seed = SEED_TABLE_8_1.get(n)
        occ = table[n]["vibration_occurrence_pct"]
        exp = table[n]["amplitude_expected"]
        ours = f"{n}: occurrence {occ:.0f} %, E[A] {'-' if exp is None else f'{exp:.2f}'}"
        if seed is not None:
            ours += f"  (seed {seed['vibration_occurrence_pct']:.0f} %, {seed['amplitude_expected']:.2f})"
        lines.append(ours)
    fig.text(0.01, 0.005, "\n".join(lines), fontsize=7, family="monospace", va="bottom")
    fig.tight_layout(rect=(0, 0.02 + 0.018 * len(lines), 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
