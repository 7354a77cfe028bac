"""The scheme registry: one entry per scheme, read by everything that names one.

Each entry's runtime controller is checked against its own linear form (the state space
:mod:`traction_controller.linear_analysis` analyses), simulated independently in the linear range; its
``reset`` against a fresh build; the names against the node, the scenario loader, the CLI and the campaign.
"""

from __future__ import annotations

import numpy as np
import pytest

from traction_contract.errors import ParameterError
from traction_controller.schemes import REGISTRY, Scheme, by_campaign_column, by_status_code, lookup, names
from traction_plant.params_io import load_drivetrain

BRANCHED = load_drivetrain("branched")


def _inputs(n: int = 400, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Small speed and torque samples (the linear range), both starting at 0 (the controllers' offsets)."""
    rng = np.random.default_rng(seed)
    w = np.concatenate([[0.0], rng.normal(0.0, 0.01, n - 1)])
    te = np.concatenate([[0.0], rng.normal(0.0, 5.0, n - 1)])
    return w, te


@pytest.mark.parametrize("scheme", list(Scheme), ids=[s.value for s in Scheme])
def test_each_schemes_controller_is_its_linear_form(scheme: Scheme) -> None:
    ctrl = REGISTRY[scheme].controller(BRANCHED)
    lin = ctrl.linear()
    w, te = _inputs()
    x = np.zeros(lin.a.shape[0])
    want, got = np.empty(w.size), np.empty(w.size)
    for k in range(w.size):
        y = np.array([w[k], te[k]])
        want[k] = lin.c @ x + lin.d @ y
        x = lin.a @ x + lin.b @ y
        got[k] = ctrl.step(0.0, float(w[k]), float(te[k]))
    assert np.max(np.abs(want)) > 10.0  # the test drives the controller, not its zero
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


@pytest.mark.parametrize("scheme", list(Scheme), ids=[s.value for s in Scheme])
def test_reset_returns_a_controller_to_how_it_was_built(scheme: Scheme) -> None:
    used = REGISTRY[scheme].controller(BRANCHED)
    fresh = REGISTRY[scheme].controller(BRANCHED)
    w, te = _inputs(200, seed=2)
    first = [used.step(101.0, 100.0 + w[k], 3000.0 + te[k]) for k in range(200)]
    used.reset()
    again = [used.step(101.0, 100.0 + w[k], 3000.0 + te[k]) for k in range(200)]
    baseline = [fresh.step(101.0, 100.0 + w[k], 3000.0 + te[k]) for k in range(200)]
    assert again == baseline == first


def test_names_aliases_and_the_analysis_only_schemes() -> None:
    assert lookup("standard_pi").scheme is Scheme.STANDARD
    assert set(names(runtime_only=True)) == {
        "standard",
        "standard_pi",
        "passive",
        "modal_state",
        "virtual_absorber",
        "virtual_filters",
    }
    with pytest.raises(ParameterError, match=r"'virtual_absorber_case3' is an analysis-only scheme.*case III"):
        lookup("virtual_absorber_case3", runtime=True)
    assert lookup("virtual_absorber_case3").scheme is Scheme.VIRTUAL_ABSORBER_CASE3
    with pytest.raises(ParameterError, match=r"'pid' is unknown; available: standard, standard_pi, passive"):
        lookup("pid", runtime=True)
    assert by_status_code(4) is REGISTRY[Scheme.PASSIVE] and by_status_code(9) is None


def test_the_campaign_columns_are_the_registrys() -> None:
    from traction_bringup.campaign import SEED_TABLE_8_1, CampaignScheme

    columns = [e.campaign_column for e in REGISTRY.values() if e.campaign_column]
    assert columns == [c.value for c in CampaignScheme]
    assert set(SEED_TABLE_8_1) == set(columns) - {"virtual_filters_passive"}  # the seed's table has four
    assert all(by_campaign_column(c).runtime for c in columns)
    with pytest.raises(ParameterError, match="campaign scheme 'x' is unknown; available: standard, standard_passive"):
        by_campaign_column("x")


def test_the_core_refuses_an_analysis_only_scheme() -> None:
    from traction_controller.core import CoreParameters

    with pytest.raises(ParameterError, match=r"virtual_absorber_eq631.*analysis-only"):
        CoreParameters(Scheme.VIRTUAL_ABSORBER_EQ631)


def test_the_command_line_offers_every_scheme() -> None:
    from traction_bringup.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    dl = sub.choices["damping-limit"]  # type: ignore[index]
    choices = next(a.choices for a in dl._actions if a.dest == "scheme")
    assert list(choices) == [s.value for s in Scheme]
