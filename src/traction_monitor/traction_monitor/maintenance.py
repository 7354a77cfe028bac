"""Maintenance diagnostics from the estimated condition and fatigue damage (Sec. 4.3.4, 8.2).

The estimator reports the rubber-joint stiffness ratio ``c_r'`` and the wheel
radius ratio ``r_w'`` (Eq. 4.36-4.37, 8.1-8.2); the monitor's rainflow
counting gives the Miner damage sums of the wheelset and hollow shafts. Each
is compared with documented limits and turned into a recommendation at level
OK, WARN or ERROR (the levels of ``diagnostic_msgs/DiagnosticStatus``).

Limits (:class:`MaintenanceLimits`):

* rubber joints: the seed's fully aged state is ``c_r' = 2.25``; WARN from
  1.8 (plan the replacement at the next workshop visit), ERROR from 2.25;
* wheels: the seed's fully worn state is ``r_w' = 0.898`` (1150 -> 1033 mm);
  WARN below 0.92 (schedule reprofiling / check the remaining tread), ERROR at
  0.898 and below (wear limit: replace the wheel discs);
* damage: WARN from 0.5 (schedule a wheelset inspection: crack testing of the
  shaft), ERROR from 1.0 (take the axle out of service).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from traction_contract.errors import ParameterError
from traction_runtime.findings import Finding, Level

__all__ = ["Finding", "Level", "MaintenanceLimits", "assess"]


@dataclass(frozen=True)
class MaintenanceLimits:
    """Thresholds of the recommendations (see the module docstring for their origin)."""

    rubber_warn: float = 1.8
    rubber_error: float = 2.25
    wheel_warn: float = 0.92
    wheel_error: float = 0.898
    damage_warn: float = 0.5
    damage_error: float = 1.0

    def __post_init__(self) -> None:
        if not 1.0 < self.rubber_warn < self.rubber_error:
            raise ParameterError(f"need 1 < rubber_warn < rubber_error, got {self.rubber_warn}, {self.rubber_error}")
        if not 0.8 < self.wheel_error < self.wheel_warn < 1.0:
            raise ParameterError(f"need 0.8 < wheel_error < wheel_warn < 1, got {self.wheel_error}, {self.wheel_warn}")
        if not 0.0 < self.damage_warn < self.damage_error:
            raise ParameterError(f"need 0 < damage_warn < damage_error, got {self.damage_warn}, {self.damage_error}")


def assess(
    rubber_stiffness_ratio: float | None,
    wheel_radius_ratio: float | None,
    wheelset_shaft_damage: float,
    hollow_shaft_damage: float,
    limits: MaintenanceLimits | None = None,
) -> list[Finding]:
    """The maintenance diagnosis (Sec. 4.3.4, Sec. 8.2): recommendations for the rubber joints, the wheels
    and the two shafts.

    Parameters
    ----------
    rubber_stiffness_ratio
        ``c_r'`` estimated from the reduced model (``None`` or NaN: no estimate yet).
    wheel_radius_ratio
        ``r_w'`` estimated from the reduced model (``None`` or NaN: no estimate yet).
    wheelset_shaft_damage, hollow_shaft_damage
        The accumulated Miner damage of each shaft (rainflow counting on its torque).
    limits
        The warning and error limits (default :class:`MaintenanceLimits`).

    Returns
    -------
    list of Finding
        One finding each for the rubber joints, the wheels, the wheelset shaft and the hollow shaft: OK,
        WARN (no estimate yet, or plan the work) or ERROR (replace, or take the axle out of service), with
        the value that decided it.
    """
    lim = limits or MaintenanceLimits()
    out: list[Finding] = []
    if rubber_stiffness_ratio is None or not math.isfinite(rubber_stiffness_ratio):
        out.append(Finding("rubber joints", Level.WARN, "no estimate of c_r' yet (no reduced model)", {}))
    else:
        c = rubber_stiffness_ratio
        if c >= lim.rubber_error:
            lvl, msg = Level.ERROR, "rubber joints fully aged: replace them"
        elif c >= lim.rubber_warn:
            lvl, msg = (
                Level.WARN,
                "rubber joints ageing: plan their replacement at the next workshop visit",
            )
        else:
            lvl, msg = Level.OK, "rubber joints within limits"
        out.append(Finding("rubber joints", lvl, msg, {"c_r_ratio": f"{c:.3f}"}))
    if wheel_radius_ratio is None or not math.isfinite(wheel_radius_ratio):
        out.append(Finding("wheels", Level.WARN, "no estimate of r_w' yet (no reduced model)", {}))
    else:
        r = wheel_radius_ratio
        if r <= lim.wheel_error:
            lvl, msg = Level.ERROR, "wheels at the wear limit: replace the wheel discs"
        elif r < lim.wheel_warn:
            lvl, msg = Level.WARN, "wheels worn: schedule reprofiling or replacement"
        else:
            lvl, msg = Level.OK, "wheels within limits"
        out.append(Finding("wheels", lvl, msg, {"r_w_ratio": f"{r:.4f}"}))
    for name, d in (
        ("wheelset shaft", wheelset_shaft_damage),
        ("hollow shaft", hollow_shaft_damage),
    ):
        if d >= lim.damage_error:
            lvl, msg = (
                Level.ERROR,
                f"{name} fatigue damage >= {lim.damage_error:g}: take the axle out of service",
            )
        elif d >= lim.damage_warn:
            lvl, msg = (
                Level.WARN,
                f"{name} fatigue damage >= {lim.damage_warn:g}: schedule wheelset inspection",
            )
        else:
            lvl, msg = Level.OK, f"{name} fatigue damage within limits"
        out.append(Finding(name, lvl, msg, {"miner_damage": f"{d:.3e}"}))
    return out
