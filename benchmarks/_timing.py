"""Per-call timing shared by the step benchmarks (run as ``python benchmarks/<name>.py``)."""

from __future__ import annotations

import os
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
