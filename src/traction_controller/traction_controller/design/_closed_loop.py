"""The closed-loop harness of the offline measurements: one drive on a slip reference (Fig. 2.10)."""

from __future__ import annotations

import math
from collections.abc import Callable

from traction_plant.drivetrain import DriveTrain
from traction_plant.simulation import PlantConfig, PlantOutputs, Simulator

#: ``controller(omega1_ref_motor_rad_s, measured_motor_speed_rad_s, estimated_torque_nm) -> T*``
Controller = Callable[[float, float, float], float]


def ramp(slip_m_s: float, ramp_s: float) -> Callable[[float], float]:
    """The slip demand ``dv*(t) = slip_m_s min(1, t / ramp_s)`` (the start-up every measurement uses)."""

    def reference(t_s: float) -> float:
        return slip_m_s * min(1.0, t_s / ramp_s)

    return reference


class SlipLoop:
    """The plant (:class:`~traction_plant.simulation.Simulator`) closed by a controller on a slip demand.

    Each :meth:`step` reads the plant's outputs, forms the motor-speed reference of Fig. 2.10,
    ``omega1* = (v_t + dv*(t)) / r_w * u``, asks the controller for ``T*`` from it, the measured motor speed
    and the torque estimate, adds ``extra_nm`` (a burst that starts an event) and advances the plant by one
    control period. The campaign's events (:func:`traction_bringup.campaign.run_event`), the nonlinear
    damping limits (:mod:`traction_controller.limits`) and the plant tests' PI loop all run on it.
    """

    def __init__(self, cfg: PlantConfig, slip_reference: Callable[[float], float]) -> None:
        self.cfg = cfg
        self.sim = Simulator(cfg)
        model = DriveTrain(cfg.drivetrain)
        self.gear_ratio = model.gear_ratio()
        #: the wheelset-torsion (2nd) mode, Hz: where an event rings and where a burst starts one
        self.wheelset_mode_hz = float(model.modal_analysis().frequencies_hz[2])
        self.wheel_radius_m = cfg.drivetrain.wheel_radius_m
        self.slip_reference = slip_reference
        self.dt_s = cfg.dt_s
        #: the last command (``T*`` with the burst), N*m
        self.command_nm = 0.0

    def motor_speed_reference_rad_s(self, k: int, train_speed_m_s: float) -> float:
        """``omega1*`` of step ``k`` at the train speed (Fig. 2.10)."""
        return (train_speed_m_s + self.slip_reference(k * self.dt_s)) / self.wheel_radius_m * self.gear_ratio

    def step(self, k: int, controller: Controller, extra_nm: float = 0.0) -> PlantOutputs:
        """One control period of step ``k``; returns the outputs the controller saw (before the advance)."""
        o = self.sim.outputs()
        w_ref = self.motor_speed_reference_rad_s(k, o.train_speed_m_s)
        cmd = controller(w_ref, o.measured_motor_speed_rad_s, o.estimated_torque_nm)
        if extra_nm != 0.0:
            cmd += extra_nm
        self.command_nm = cmd
        self.sim.advance(cmd)
        return o

    def burst_nm(self, t_s: float, start_s: float, amplitude_nm: float) -> float:
        """A burst at the wheelset-torsion frequency started at ``start_s``: ``A sin(2 pi f (t - t0))``."""
        return amplitude_nm * math.sin(2 * math.pi * self.wheelset_mode_hz * (t_s - start_s))
