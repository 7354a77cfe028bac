"""Strict JSON for everything the project prints or writes for other programs to read.

Python's :func:`json.dumps` writes ``NaN`` and ``Infinity`` for non-finite floats: not JSON (RFC 8259), and
``jq``, browsers and most other parsers refuse the whole document. Our results have honest non-finite values
(an event's rise coefficient when the envelope rose too fast to fit, an unbounded damping limit), so every
summary, ``--json`` output and results table goes through :func:`dumps`, which writes them as ``null``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any


def finite_or_none(obj: Any) -> Any:
    """``obj`` with every non-finite float (at any depth of dicts, lists and tuples) replaced by ``None``."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, Mapping):
        return {k: finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_none(v) for v in obj]
    return obj


def dumps(obj: Any, **kwargs: Any) -> str:
    """:func:`json.dumps` of :func:`finite_or_none` ``(obj)``; never writes ``NaN`` or ``Infinity``."""
    return json.dumps(finite_or_none(obj), allow_nan=False, **kwargs)
