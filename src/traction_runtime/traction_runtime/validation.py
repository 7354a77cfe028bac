"""The one check of a number that must be finite and positive, with the message every package gives.

``require_positive("Watchdog.timeout_s", -1.0)`` raises
:class:`~traction_contract.errors.ParameterError` ``Watchdog.timeout_s must be finite and > 0, got -1.0``;
:func:`require_fields_positive` does it for fields of a frozen dataclass in ``__post_init__``, named
``Class.field``; :func:`require_int_in` checks a count.
"""

from __future__ import annotations

import math
import numbers

from traction_contract.errors import ParameterError


def require_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """``value`` as a float if it is finite and > 0 (``allow_zero``: >= 0).

    Raises
    ------
    ParameterError
        Not a number, not finite, or below the bound; the message names ``name``, the bound and the value.
    """
    bound = ">= 0" if allow_zero else "> 0"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):  # a YAML string or flag is no number
        raise ParameterError(f"{name} must be a finite number {bound}, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        raise ParameterError(f"{name} must be finite and {bound}, got {value!r}")
    return v


def require_fields_positive(obj: object, *fields: str, allow_zero: bool = False) -> None:
    """:func:`require_positive` for each of ``fields`` of ``obj``, named ``type(obj).__name__.field``."""
    owner = type(obj).__name__
    for f in fields:
        require_positive(f"{owner}.{f}", getattr(obj, f), allow_zero=allow_zero)


def require_int_in(name: str, value: object, lo: int, hi: int) -> int:
    """``value`` if it is an int (not a bool, not a float) in ``[lo, hi]``; else
    :class:`~traction_contract.errors.ParameterError` ``NAME must be an int in [lo, hi], got VALUE``."""
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ParameterError(f"{name} must be an int in [{lo}, {hi}], got {value!r}")
    return value
