"""Modal estimator and virtual sensors.

Reduced-model identification, parameter estimation, natural identification and
observers (seed Ch. 4-5). The core has no ROS import.
"""

from __future__ import annotations

__version__ = "0.1.0"
