"""A second, independent integrator of the same plant (:mod:`traction_plant.simulation`)."""

from __future__ import annotations

import numpy as np

from traction_plant.batch_stepper import BatchSimulator
from traction_plant.plant_model import FloatArray, PlantConfig


class ReferenceSimulator:
    """A second, independent integrator: ``scipy.integrate.solve_ivp`` per control period.

    Same plant equations and the same dead-time / zero-order-hold treatment of
    ``T*`` as :class:`Simulator`, but the nonlinear inputs are evaluated inside
    an adaptive Runge-Kutta method (DOP853) instead of the exact-discretisation
    predictor-corrector. Used to check the fast integrator and as the
    benchmark baseline. Ideal sensor only (measured speed = mean motor speed
    over the period).
    """

    def __init__(self, cfg: PlantConfig, rtol: float = 1e-9, atol: float = 1e-9, method: str = "DOP853") -> None:
        self.cfg = cfg
        self._batch = BatchSimulator(cfg, 1)
        self.model = self._batch.model
        self.z = self._batch.z[0].copy()
        self.rtol, self.atol, self.method = rtol, atol, method
        self._u = np.zeros((1, self.model.n_nl))
        self._prev_cmd = 0.0
        self.step_index = 0
        self.nfev = 0
        self.measured_motor_speed_rad_s = float(self.z[cfg.drivetrain.motor - 1])

    def _rhs(self, _t: float, z: FloatArray, tr: float) -> FloatArray:
        self._batch._nonlinear(z[None, :], self._u)
        md = self.model
        return np.asarray(md.a @ z + md.b_ref * tr + md.b_nl @ self._u[0])

    def wheelset_shaft_torque_nm(self) -> float:
        """Linear shaft torque T67 at the current state (no backlash)."""
        md = self.model
        return float((md.torque_matrix @ self.z[: md.n + md.m])[md.k_wheelset])

    def advance(self, torque_reference_nm: float) -> None:
        """Integrate one control period (dead time: the previous command first)."""
        from scipy.integrate import solve_ivp

        cfg = self.cfg
        lim = cfg.actuator.torque_limit_nm
        cmd = min(max(float(torque_reference_nm), -lim), lim)
        td = min(round(cfg.actuator.dead_time_s / cfg.h_s) * cfg.h_s, cfg.dt_s)
        t = self.step_index * cfg.dt_s
        angle0 = float(self.z[self.model.i_phi])
        for ta, tb, tr in ((0.0, td, self._prev_cmd), (td, cfg.dt_s, cmd)):
            if tb - ta <= 0:
                continue
            sol = solve_ivp(
                self._rhs,
                (t + ta, t + tb),
                self.z,
                method=self.method,
                rtol=self.rtol,
                atol=self.atol,
                args=(tr,),
            )
            self.z = sol.y[:, -1]
            self.nfev += int(sol.nfev)
        self._prev_cmd = cmd
        self.measured_motor_speed_rad_s = (float(self.z[self.model.i_phi]) - angle0) / cfg.dt_s
        self.step_index += 1
