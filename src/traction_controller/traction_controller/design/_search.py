"""A seeded random search over a box, then Nelder-Mead from the best samples (deterministic for a seed)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from traction_contract.errors import ParameterError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SearchResult:
    """The best point found, its objective value, and how many samples scored below ``failed``."""

    x: FloatArray
    fun: float
    feasible_samples: int


def random_search_nelder_mead(
    objective: Callable[[FloatArray], float],
    lower: FloatArray,
    upper: FloatArray,
    *,
    samples: int,
    restarts: int,
    seed: int,
    options: Mapping[str, Any],
    failed: float | None = 1.0,
) -> SearchResult:
    """Minimise ``objective`` over the box ``[lower, upper]``: ``samples`` uniform points, then Nelder-Mead.

    The points are ``lower + (upper - lower) * U`` with ``U`` from ``numpy.random.default_rng(seed)``, one
    point after another (so a seed and a box give the same points on every machine). Nelder-Mead
    (``scipy.optimize.minimize``, ``options`` as given) starts from each of the ``restarts`` best samples in
    turn; with ``failed`` set, it stops at the first start that scored ``>= failed`` (the objective's value
    for an unstable or invalid point: the rest are no better). The best of all wins; ties keep the earlier.

    Raises
    ------
    ParameterError
        ``samples`` or ``restarts`` below 1, or a box with ``lower > upper`` or of another shape.
    """
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    if lo.shape != hi.shape or lo.ndim != 1 or np.any(lo > hi):
        raise ParameterError(f"search box must be two equal 1-D bounds with lower <= upper, got {lo!r}, {hi!r}")
    if samples < 1 or restarts < 1:
        raise ParameterError(f"samples and restarts must be >= 1, got {samples}, {restarts}")
    rng = np.random.default_rng(seed)
    cands = [(objective(x), x) for x in (lo + (hi - lo) * rng.random(lo.size) for _ in range(samples))]
    cands.sort(key=lambda c: c[0])
    best_f, best_x = cands[0]
    for f0, x0 in cands[:restarts]:
        if failed is not None and f0 >= failed:
            break
        res = scipy.optimize.minimize(objective, x0, method="Nelder-Mead", options=dict(options))
        if res.fun < best_f:
            best_f, best_x = float(res.fun), np.asarray(res.x, dtype=float)
    feasible = sum(1 for f, _ in cands if failed is None or f < failed)
    return SearchResult(np.asarray(best_x, dtype=float), float(best_f), feasible)
