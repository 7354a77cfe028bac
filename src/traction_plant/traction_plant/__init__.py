"""Plant simulation: multi-inertia drive-trains, actuator, wheel-rail adhesion, train, sensors.

The numerical core has no ROS import; ``traction_plant.node`` is the thin rclpy adapter.
"""

from __future__ import annotations

__version__ = "0.1.0"
