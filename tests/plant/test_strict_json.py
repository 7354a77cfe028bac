"""Strict JSON output: non-finite floats become ``null`` at any depth, and the summary prints ``n/a``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from traction_runtime.strict_json import dumps, finite_or_none


def test_non_finite_floats_become_null_at_any_depth() -> None:
    obj = {"a": math.nan, "b": [1.5, math.inf, {"c": -math.inf, "d": (2.0, math.nan)}], "e": "nan", "f": 3}
    text = dumps(obj, sort_keys=True)
    assert json.loads(text) == {"a": None, "b": [1.5, None, {"c": None, "d": [2.0, None]}], "e": "nan", "f": 3}
    assert "NaN" not in text and "Infinity" not in text
    # numpy float64 is a float: handled the same way
    assert finite_or_none([np.float64("nan"), np.float64(2.5)]) == [None, 2.5]


def test_python_json_would_have_written_invalid_json() -> None:
    # the reason for the module: the standard library writes NaN, which strict parsers refuse
    assert json.dumps({"x": math.nan}) == '{"x": NaN}'
    with pytest.raises(ValueError, match="not JSON compliant"):
        json.dumps({"x": math.nan}, allow_nan=False)
    assert dumps({"x": math.nan}) == '{"x": null}'


def test_summary_prints_n_a_for_an_unmeasured_rise_coefficient() -> None:
    from traction_bringup.summary import _number

    assert _number(math.nan, "6.2f") == "   n/a"
    assert _number(None, "+.3f") == "   n/a"
    assert _number(-0.0904, "+.3f") == "-0.090"
    assert _number(10.594, "6.2f") == " 10.59"
