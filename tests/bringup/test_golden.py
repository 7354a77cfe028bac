"""The golden bags (``bags/golden/``, ``tools/make_golden.py``): each resimulates within tolerance with the
current code, axle by axle for the vehicle, and a changed controller is caught by them."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

import pytest

from tests._support.tools import load_tool
from traction_bringup.resim import axle_namespaces, resim
from traction_monitor.provenance import read_provenance

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]


def _tool() -> ModuleType:
    return load_tool("make_golden")


GOLDEN = _tool().GOLDEN


def test_the_golden_bags_are_the_tools_and_small() -> None:
    tool = _tool()
    bags = sorted(p.name for p in tool.GOLDEN_DIR.glob("*.mcap"))
    assert bags == sorted(f"{name}.mcap" for name, _, _ in GOLDEN)
    assert sum(p.stat().st_size for p in tool.GOLDEN_DIR.glob("*.mcap")) <= tool.BUDGET_BYTES
    for name, scenario, _ in GOLDEN:
        provenance = read_provenance(tool.GOLDEN_DIR / f"{name}.mcap")
        assert provenance is not None and provenance.metadata["scenario"] == scenario


@pytest.mark.parametrize(("name", "scenario", "duration_s"), GOLDEN, ids=[g[0] for g in GOLDEN])
def test_a_golden_bag_resimulates_within_tolerance(name: str, scenario: str, duration_s: float) -> None:
    """Every step of every axle: T* and T~67 within the default tolerance, the same transitions. A failure here
    means the controller or estimator changed: if on purpose, ``python tools/make_golden.py`` (its report goes
    in the commit message)."""
    bag = ROOT / "bags" / "golden" / f"{name}.mcap"
    axles = axle_namespaces(bag)
    assert len(axles) == (4 if name == "bobo_vehicle" else 1)
    for ns in axles:
        result = resim(bag, namespace=ns)
        assert result.within, (ns, result.as_dict())
        assert result.torque.steps_compared == round(duration_s * 1000) + 1
        assert result.virtual_sensors is not None and result.virtual_sensors.steps_compared > 1000
        assert result.transitions_recorded and result.assumed == []


def test_a_changed_controller_is_caught_by_the_golden_bags() -> None:
    """The virtual absorber's bag with the PI's gain changed: found different from the first step it acts."""
    bag = ROOT / "bags" / "golden" / "virtual_absorber.mcap"
    changed = resim(bag, {"tn_s": "0.2"})
    assert not changed.within and changed.torque.first_step_beyond is not None
    assert changed.torque.first_step_beyond <= 10 and changed.torque.max_abs > 1.0
