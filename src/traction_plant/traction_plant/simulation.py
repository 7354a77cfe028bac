"""Fixed-step plant simulation: drive-train + actuator + adhesion + train + sensor.

Integrator (one control period ``dt`` = ``substeps`` x ``h``)
--------------------------------------------------------------
The plant is split into a linear part, discretised **exactly**, and a few
nonlinear inputs:

.. math:: \\dot z = A z + b_r T^*(t - t_d) + B_n u_n(z)

with the augmented state ``z = [omega (n), theta (m), phi_1, T_e, dT_e/dt, v_t]``
(drive-train Eq. 2.3-2.10, motor angle for the encoder, actuator Eq. 2.2 as a
second-order lag, train speed Eq. 2.16) and the nonlinear inputs
``u_n = [-z_d, -z_i, backlash corrections..., dv_t/dt]``: the adhesion torques
(Eq. 2.14, 2.15, 2.17), the dead-band correction ``c (db(theta) - theta)`` of
each backlash shaft (Eq. 2.8-2.9) and the train acceleration (Eq. 2.16).

Per substep the reference torque is constant (zero-order hold, the dead time
is a whole number of substeps) and the nonlinear inputs are interpolated
linearly (first-order hold). With ``Phi = e^{A h}``, ``Gamma_0 = int_0^h e^{A s}
ds B`` and ``Gamma_1 = int_0^h e^{A (h - s)} B s/h ds`` (one ``expm`` of a block
matrix) the step is a predictor-corrector (Heun) on the nonlinear part only::

    base = Phi z + gamma_r T*
    z_p  = base + Gamma_0 u_n(z)                  # predictor, u_n held
    z'   = z_p + Gamma_1 (u_n(z_p) - u_n(z))      # corrector, u_n ramped

The linear dynamics (up to the 1.1 kHz gear modes) are exact for any ``h``;
the error comes from the nonlinear inputs only and is second order in ``h``.

Batching: :class:`BatchSimulator` advances ``N`` independent scenarios of the
same drive-train as ``(N, n_z)`` arrays (campaigns); :class:`Simulator` is the
single-scenario form with a scalar fast path, checked against the batch one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from traction_plant.adhesion import AdhesionCurve
from traction_plant.components import (
    ActuatorParameters,
    AdhesionProfile,
    SensorParameters,
    TrainParameters,
)
from traction_plant.drivetrain import DriveTrain, DriveTrainParameters
from traction_plant.errors import ParameterError, SimulationError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PlantConfig:
    """Everything one plant run needs.

    Parameters
    ----------
    drivetrain
        Drive-train at its wear/ageing state.
    actuator, sensor, train, adhesion
        Component parameters.
    dt_s
        Control period, s (1 ms in the seed's controllers).
    substeps
        Integrator substeps per control period (``h = dt / substeps``).
    seed
        Seed of the sensor noise and adhesion fluctuation.
    initial_speed_m_s
        Train speed at t = 0 with the wheels rolling without slip, m/s.
    """

    drivetrain: DriveTrainParameters
    actuator: ActuatorParameters = field(default_factory=ActuatorParameters)
    sensor: SensorParameters = field(default_factory=SensorParameters)
    train: TrainParameters = field(default_factory=TrainParameters)
    adhesion: AdhesionProfile = field(default_factory=AdhesionProfile)
    dt_s: float = 1e-3
    substeps: int = 8
    seed: int = 0
    initial_speed_m_s: float = 5.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.dt_s) and 1e-5 <= self.dt_s <= 0.1):
            raise ParameterError(f"PlantConfig.dt_s must be in [1e-5, 0.1] s, got {self.dt_s!r}")
        if not isinstance(self.substeps, int) or not 1 <= self.substeps <= 1000:
            raise ParameterError(f"PlantConfig.substeps must be an int in [1, 1000], got {self.substeps!r}")
        if not (math.isfinite(self.initial_speed_m_s) and 0 <= self.initial_speed_m_s <= 100):
            raise ParameterError(f"PlantConfig.initial_speed_m_s must be in [0, 100], got {self.initial_speed_m_s!r}")

    @property
    def h_s(self) -> float:
        """Integrator substep, s."""
        return self.dt_s / self.substeps


@dataclass
class PlantOutputs:
    """One control-step sample (the content of ``plant/state`` and ``drive/feedback``)."""

    step: int
    time_s: float
    inertia_speeds_rad_s: FloatArray
    shaft_torques_nm: FloatArray
    electromagnetic_torque_nm: float
    estimated_torque_nm: float
    measured_motor_speed_rad_s: float
    hollow_shaft_torque_nm: float
    wheelset_shaft_torque_nm: float
    direct_wheel_slip_m_s: float
    indirect_wheel_slip_m_s: float
    direct_adhesion_coefficient: float
    indirect_adhesion_coefficient: float
    direct_adhesion_gradient_s_m: float
    indirect_adhesion_gradient_s_m: float
    train_speed_m_s: float
    train_acceleration_m_s2: float
    distance_m: float
    adhesion_condition: int


def _mu_scalar(curve: tuple[float, ...], dv: float) -> tuple[float, float]:
    """``(mu, dmu/d(dv))`` of one curve ``(mu_r, B, mu_f, lambda)`` at slip ``dv`` (floats)."""
    mr, b, mf, lam = curve
    a = abs(dv)
    e1, e2 = math.exp(-b * a), math.exp(-a / lam)
    return math.copysign(mr * (1.0 - e1) - mf * (1.0 - e2), dv), mr * b * e1 - mf / lam * e2


def _deadband(theta: Any, width: float) -> Any:
    """Eq. 2.8: zero inside ``|theta| < width/2``, shifted identity outside."""
    half = 0.5 * width
    return np.where(theta > half, theta - half, np.where(theta < -half, theta + half, 0.0))


class _Model:
    """Augmented linear model and its exact discretisation (shared by both simulators)."""

    def __init__(self, cfg: PlantConfig) -> None:
        self.cfg = cfg
        p = cfg.drivetrain
        dt = DriveTrain(p)
        self.dt = dt
        n, m = dt.n, dt.m
        self.n, self.m = n, m
        self.i_phi, self.i_te, self.i_dte, self.i_v = n + m, n + m + 1, n + m + 2, n + m + 3
        nz = n + m + 4
        self.nz = nz
        a_mech, b_nodes = dt.state_space()
        a = np.zeros((nz, nz))
        a[: n + m, : n + m] = a_mech
        im = p.motor - 1
        a[: n + m, self.i_te] = b_nodes[:, im]  # T_e drives the motor rotor (Eq. 2.3)
        a[self.i_phi, im] = 1.0
        tau = cfg.actuator.time_constant_s
        d = cfg.actuator.damping
        a[self.i_te, self.i_dte] = 1.0
        a[self.i_dte, self.i_te] = -1.0 / tau**2
        a[self.i_dte, self.i_dte] = -2.0 * d / tau
        b_ref = np.zeros(nz)
        b_ref[self.i_dte] = 1.0 / tau**2
        # nonlinear inputs u_n: [z_d, z_i] (adhesion torques, acting as -z on the wheels),
        # then node torques of backlash corrections and brakes, then the train acceleration
        self.backlash = [k for k, s in enumerate(p.shafts) if s.backlash_rad > 0]
        nodes: set[int] = {b - 1 for b in p.brakes}
        for k in self.backlash:
            nodes |= {p.shafts[k].a - 1, p.shafts[k].b - 1}
        self.nl_nodes = sorted(nodes)
        self.col = {node: c for c, node in enumerate(self.nl_nodes, start=2)}
        n_nl = len(self.nl_nodes) + 3
        self.n_nl = n_nl
        b_nl = np.zeros((nz, n_nl))
        b_nl[: n + m, 0] = -b_nodes[:, p.direct_wheel - 1]
        b_nl[: n + m, 1] = -b_nodes[:, p.indirect_wheel - 1]
        for node, c in self.col.items():
            b_nl[: n + m, c] = b_nodes[:, node]
        b_nl[self.i_v, n_nl - 1] = 1.0
        self.brake_cols = [self.col[b - 1] for b in p.brakes]
        self.a, self.b_ref, self.b_nl = a, b_ref, b_nl
        self.phi, self.gamma_ref, self.gamma0, self.gamma1 = self._discretise(cfg.h_s, a)
        # Backlash (Eq. 2.8-2.9) as switched linear models: mode bit j set = backlash
        # shaft j inside its dead band (no elastic torque). In contact the shaft torque
        # is c (theta -+ Delta phi_b / 2): the full spring stays in the linear part and
        # the offset -+ c Delta phi_b / 2 enters as a node torque held over the substep.
        self.modes = [(self.phi, self.gamma_ref, self.gamma0, self.gamma1)]
        for mode in range(1, 2 ** len(self.backlash)):
            a_m = a.copy()
            for j, k in enumerate(self.backlash):
                if mode >> j & 1:
                    a_m[:n, n + k] = 0.0  # remove -M^-1 g_k c_k from the speed equations
            self.modes.append(self._discretise(cfg.h_s, a_m))
        self.rw = p.wheel_radius_m
        self.wheel_load_n = cfg.train.wheel_load_n
        self.id, self.ii = p.direct_wheel - 1, p.indirect_wheel - 1
        self.k_hollow = p.shaft_index(p.hollow_shaft)
        self.k_wheelset = p.shaft_index(p.wheelset_shaft)
        self.torque_matrix = dt.shaft_torque_matrix()  # (m, n+m), linear part

    def _discretise(self, h: float, a: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        nz = self.nz
        b = np.column_stack([self.b_ref, self.b_nl])
        p = b.shape[1]
        big = np.zeros((nz + 2 * p, nz + 2 * p))
        big[:nz, :nz] = a * h
        big[:nz, nz : nz + p] = b * h
        big[nz : nz + p, nz + p :] = np.eye(p)
        e = scipy.linalg.expm(big)
        phi = e[:nz, :nz]
        g0 = e[:nz, nz : nz + p]
        g1 = e[:nz, nz + p :]
        return phi, g0[:, 0].copy(), g0[:, 1:].copy(), g1[:, 1:].copy()

    def initial_state(self, speed_m_s: float) -> FloatArray:
        z = np.zeros(self.nz)
        rigid = self.dt.rigid_mode
        wheel_speed = speed_m_s / self.rw
        z[: self.n] = rigid * (wheel_speed / rigid[self.ii])
        z[self.i_v] = speed_m_s
        return z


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
    contact mode (``_Model.modes``); scenarios in different modes are grouped. The train
    resistance ``F_res(v)`` is held over each control period (the train speed
    changes by about 1e-4 m/s in 1 ms). Work buffers are allocated once.
    """

    def __init__(self, cfg: PlantConfig, n_scenarios: int, track_energy: bool = False) -> None:
        if n_scenarios < 1:
            raise ParameterError(f"n_scenarios must be >= 1, got {n_scenarios}")
        self.cfg = cfg
        self.model = md = _Model(cfg)
        self.n_scenarios = n = n_scenarios
        nz, k = md.nz, md.n_nl
        self._k = k
        nbl = len(md.backlash)
        self._nbl = nbl
        sel = np.zeros((2 + nbl, nz))  # slips, then the twists of the backlash shafts
        sel[0, md.id] += md.rw
        sel[1, md.ii] += md.rw
        sel[:2, md.i_v] -= 1.0
        for j, kk in enumerate(md.backlash):
            sel[2 + j, md.n + kk] = 1.0
        self._sel = sel[:2]
        self._sel_ext = sel
        ns = 2 + nbl
        zero = np.zeros((nz, ns))
        self._m1s, self._m2s = [], []
        for phi, g_ref, g0, g1 in md.modes:
            m1 = np.column_stack([phi, zero, g0, g_ref])
            m2 = np.column_stack([np.eye(nz), zero, g1, -g1])
            self._m1s.append(np.ascontiguousarray(np.vstack([m1, sel @ m1])))
            self._m2s.append(np.ascontiguousarray(np.vstack([m2, sel @ m2])))
        self._m1, self._m2 = self._m1s[0], self._m2s[0]
        self._bits = (2 ** np.arange(len(md.backlash))).reshape(-1, 1)
        self._w1 = np.zeros((nz + ns + k + 1, n))  # [Z; dv; theta_bl; U0; r]
        self._w2 = np.zeros((nz + ns + 2 * k, n))  # [Zp; dvp; theta_bl_p; U1; U0]
        self._w1[:nz] = md.initial_state(cfg.initial_speed_m_s)[:, None]
        self._w1[nz : nz + ns] = sel @ self._w1[:nz]
        self._ns = ns
        # backlash offsets: node torques = -G_bl dT, dT = -+ c Delta phi_b / 2 in contact
        p = cfg.drivetrain
        half = np.array([[0.5 * p.shafts[kk].backlash_rad] for kk in md.backlash]).reshape(nbl, 1)
        self._bl_lo, self._bl_hi = -half, half
        self._bl_c = np.array([[md.dt.c[kk]] for kk in md.backlash]).reshape(nbl, 1)
        g_bl = np.zeros((k - 3, nbl))
        for j, kk in enumerate(md.backlash):
            g_bl[md.col[p.shafts[kk].a - 1] - 2, j] += p.shafts[kk].ratio
            g_bl[md.col[p.shafts[kk].b - 1] - 2, j] -= 1.0
        self._g_bl = g_bl
        self._bl_buf = np.zeros((nbl, n))
        self._bl_half = half
        self._bl_c_half = self._bl_c * half
        self._mode0 = np.zeros(n, dtype=int)
        self.step_index = 0
        self.distance_m = np.zeros(n)
        self._delay = round(cfg.actuator.dead_time_s / cfg.h_s)
        self._ref_hist = np.zeros((self._delay // cfg.substeps + 2, n))
        self.curves = np.zeros((2, 4, n))  # wheel, (mu_r, B, mu_f, lambda), scenario
        self.fluct = np.zeros((2, n))
        self._lever = np.full((2, n), md.rw * md.wheel_load_n)  # z = lever * mu
        self._exp_coef = np.zeros((4, n))
        self._exp_amp = np.zeros((4, n))
        self._c0 = np.zeros((2, n))
        self._big = np.zeros((4, n))
        self._res_over_m = np.zeros(n)
        self.brake_torques_nm = np.zeros((len(cfg.drivetrain.brakes), n))
        self._seg_idx = 0
        seg = cfg.adhesion.segments[0]
        self.set_curves(seg.direct, seg.indirect)
        self.rng = np.random.default_rng(cfg.seed)
        self._acc_gain = cfg.train.n_axles / (md.rw * cfg.train.train_mass_kg)
        self._views1 = self._views(self._w1[nz : nz + ns], self._w1[nz + ns : nz + ns + k])
        self._views2 = self._views(self._w2[nz : nz + ns], self._w2[nz + ns : nz + ns + k])
        self.track_energy = track_energy
        self.energy = {key: np.zeros(n) for key in ("motor", "dissipated", "rail", "train")}

    @property
    def z(self) -> FloatArray:
        """States as an ``(N, n_z)`` view (row ``i`` is scenario ``i``)."""
        return self._w1[: self.model.nz].T

    def set_curves(
        self,
        direct: AdhesionCurve | list[AdhesionCurve],
        indirect: AdhesionCurve | list[AdhesionCurve],
    ) -> None:
        """Set the adhesion curve of each wheel (one for all, or one per scenario)."""
        for w, curves in enumerate((direct, indirect)):
            lst = curves if isinstance(curves, list) else [curves] * self.n_scenarios
            if len(lst) != self.n_scenarios:
                raise ParameterError(f"need {self.n_scenarios} curves, got {len(lst)}")
            self.curves[w] = np.array([[c.mu_rise, c.rise_s_per_m, c.mu_fall, c.fall_scale_m_s] for c in lst]).T
        self._exp_coef[:2] = -self.curves[:, 1]
        self._exp_coef[2:] = -1.0 / self.curves[:, 3]
        self._scale_curves()

    def _scale_curves(self) -> None:
        """Fold the lever ``r_w N (1 + fluctuation)`` into the curve amplitudes."""
        self._exp_amp[:2] = -self.curves[:, 0] * self._lever
        self._exp_amp[2:] = self.curves[:, 2] * self._lever
        self._c0[:] = (self.curves[:, 0] - self.curves[:, 2]) * self._lever

    def set_brake_torques(self, torques_nm: FloatArray) -> None:
        """Brake torques on the drive's brake inertias, ``(n_brakes,)`` or ``(n_brakes, N)``, N*m.

        A positive torque opposes forward rotation; held until changed.
        """
        arr = np.asarray(torques_nm, dtype=float)
        if arr.shape[:1] != (self.brake_torques_nm.shape[0],):
            raise SimulationError(
                f"need {self.brake_torques_nm.shape[0]} brake torques (brakes "
                f"{self.cfg.drivetrain.brakes}), got shape {arr.shape}"
            )
        t = np.broadcast_to(arr.reshape(arr.shape[0], -1), self.brake_torques_nm.shape)
        if not np.all(np.isfinite(t)):
            raise SimulationError(f"brake torques must be finite, got {torques_nm!r}")
        self.brake_torques_nm[:] = t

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
            th[k] = _deadband(th[k], self.cfg.drivetrain.shafts[k].backlash_rad)
        return 0.5 * (md.dt.j_kgm2 @ om**2) + 0.5 * (md.dt.c @ th**2)

    def _update_adhesion(self) -> None:
        cfg = self.cfg
        prof = cfg.adhesion
        if len(prof.segments) > 1:
            t = self.step_index * cfg.dt_s
            # the scenarios share the profile: distance triggers use the mean distance
            idx = prof.segment_index(t, float(self.distance_m.mean()))
            if idx != self._seg_idx:
                seg = prof.segments[idx]
                self._seg_idx = idx
                self.set_curves(seg.direct, seg.indirect)
        if prof.fluctuation_std > 0:
            a = math.exp(-cfg.dt_s / prof.fluctuation_time_constant_s)
            noise = self.rng.standard_normal(self.fluct.shape)
            self.fluct = a * self.fluct + prof.fluctuation_std * math.sqrt(1 - a * a) * noise
            self._lever[:] = self.model.rw * self.model.wheel_load_n * (1.0 + self.fluct)
            self._scale_curves()

    def advance(self, torque_reference_nm: FloatArray) -> None:
        """Integrate one control period with the given reference torques ``(N,)``."""
        cfg = self.cfg
        ref = np.asarray(torque_reference_nm, dtype=float)
        if ref.shape != (self.n_scenarios,) or not np.all(np.isfinite(ref)):
            raise SimulationError(f"torque reference must be {self.n_scenarios} finite values, got {ref!r}")
        lim = cfg.actuator.torque_limit_nm
        self._update_adhesion()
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


class Simulator:
    """One plant (the plant node's core), with encoder, torque estimate and outputs.

    Examples
    --------
    >>> from traction_plant.params_io import load_drivetrain
    >>> sim = Simulator(PlantConfig(load_drivetrain("branched")))
    >>> out = sim.outputs()
    >>> sim.advance(2000.0)
    """

    def __init__(self, cfg: PlantConfig) -> None:
        self.cfg = cfg
        self.batch = BatchSimulator(cfg, 1)
        self.model = self.batch.model
        self._noise = np.random.default_rng(cfg.seed + 1_000_003)
        q = cfg.sensor.angle_quantum_rad
        self._q = q
        phi0 = self.batch.z[0, self.model.i_phi]
        self._last_count: float = float(math.floor(phi0 / q)) if q > 0 else float(phi0)
        self._measured = float(self.batch.z[0, cfg.drivetrain.motor - 1])
        md = self.model
        nz, k = md.nz, md.n_nl
        self._m1s, self._m2s = self.batch._m1s, self.batch._m2s
        ns = self.batch._ns
        self._w1 = np.zeros(nz + ns + k + 1)  # [z; dv; theta_bl; u0; r]
        self._w2 = np.zeros(nz + ns + 2 * k)  # [zp; dvp; theta_bl_p; u1; u0]
        self._w1[:nz] = self.batch.z[0]
        self._z, self._u0 = self._w1[:nz], self._w1[nz + ns : nz + ns + k]
        self._u1, self._u0c = self._w2[nz + ns : nz + ns + k], self._w2[nz + ns + k :]
        self._dv1, self._dv2 = self._w1[nz : nz + 2], self._w2[nz : nz + 2]
        self._out1, self._out2 = self._w2[: nz + ns], self._w1[: nz + ns]
        self._sel = self.batch._sel
        self._delay = round(cfg.actuator.dead_time_s / cfg.h_s)
        self._hist = [0.0] * (self._delay // cfg.substeps + 2)
        self._brake_cols = md.brake_cols
        self._brakes_now: list[tuple[int, float]] = []
        self._backlash = [
            (k, md.col[sh.a - 1], md.col[sh.b - 1], sh.ratio, sh.backlash_rad, float(md.dt.c[k]))
            for k in md.backlash
            for sh in (cfg.drivetrain.shafts[k],)
        ]
        self._c_vec, self._d_vec, self._gt = md.dt.c, md.dt.d, np.ascontiguousarray(md.dt.G.T)
        self._rw, self._i_v, self._i_d, self._i_i = md.rw, md.i_v, md.id, md.ii
        self._acc_gain = self.batch._acc_gain
        self._res_over_m = 0.0
        self._lever_d = self._lever_i = md.rw * md.wheel_load_n
        self._refresh_curves()

    def _refresh_curves(self) -> None:
        b = self.batch
        self._curve = [tuple(float(x) for x in b.curves[w, :, 0]) for w in (0, 1)]
        self._seg_seen = b._seg_idx

    @property
    def step_index(self) -> int:
        """Control steps integrated so far (the ``k`` of the next output)."""
        return self.batch.step_index

    @property
    def state(self) -> FloatArray:
        """Augmented state ``z`` (view)."""
        return self.batch.z[0]

    def _node_torques_scalar(self, z: FloatArray, out: FloatArray) -> int:
        """Scalar twin of :meth:`BatchSimulator._node_torques`; returns the backlash mode."""
        mode = 0
        if self._backlash or self._brakes_now:
            out[2:-1] = 0.0
            n = self.model.n
            for j, (k, ca, cb, ratio, width, c) in enumerate(self._backlash):
                th = z.item(n + k)
                half = 0.5 * width
                if -half <= th <= half:
                    mode |= 1 << j
                    continue
                d_t = -c * half if th > 0 else c * half
                out[ca] -= ratio * d_t
                out[cb] += d_t
            for col, torque in zip(self._brake_cols, self.batch.brake_torques_nm[:, 0], strict=True):
                out[col] -= torque
        return mode

    def _nonlinear_scalar(self, dv: FloatArray, z: FloatArray, out: FloatArray) -> None:
        """Scalar twin of :meth:`BatchSimulator._forces` (same equations, Python floats)."""
        mr, b, mf, lam = self._curve[0]
        x = dv.item(0)
        a = x if x >= 0.0 else -x
        zd = (mr - mf - mr * math.exp(-b * a) + mf * math.exp(-a / lam)) * self._lever_d
        if x < 0.0:
            zd = -zd
        mr, b, mf, lam = self._curve[1]
        x = dv.item(1)
        a = x if x >= 0.0 else -x
        zi = (mr - mf - mr * math.exp(-b * a) + mf * math.exp(-a / lam)) * self._lever_i
        if x < 0.0:
            zi = -zi
        out[0] = zd
        out[1] = zi
        out[-1] = (zd + zi) * self._acc_gain - self._res_over_m

    def advance(self, torque_reference_nm: float) -> None:
        """Integrate one control period with reference torque ``T*`` (N*m at the motor).

        Same scheme as :meth:`BatchSimulator.advance`, on 1-D arrays with
        preallocated buffers (no per-step allocation in the substep loop).
        """
        if not math.isfinite(torque_reference_nm):
            raise SimulationError(f"torque reference must be finite, got {torque_reference_nm!r}")
        cfg = self.cfg
        b = self.batch
        lim = cfg.actuator.torque_limit_nm
        ref = min(max(float(torque_reference_nm), -lim), lim)
        b._update_adhesion()
        if b._seg_idx != self._seg_seen:
            self._refresh_curves()
        self._lever_d = float(b._lever[0, 0])
        self._lever_i = float(b._lever[1, 0])
        self._brakes_now = [
            (col, float(t)) for col, t in zip(self._brake_cols, b.brake_torques_nm[:, 0], strict=True) if t != 0.0
        ]
        hist = self._hist
        hist.pop()
        hist.insert(0, ref)
        z, u0, u1, u0c, dv1, dv2 = self._z, self._u0, self._u1, self._u0c, self._dv1, self._dv2
        w1, w2, out1, out2 = self._w1, self._w2, self._out1, self._out2
        m1s, m2s = self._m1s, self._m2s
        zp = self._w2[: self.model.nz]
        np.dot(self._sel, z, out=dv1)
        tr = cfg.train
        v = z.item(self.model.i_v)
        self._res_over_m = tr.resistance(v) / tr.train_mass_kg
        nsub = cfg.substeps
        i_r = w1.size - 1
        for j in range(nsub):
            lag = self._delay - j
            w1[i_r] = hist[0] if lag <= 0 else hist[(lag + nsub - 1) // nsub]
            mode = self._node_torques_scalar(z, u0)
            self._nonlinear_scalar(dv1, z, u0)
            u0c[:] = u0
            np.dot(m1s[mode], w1, out=out1)
            u1[2:-1] = u0[2:-1]  # offsets and brakes are held over the substep
            self._nonlinear_scalar(dv2, zp, u1)
            np.dot(m2s[mode], w2, out=out2)
        b.z[0] = z
        b.distance_m[0] += cfg.dt_s * float(z[self.model.i_v])
        b.step_index += 1
        # encoder: difference of quantised angles over one period
        angle = float(z[self.model.i_phi])
        count: float
        if self._q > 0:
            count = float(math.floor(angle / self._q))
            speed = (count - self._last_count) * self._q / self.cfg.dt_s
        else:
            count = angle
            speed = (angle - self._last_count) / self.cfg.dt_s
        self._last_count = count
        std = self.cfg.sensor.speed_noise_std_rad_s
        self._measured = speed + (std * float(self._noise.standard_normal()) if std > 0 else 0.0)

    def outputs(self) -> PlantOutputs:
        """The sample at the current step (ground truth and measured signals)."""
        md = self.model
        cfg = self.cfg
        z = self._z
        n, m = md.n, md.m
        th = z[n : n + m].copy()
        for k in md.backlash:
            th[k] = _deadband(th[k], cfg.drivetrain.shafts[k].backlash_rad)
        torques = self._c_vec * th + self._d_vec * (self._gt @ z[:n])
        v = float(z[md.i_v])
        dvd = md.rw * float(z[md.id]) - v
        dvi = md.rw * float(z[md.ii]) - v
        (mu_d, g_d), (mu_i, g_i) = _mu_scalar(self._curve[0], dvd), _mu_scalar(self._curve[1], dvi)
        fl = self.batch.fluct
        fl_d, fl_i = float(fl[0, 0]), float(fl[1, 0])
        f_tot = md.wheel_load_n * (mu_d * (1 + fl_d) + mu_i * (1 + fl_i))
        tr = cfg.train
        acc = (tr.n_axles * f_tot - tr.resistance(v)) / tr.train_mass_kg
        te = float(z[md.i_te])
        tstd = cfg.sensor.torque_noise_std_nm
        segs = cfg.adhesion.segments
        seg_idx = self.batch._seg_idx if len(segs) > 1 else 0
        return PlantOutputs(
            step=self.step_index,
            time_s=self.step_index * cfg.dt_s,
            inertia_speeds_rad_s=z[:n].copy(),
            shaft_torques_nm=torques,
            electromagnetic_torque_nm=te,
            estimated_torque_nm=te + (tstd * float(self._noise.standard_normal()) if tstd > 0 else 0.0),
            measured_motor_speed_rad_s=self._measured,
            hollow_shaft_torque_nm=float(torques[md.k_hollow]),
            wheelset_shaft_torque_nm=float(torques[md.k_wheelset]),
            direct_wheel_slip_m_s=dvd,
            indirect_wheel_slip_m_s=dvi,
            direct_adhesion_coefficient=mu_d * (1 + fl_d),
            indirect_adhesion_coefficient=mu_i * (1 + fl_i),
            direct_adhesion_gradient_s_m=g_d,
            indirect_adhesion_gradient_s_m=g_i,
            train_speed_m_s=v,
            train_acceleration_m_s2=acc,
            distance_m=float(self.batch.distance_m[0]),
            adhesion_condition=segs[seg_idx].condition.value,
        )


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
