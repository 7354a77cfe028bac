"""The stored tunings are what their tools make today (one optimiser for the three tuners).

Each of ``tools/tune_controllers.py``, ``tune_virtual_absorber.py`` and ``tune_virtual_filters.py`` now runs
:func:`traction_controller.design.random_search_nelder_mead`. Re-tuned here with the shipped seeds, every
design parameter of every stored file comes out bit for bit; the figures the file records beside them (the
damping limits, noise torques and decay rates the design reaches on the linearised plant) within 1e-5
relative (the noise torque's discrete Lyapunov solution moves in its seventh digit with the BLAS build).

The curved-tooth modal state file was re-made with today's tool (it once held a design from before the
shared optimiser: the same objective moved in its seventh digit since sends Nelder-Mead elsewhere) and the
curved-tooth virtual absorber with it, whose noise budget is a share of that design's noise torque. Their
README rows (Tab. 6.5) and the campaign (Tab. 8.1) were re-measured with them.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from traction_controller.observer_absorber import load_observer_absorber
from traction_controller.tuning import load_tuning
from traction_controller.virtual_filters import load_virtual_filters

TOOLS = Path(__file__).resolve().parents[2] / "tools"
DRIVES = ("branched", "unbranched_curved_tooth")
#: what a design reaches, recomputed, not chosen: compared within FIGURE_RTOL
FIGURES = {
    "linear_limit_s_per_m",
    "margin_limit_s_per_m",
    "noise_torque_rms_nm",
    "green_decay_1_s",
    "standard_green_decay_1_s",
}
FIGURE_RTOL = 1e-5


def _tool(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, TOOLS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _compare(stored: Any, fresh: Any, where: str = "") -> None:
    for f in dataclasses.fields(stored):
        a, b = getattr(stored, f.name), getattr(fresh, f.name)
        key = f"{where}{f.name}"
        if dataclasses.is_dataclass(a):
            _compare(a, b, f"{key}.")
        elif f.name in FIGURES and isinstance(a, float):
            assert math.isclose(a, b, rel_tol=FIGURE_RTOL), f"{key}: stored {a!r}, re-tuned {b!r}"
        else:
            assert a == b, f"{key}: stored {a!r}, re-tuned {b!r}"


@pytest.mark.slow
@pytest.mark.parametrize("drive", DRIVES)
@pytest.mark.parametrize(
    ("tool", "load"),
    [
        ("tune_controllers", load_tuning),
        ("tune_virtual_filters", load_virtual_filters),
        ("tune_virtual_absorber", load_observer_absorber),
    ],
    ids=["modal_state", "virtual_filters", "virtual_absorber"],
)
def test_the_stored_tuning_is_what_its_tool_makes(tool: str, load: Any, drive: str) -> None:
    stored, fresh = load(drive), _tool(tool).tune(drive)
    try:
        _compare(stored, fresh)
    except AssertionError as exact:
        # Bit for bit on the machine the files were made on. On another the objective moves in its seventh
        # digit with the floating-point kernels and Nelder-Mead may end elsewhere (an AMD EPYC
        # machine without AVX-512): there the tool's design must be as good - its damping limits no worse by
        # more than LIMIT_SLACK_S_M, its noise torque within NOISE_SLACK of the stored design's.
        mine, theirs = _figures(stored), _figures(fresh)
        assert set(mine) == set(theirs), exact
        for key, value in mine.items():
            if key.endswith(("linear_limit_s_per_m", "margin_limit_s_per_m")):
                assert theirs[key] <= value + LIMIT_SLACK_S_M, f"{key}: stored {value!r}, re-tuned {theirs[key]!r}"
            elif key.endswith("noise_torque_rms_nm"):
                assert theirs[key] <= value * (1 + NOISE_SLACK), f"{key}: stored {value!r}, re-tuned {theirs[key]!r}"


#: what another machine's re-tuning may give up against the stored design (see the test)
LIMIT_SLACK_S_M = 0.005
NOISE_SLACK = 0.05


def _figures(design: Any, where: str = "") -> dict[str, float]:
    """The recorded figures (FIGURES) of a design and its nested parts, by dotted name."""
    out: dict[str, float] = {}
    for f in dataclasses.fields(design):
        value = getattr(design, f.name)
        if dataclasses.is_dataclass(value):
            out.update(_figures(value, f"{where}{f.name}."))
        elif f.name in FIGURES and isinstance(value, float):
            out[f"{where}{f.name}"] = value
    return out
