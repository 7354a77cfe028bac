"""The one positive-number check every package uses."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from traction_contract.errors import ParameterError
from traction_runtime.validation import require_fields_positive, require_positive


@pytest.mark.parametrize(
    ("value", "allow_zero", "message"),
    [
        (0.0, False, "x must be finite and > 0, got 0.0"),
        (-1, True, "x must be finite and >= 0, got -1"),
        (math.nan, True, "x must be finite and >= 0, got nan"),
        (math.inf, False, "x must be finite and > 0, got inf"),
        ("3", False, "x must be a finite number > 0, got '3'"),
        (True, False, "x must be a finite number > 0, got True"),
    ],
)
def test_bad_values_are_named_with_the_bound(value: object, allow_zero: bool, message: str) -> None:
    with pytest.raises(ParameterError) as err:
        require_positive("x", value, allow_zero=allow_zero)  # type: ignore[arg-type]
    assert str(err.value) == message


def test_good_values_come_back_as_floats() -> None:
    assert require_positive("x", 0, allow_zero=True) == 0.0
    got = require_positive("x", np.float32(2.5))  # type: ignore[arg-type]
    assert got == 2.5 and type(got) is float


def test_dataclass_fields_are_named_by_class_and_field() -> None:
    @dataclass(frozen=True)
    class Gains:
        kp: float = 1.0
        ki: float = 0.0

        def __post_init__(self) -> None:
            require_fields_positive(self, "kp")
            require_fields_positive(self, "ki", allow_zero=True)

    Gains()
    with pytest.raises(ParameterError, match=r"^Gains\.ki must be finite and >= 0, got -0\.5$"):
        Gains(ki=-0.5)
