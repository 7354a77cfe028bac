"""The on-disk cache of the design model (``tuning.design_model_for``): same model, keyed by parameters and code."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from traction_controller import tuning
from traction_estimator.reduced_model import full_model_reference, modal_approximation
from traction_plant.drivetrain import DriveTrain
from traction_plant.params_io import load_drivetrain


def _fail(*_: object) -> None:
    raise AssertionError("the modal approximation ran although the model was cached")


def test_cached_model_is_the_computed_one_and_skips_the_search(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(tuning.CACHE_ENV, str(tmp_path))
    params = load_drivetrain("unbranched_curved_tooth")
    direct = modal_approximation(full_model_reference(DriveTrain(params))).model
    first = tuning.design_model_for(params)
    assert first == direct  # bit-identical, every field
    assert len(list(tmp_path.glob("design-model-*.json"))) == 1
    monkeypatch.setattr(tuning, "modal_approximation", _fail)
    assert tuning.design_model_for(params) == direct


def test_other_parameters_miss_and_a_corrupt_file_is_recomputed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(tuning.CACHE_ENV, str(tmp_path))
    params = load_drivetrain("branched")
    worn = dataclasses.replace(params, wheel_radius_ratio=0.95)
    assert tuning.design_model_key(params) != tuning.design_model_key(worn)
    model = tuning.design_model_for(params)
    (cached,) = tmp_path.glob("design-model-*.json")
    cached.write_text('{"key": "truncated')  # a torn write
    assert tuning.design_model_for(params) == model
    assert tuning.design_model_for(worn) != model
    assert len(list(tmp_path.glob("design-model-*.json"))) == 2


def test_cache_off_and_an_unwritable_directory_only_cost_time(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    params = load_drivetrain("branched")
    monkeypatch.setenv(tuning.CACHE_ENV, "off")
    model = tuning.design_model_for(params)
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setenv(tuning.CACHE_ENV, str(blocker / "cache"))
    assert tuning.design_model_for(params) == model
