"""Message classes by name: the contract's ``pkg/msg/Type`` strings to the generated Python classes."""

from __future__ import annotations

import importlib
from functools import cache
from typing import Any

from traction_contract.errors import UnknownMessageTypeError


@cache
def message_class(type_name: str) -> Any:
    """``pkg/msg/Type`` (or ``pkg/Type``) to the generated Python class.

    Raises
    ------
    UnknownMessageTypeError
        The name is malformed or its package is not installed.
    """
    parts = type_name.split("/")
    if len(parts) == 2:
        parts.insert(1, "msg")
    if len(parts) != 3 or not all(parts):
        raise UnknownMessageTypeError(f"message type {type_name!r} is not pkg/msg/Type")
    pkg, kind, name = parts
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError):
        raise UnknownMessageTypeError(f"message type {type_name} is not installed") from None
