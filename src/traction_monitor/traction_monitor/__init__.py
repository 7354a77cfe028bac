"""Histogram and maintenance monitor.

Load-cycle and gradient spectra, rainflow damage, maintenance diagnostics, the
MCAP recorder, replay and reports (seed Ch. 8).
"""

from __future__ import annotations

__version__ = "0.1.0"
