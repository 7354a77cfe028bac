"""Traction controller.

PI speed control, passive readhesion, modal state control, virtual absorber and
filters, and the looping state machine (seed Ch. 6). The core has no ROS import.
"""

from __future__ import annotations

__version__ = "0.1.0"
