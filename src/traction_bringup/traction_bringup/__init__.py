"""Composition root: the ``traction`` command, scenarios and graph configurations."""

from __future__ import annotations

__version__ = "0.1.0"
