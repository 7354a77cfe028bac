"""The shared optimiser of the tuners, on objectives whose minimum is known."""

from __future__ import annotations

import numpy as np
import pytest

from traction_contract.errors import ParameterError
from traction_controller.design import random_search_nelder_mead

OPTIONS = {"maxfev": 400, "xatol": 1e-8, "fatol": 1e-12}


def _bowl(x: np.ndarray) -> float:
    return float((x[0] - 0.3) ** 2 + 4.0 * (x[1] + 0.2) ** 2)


def test_it_finds_the_minimum_of_a_bowl_and_is_deterministic_for_a_seed() -> None:
    box = (np.array([-1.0, -1.0]), np.array([1.0, 1.0]))
    a = random_search_nelder_mead(_bowl, *box, samples=20, restarts=2, seed=7, options=OPTIONS, failed=None)
    b = random_search_nelder_mead(_bowl, *box, samples=20, restarts=2, seed=7, options=OPTIONS, failed=None)
    np.testing.assert_allclose(a.x, [0.3, -0.2], atol=1e-6)
    assert a.fun < 1e-10 and a.x.tolist() == b.x.tolist() and a.feasible_samples == 20


def test_a_failed_start_ends_the_restarts_and_the_samples_are_the_boxes() -> None:
    seen: list[np.ndarray] = []

    def walls(x: np.ndarray) -> float:  # infeasible everywhere but a corner
        seen.append(x.copy())
        return 1.0 if x[0] < 0.9 else float(x[0])

    lo, hi = np.array([0.0, 5.0]), np.array([1.0, 6.0])
    res = random_search_nelder_mead(walls, lo, hi, samples=30, restarts=3, seed=0, options=OPTIONS)
    samples = np.array(seen[:30])
    assert np.all((samples >= lo) & (samples <= hi))
    u = np.random.default_rng(0).random((30, 2))  # point after point from the seed's generator
    np.testing.assert_array_equal(samples, lo + (hi - lo) * u)
    assert res.feasible_samples == int(np.sum(samples[:, 0] >= 0.9))


@pytest.mark.parametrize(
    ("lo", "hi", "samples", "message"),
    [
        ([0.0, 1.0], [1.0, 0.0], 5, "lower <= upper"),
        ([0.0], [1.0, 2.0], 5, "two equal 1-D bounds"),
        ([0.0], [1.0], 0, "samples and restarts must be >= 1"),
    ],
)
def test_a_bad_box_or_budget_is_refused(lo: list[float], hi: list[float], samples: int, message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        random_search_nelder_mead(_bowl, np.array(lo), np.array(hi), samples=samples, restarts=1, seed=0, options={})


def test_no_node_imports_the_design_tools() -> None:
    """The nodes import their runtime modules only: the optimiser and the offline fits stay with the tools."""
    import subprocess
    import sys

    code = (
        "import sys, traction_controller.node, traction_estimator.node, traction_plant.node, traction_monitor.node; "
        "print(sorted(m for m in sys.modules if m.startswith(('traction_controller.design', "
        "'traction_estimator.estimation_fit'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip() == "[]", out.stdout
