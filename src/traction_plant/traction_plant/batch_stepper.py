"""The batch stepper: ``N`` plants of one drive-train advanced as arrays (:mod:`traction_plant.simulation`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from traction_contract.errors import ParameterError, SimulationError
from traction_plant.adhesion import AdhesionCurve
from traction_plant.plant_model import (
    AdhesionState,
    FloatArray,
    PlantConfig,
    PlantModel,
    checked_brake_torques,
    deadband,
)


class BatchSimulator:
    """``N`` independent plants of one drive-train, advanced together (campaigns).

    Scenario-specific inputs: adhesion curves per wheel (``(N,)`` arrays of the
    four curve parameters, set by :meth:`set_curves`), the torque reference
    ``(N,)`` per step, brake torques, and the fluctuation noise. Wear state and
    drive-train are shared (they fix the discretisation).

    Internally the states are the columns of ``Z`` (``n_z x N``) so that every
    signal is a contiguous row, and each half of the Heun step is one matrix
    product with a stacked operator::

        [Z_p; s_p] = [M1; S M1] [Z; s; U_0; r],  M1 = [Phi, 0, Gamma_0, gamma_r]
        [Z'; s']   = [M2; S M2] [Z_p; s_p; U_1; U_0],  M2 = [I, 0, Gamma_1, -Gamma_1]

    where ``S`` maps a state to the two wheel slips ``r_w omega_w - v_t`` and the
    twists of the backlash shafts, so the inputs of the adhesion law and the
    dead band come out of the same products. Backlash uses one operator pair per
    contact mode (``PlantModel.modes``, its operators ``m1s`` / ``m2s``); scenarios in different modes
    are grouped. The train
    resistance ``F_res(v)`` is held over each control period (the train speed
    changes by about 1e-4 m/s in 1 ms). Work buffers are allocated once.
    """

    def __init__(self, cfg: PlantConfig, n_scenarios: int, track_energy: bool = False) -> None:
        if n_scenarios < 1:
            raise ParameterError(f"n_scenarios must be >= 1, got {n_scenarios}")
        self.cfg = cfg
        self.model = md = PlantModel(cfg)
        self.n_scenarios = n = n_scenarios
        nz, k = md.nz, md.n_nl
        self._k = k
        nbl = len(md.backlash)
        self._nbl = nbl
        sel = md.sel_ext
        self._sel_ext = sel
        ns = md.ns
        self._m1s, self._m2s = md.m1s, md.m2s
        self._bits = (2 ** np.arange(len(md.backlash))).reshape(-1, 1)
        self._w1 = np.zeros((nz + ns + k + 1, n))  # [Z; dv; theta_bl; U0; r]
        self._w2 = np.zeros((nz + ns + 2 * k, n))  # [Zp; dvp; theta_bl_p; U1; U0]
        self._w1[:nz] = md.initial_state(cfg.initial_speed_m_s)[:, None]
        self._w1[nz : nz + ns] = sel @ self._w1[:nz]
        self._ns = ns
        # backlash offsets: node torques = -G_bl dT, dT = -+ c Delta phi_b / 2 in contact
        half = md.backlash_half
        self._bl_lo, self._bl_hi = -half, half
        self._bl_c = md.backlash_c
        self._g_bl = md.g_bl
        self._bl_buf = np.zeros((nbl, n))
        self._bl_half = half
        self._bl_c_half = self._bl_c * half
        self._mode0 = np.zeros(n, dtype=int)
        self.step_index = 0
        self.distance_m = np.zeros(n)
        self._delay = round(cfg.actuator.dead_time_s / cfg.h_s)
        self._ref_hist = np.zeros((self._delay // cfg.substeps + 2, n))
        #: the adhesion the wheels see (segment, curves, fluctuation)
        self.adhesion = ad = AdhesionState(md, n)
        self._exp_coef, self._exp_amp, self._c0 = ad.exp_coef, ad.exp_amp, ad.c0  # updated in place
        self._big = np.zeros((4, n))
        self._res_over_m = np.zeros(n)
        self.brake_torques_nm = np.zeros((len(cfg.drivetrain.brakes), n))
        self._acc_gain = md.acc_gain
        self._views1 = self._views(self._w1[nz : nz + ns], self._w1[nz + ns : nz + ns + k])
        self._views2 = self._views(self._w2[nz : nz + ns], self._w2[nz + ns : nz + ns + k])
        self.track_energy = track_energy
        self.energy = {key: np.zeros(n) for key in ("motor", "dissipated", "rail", "train")}

    @property
    def z(self) -> FloatArray:
        """States as an ``(N, n_z)`` view (row ``i`` is scenario ``i``)."""
        return self._w1[: self.model.nz].T

    @property
    def curves(self) -> FloatArray:
        """The adhesion curves ``(wheel, (mu_r, B, mu_f, lambda), scenario)`` (:class:`AdhesionState`)."""
        return self.adhesion.curves

    def set_curves(
        self,
        direct: AdhesionCurve | list[AdhesionCurve],
        indirect: AdhesionCurve | list[AdhesionCurve],
    ) -> None:
        """Set the adhesion curve of each wheel (one for all, or one per scenario)."""
        self.adhesion.set_curves(direct, indirect)

    def set_brake_torques(self, torques_nm: FloatArray) -> None:
        """Brake torques on the drive's brake inertias, ``(n_brakes,)`` or ``(n_brakes, N)``, N*m.

        A positive torque opposes forward rotation; held until changed.
        """
        self.brake_torques_nm[:] = checked_brake_torques(torques_nm, self.brake_torques_nm, self.cfg.drivetrain.brakes)

    def _views(self, sel_out: FloatArray, u: FloatArray) -> tuple[Any, ...]:
        """Row views used by :meth:`_forces` (built once per buffer)."""
        brakes = [u[c] for c in self.model.brake_cols]
        return sel_out[:2], sel_out[2:], u, u[0:2], u[2:-1], u[-1], brakes

    def _forces(self, views: tuple[Any, ...]) -> None:
        """Adhesion torques and train acceleration of one buffer (Eq. 2.14-2.17).

        ``z_w = r_w N (1 + n_w) mu(dv_w)`` with the curve written as
        ``mu(|dv|) = (mu_r - mu_f) - mu_r e^{-B|dv|} + mu_f e^{-|dv|/lambda}`` and
        the sign of ``dv``; the train acceleration ``(n_a (z_d + z_i) / r_w -
        F_res) / m_t``. Backlash offsets and brakes: :meth:`_node_torques`. No
        allocation.
        """
        dv, u_z, u_acc = views[0], views[3], views[5]
        big = self._big
        np.abs(dv, out=big[:2])
        big[2:] = big[:2]
        big *= self._exp_coef
        np.exp(big, out=big)
        big *= self._exp_amp
        np.add(big[:2], big[2:], out=u_z)
        u_z += self._c0
        np.copysign(u_z, dv, out=u_z)  # lever * mu(|dv|) >= 0 on every admissible curve
        np.add(u_z[0], u_z[1], out=u_acc)
        u_acc *= self._acc_gain
        u_acc -= self._res_over_m

    def _node_torques(self, theta_bl: FloatArray, u_nodes: FloatArray, brakes: list[Any]) -> FloatArray:
        """Backlash offsets and brake torques at the start of a substep; returns the modes.

        Mode bit j is set where backlash shaft j is inside its dead band. In contact
        the offset ``dT = -sign(theta) c Delta phi_b / 2`` completes ``T = c db(theta)``
        (Eq. 2.8-2.9); node torques ``-G_bl dT``.
        """
        if self._nbl:
            sign_c_half = self._bl_buf  # = -dT = sign(theta) c Delta phi_b / 2
            np.copysign(self._bl_c_half, theta_bl, out=sign_c_half)
            open_ = np.abs(theta_bl) <= self._bl_half
            if open_.any():
                sign_c_half[open_] = 0.0
                modes = (open_ * self._bits).sum(axis=0)
            else:
                modes = self._mode0
            np.dot(self._g_bl, sign_c_half, out=u_nodes)
        else:
            modes = self._mode0
            if brakes:
                u_nodes.fill(0.0)
        for row, torque in zip(brakes, self.brake_torques_nm, strict=True):
            row -= torque  # noqa: PLW2901 - in-place on a row view
        return np.asarray(modes)

    def _resistance_over_mass(self, v: FloatArray) -> FloatArray:
        tr = self.cfg.train
        sv = np.abs(v)
        res = tr.resistance_n + sv * (tr.resistance_n_per_m_s + tr.resistance_n_per_m2_s2 * sv)
        return np.asarray(np.where(sv > 1e-3, np.sign(v) * res, 0.0) / tr.train_mass_kg)

    def _nonlinear(self, z: FloatArray, out: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Row-layout evaluation at arbitrary states ``z`` (N, n_z) into ``out`` (N, k).

        Uses the train resistance at these states (for the reference integrator).
        Returns the adhesion forces ``(F_d, F_i)``, N.
        """
        zc = np.ascontiguousarray(z.T)
        sel_out = self._sel_ext @ zc
        u = np.zeros((self._k, z.shape[0]))
        saved = self._res_over_m.copy()
        saved_buf = self._bl_buf
        try:
            self._res_over_m[:] = self._resistance_over_mass(zc[self.model.i_v])
            self._bl_buf = np.zeros((self._nbl, z.shape[0]))
            views = self._views(sel_out, u)
            self._forces(views)
            if self._nbl:
                # continuous form for the reference integrator: c (db(theta) - theta)
                clipped = np.clip(sel_out[2:], self._bl_lo, self._bl_hi) * self._bl_c
                u[2:-1] = self._g_bl @ clipped
            else:
                u[2:-1] = 0.0
            for c, torque in zip(self.model.brake_cols, self.brake_torques_nm, strict=True):
                u[c] -= torque[: z.shape[0]]
        finally:
            self._res_over_m[:] = saved
            self._bl_buf = saved_buf
        out[:] = u.T
        rw = self.model.rw
        return u[0] / rw, u[1] / rw

    def _power(self, zc: FloatArray, u: FloatArray) -> dict[str, FloatArray]:
        md = self.model
        om = zc[: md.n]
        diss = np.einsum("in,ij,jn->n", om, md.dt.damping_matrix, om)
        f = u[0:2] / md.rw
        power = {
            "motor": zc[md.i_te] * om[self.cfg.drivetrain.motor - 1],
            "dissipated": diss,
            "rail": md.rw * (f[0] * om[md.id] + f[1] * om[md.ii]),
            "train": self.cfg.train.n_axles * (f[0] + f[1]) * zc[md.i_v],
        }
        for b, torque in zip(self.cfg.drivetrain.brakes, self.brake_torques_nm, strict=True):
            power["dissipated"] = power["dissipated"] + torque * om[b - 1]
        return power

    def stored_energy(self) -> FloatArray:
        """Kinetic + elastic energy of the drive-train, J (backlash dead band included)."""
        md = self.model
        z = self._w1[: md.nz]
        om = z[: md.n]
        th = z[md.n : md.n + md.m].copy()
        for k in md.backlash:
            th[k] = deadband(th[k], self.cfg.drivetrain.shafts[k].backlash_rad)
        return 0.5 * (md.dt.j_kgm2 @ om**2) + 0.5 * (md.dt.c @ th**2)

    def advance(self, torque_reference_nm: FloatArray) -> None:
        """Integrate one control period with the given reference torques ``(N,)``."""
        cfg = self.cfg
        ref = np.asarray(torque_reference_nm, dtype=float)
        if ref.shape != (self.n_scenarios,) or not np.all(np.isfinite(ref)):
            raise SimulationError(f"torque reference must be {self.n_scenarios} finite values, got {ref!r}")
        lim = cfg.actuator.torque_limit_nm
        # the scenarios share the profile: distance triggers use the mean distance
        self.adhesion.update(self.step_index, float(self.distance_m.mean()))
        hist = self._ref_hist
        hist[1:] = hist[:-1]
        np.clip(ref, -lim, lim, out=hist[0])
        md = self.model
        nz, k = md.nz, self._k
        w1, w2 = self._w1, self._w2
        ns = self._ns
        z1 = w1[:nz]
        np.dot(self._sel_ext, z1, out=w1[nz : nz + ns])  # the state may have been set from outside
        self._res_over_m[:] = self._resistance_over_mass(z1[md.i_v])
        r = w1[nz + ns + k]
        u0, u0c = w1[nz + ns : nz + ns + k], w2[nz + ns + k :]
        out1, out2 = w2[: nz + ns], w1[: nz + ns]
        v1, v2 = self._views1, self._views2
        theta1, nodes0, nodes1, brakes0 = v1[1], v1[4], v2[4], v1[6]
        h = cfg.h_s
        nsub = cfg.substeps
        for j in range(nsub):
            lag = self._delay - j  # substeps of dead time left in this period
            r[:] = hist[0] if lag <= 0 else hist[(lag + nsub - 1) // nsub]
            modes = self._node_torques(theta1, nodes0, brakes0)
            self._forces(v1)
            if self.track_energy:
                p0 = self._power(z1, u0)
            u0c[:] = u0
            mode0 = int(modes[0])
            uniform = modes is self._mode0 or bool(np.all(modes == mode0))
            if uniform:
                np.dot(self._m1s[mode0], w1, out=out1)
            else:
                for mm in np.unique(modes):
                    cols = np.nonzero(modes == mm)[0]
                    out1[:, cols] = self._m1s[mm] @ w1[:, cols]
            nodes1[:] = nodes0  # offsets and brakes are held over the substep
            self._forces(v2)
            if uniform:
                np.dot(self._m2s[mode0], w2, out=out2)
            else:
                for mm in np.unique(modes):
                    cols = np.nonzero(modes == mm)[0]
                    out2[:, cols] = self._m2s[mm] @ w2[:, cols]
            if self.track_energy:
                self._node_torques(theta1, nodes0, brakes0)
                self._forces(v1)
                p1 = self._power(z1, u0)
                for key in self.energy:
                    self.energy[key] += 0.5 * h * (p0[key] + p1[key])
        self.distance_m += cfg.dt_s * z1[md.i_v]
        self.step_index += 1
