"""A locomotive's inverters: each drives the axles of its group with one torque reference (seed Sec. 2.1.1).

Individual axle control (the European locomotive, Fig. 2.3) has one PWM inverter per drive: every group is
one axle and its torque reference is the axle's. Group axle control (the Japanese locomotive, Fig. 2.8)
feeds two asynchronous machines from one inverter. Its torque control sets the group's torque; how the two
machines share it is not the inverter's choice. On one stator frequency the faster machine runs at less
slip and gives less torque. Linearised in the machines' stable region, with the slope ``k_s`` of their
torque-slip characteristic at the motor shaft
(:meth:`~traction_plant.vehicle.VehicleParameters.machine_slope_nms_per_rad`)::

    T*_i = T*_c - k_s (omega_m,i - mean_{j in group} omega_m,j)

This is the model of :mod:`traction_controller.group_control`, whose exact split into the controlled sum mode
and the uncontrolled difference mode it makes runnable on the nonlinear plant. It is taken at the sampling
instant from the true rotor speeds and held over the period through each axle's actuator (Eq. 2.2), as every
torque reference of the plant is. The machines' slope acts continuously, so sampled and held it lags about
half a period more: the approximation is on the safe side.

What the group's controller reads (:meth:`InverterGroups.combine`) is the mean of its machines' measured
speeds and of their torque estimates: one stator voltage system, one speed and torque signal of the group.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from traction_contract.errors import ParameterError, SimulationError
from traction_runtime.validation import require_positive

FloatArray = NDArray[np.float64]


class InverterGroups:
    """The inverters of a vehicle: which axles each one drives, and how they share its torque (module docstring).

    Parameters
    ----------
    groups
        Each inverter's axles (1-based), every axle in exactly one group (``VehicleParameters.groups``).
    torque_slip_slope_nms_per_rad
        ``k_s``, N*m*s/rad (0: every machine follows the group's reference exactly).

    Attributes
    ----------
    n_groups, n_axles
        Inverters and axles.
    """

    def __init__(self, groups: Sequence[Sequence[int]], torque_slip_slope_nms_per_rad: float) -> None:
        self.k_s = require_positive("torque_slip_slope_nms_per_rad", torque_slip_slope_nms_per_rad, allow_zero=True)
        self.groups = tuple(tuple(int(a) for a in g) for g in groups)
        axles = sorted(a for g in self.groups for a in g)
        if not self.groups or axles != list(range(1, len(axles) + 1)):
            raise ParameterError(f"inverter groups must hold every axle 1..n once, got {[list(g) for g in groups]}")
        self.n_groups, self.n_axles = len(self.groups), len(axles)
        #: group g is axle g: channels and axles are one (the split is the identity)
        self.identity = self.groups == tuple((a,) for a in range(1, len(axles) + 1))
        expand = np.zeros((self.n_axles, self.n_groups))  # axle i takes its group's reference
        for g, members in enumerate(self.groups):
            expand[[a - 1 for a in members], g] = 1.0
        self._expand = expand
        self._mean = expand.T / expand.sum(axis=0)[:, None]  # (n_groups, n_axles): a group's mean
        self._deviation = np.eye(self.n_axles) - expand @ self._mean  # omega_i - its group's mean
        self._buffer = np.zeros(self.n_axles)

    def group_of(self, axle: int) -> int:
        """The 1-based group of the 1-based ``axle``."""
        for g, members in enumerate(self.groups, start=1):
            if axle in members:
                return g
        raise SimulationError(f"axle {axle!r} is in no inverter group (axles 1-{self.n_axles})")

    def split(self, group_torques_nm: FloatArray, motor_speeds_rad_s: FloatArray, out: FloatArray) -> FloatArray:
        """Each axle's torque reference ``T*_i`` (module docstring) into ``out`` ``(n_axles,)``, N*m.

        Parameters
        ----------
        group_torques_nm
            ``T*_c`` of every group ``(n_groups,)``, N*m.
        motor_speeds_rad_s
            Every axle's true rotor speed ``(n_axles,)``, rad/s.
        out
            Written in place and returned (no allocation per step).
        """
        if self.identity:
            out[:] = group_torques_nm
            return out
        np.matmul(self._deviation, motor_speeds_rad_s, out=self._buffer)
        np.multiply(self._buffer, self.k_s, out=self._buffer)
        np.matmul(self._expand, group_torques_nm, out=out)
        np.subtract(out, self._buffer, out=out)
        return out

    def combine(self, axle_values: FloatArray, out: FloatArray | None = None) -> FloatArray:
        """Every group's mean of ``axle_values`` ``(n_axles,)``: what its controller reads, ``(n_groups,)``,
        into ``out`` if given (no allocation per step). Each mean is taken over the group's own members only,
        so that one axle's NaN reaches its own group's controller and no other's."""
        result = np.empty(self.n_groups) if out is None else out
        for g, members in enumerate(self.groups):
            result[g] = sum(axle_values[a - 1] for a in members) / len(members)
        return result
