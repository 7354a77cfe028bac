"""Per-call timing shared by the step benchmarks (run as ``python benchmarks/<name>.py``)."""

from __future__ import annotations

import os
import resource
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np


def per_step_us(fn: Callable[[int], object], steps: int) -> np.ndarray:
    """Wall time of ``fn(k)`` for ``k = 0 .. steps-1``, one entry per call, microseconds."""
    out = np.empty(steps)
    clock = time.perf_counter_ns
    for k in range(steps):
        t0 = clock()
        fn(k)
        out[k] = clock() - t0
    return out / 1e3


def process_cpu_s(pid: int) -> float:
    """CPU seconds (user + system) process ``pid`` has used so far (``/proc/<pid>/stat`` fields 14 and 15)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def machine_times_s() -> tuple[float, float]:
    """``(all CPU time, stolen time)`` of the machine so far, seconds summed over its CPUs (``/proc/stat``'s
    ``cpu`` line; steal is the time the hypervisor ran something else while a virtual CPU wanted to run)."""
    values = [int(v) for v in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    tick = os.sysconf("SC_CLK_TCK")
    return sum(values[:8]) / tick, values[7] / tick


def steal_percent(before: tuple[float, float], after: tuple[float, float]) -> float:
    """The share of the machine's CPU time stolen by the hypervisor between two :func:`machine_times_s`, %."""
    total = after[0] - before[0]
    return 100.0 * (after[1] - before[1]) / total if total > 0 else float("nan")


def run_with_cpu(
    cmd: list[str], env: dict[str, str], timeout_s: float = 1800.0
) -> tuple[subprocess.CompletedProcess[str], float]:
    """Run ``cmd`` to its end (output captured, exit code not checked): the result and the CPU seconds (user +
    system) of it and every process it waited for (``RUSAGE_CHILDREN``: a ``traction run``'s graph hosts)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout_s, check=False)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return res, (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
