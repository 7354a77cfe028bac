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
            raise ParameterError(
                f"PlantConfig.substeps must be an int in [1, 1000], got {self.substeps!r}"
            )
        if not (math.isfinite(self.initial_speed_m_s) and 0 <= self.initial_speed_m_s <= 100):
            raise ParameterError(
                f"PlantConfig.initial_speed_m_s must be in [0, 100], got {self.initial_speed_m_s!r}"
            )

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
        # nonlinear inputs: torques on the nodes that get them, then the train acceleration
        self.backlash = [k for k, s in enumerate(p.shafts) if s.backlash_rad > 0]
        nodes = {p.direct_wheel - 1, p.indirect_wheel - 1}
        for k in self.backlash:
            nodes |= {p.shafts[k].a - 1, p.shafts[k].b - 1}
        self.nl_nodes = sorted(nodes)
        self.col = {node: c for c, node in enumerate(self.nl_nodes)}
        n_nl = len(self.nl_nodes) + 1
        self.n_nl = n_nl
        b_nl = np.zeros((nz, n_nl))
        for node, c in self.col.items():
            b_nl[: n + m, c] = b_nodes[:, node]
        b_nl[self.i_v, n_nl - 1] = 1.0
        self.a, self.b_ref, self.b_nl = a, b_ref, b_nl
        self.phi, self.gamma_ref, self.gamma0, self.gamma1 = self._discretise(cfg.h_s)
        self.rw = p.wheel_radius_m
        self.wheel_load_n = cfg.train.wheel_load_n
        self.id, self.ii = p.direct_wheel - 1, p.indirect_wheel - 1
        self.k_hollow = p.shaft_index(p.hollow_shaft)
        self.k_wheelset = p.shaft_index(p.wheelset_shaft)
        self.torque_matrix = dt.shaft_torque_matrix()  # (m, n+m), linear part

    def _discretise(self, h: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        nz = self.nz
        b = np.column_stack([self.b_ref, self.b_nl])
        p = b.shape[1]
        big = np.zeros((nz + 2 * p, nz + 2 * p))
        big[:nz, :nz] = self.a * h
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
    ``(N,)`` per step, and the fluctuation noise. Wear state and drive-train are
    shared (they fix the discretisation).
    """

    def __init__(self, cfg: PlantConfig, n_scenarios: int, track_energy: bool = False) -> None:
        if n_scenarios < 1:
            raise ParameterError(f"n_scenarios must be >= 1, got {n_scenarios}")
        self.cfg = cfg
        self.model = _Model(cfg)
        md = self.model
        self.n_scenarios = n_scenarios
        self.z = np.tile(md.initial_state(cfg.initial_speed_m_s), (n_scenarios, 1))
        self.step_index = 0
        self.distance_m = np.zeros(n_scenarios)
        self._phi_t = np.ascontiguousarray(md.phi.T)
        self._g0_t = np.ascontiguousarray(md.gamma0.T)
        self._g1_t = np.ascontiguousarray(md.gamma1.T)
        self._delay = round(cfg.actuator.dead_time_s / cfg.h_s)
        self._ref_hist = np.zeros((self._delay // cfg.substeps + 2, n_scenarios))
        self.curves = np.zeros((2, 4, n_scenarios))  # wheel, (mu_r, B, mu_f, lambda), scenario
        seg = cfg.adhesion.segments[0]
        self.set_curves(seg.direct, seg.indirect)
        self.rng = np.random.default_rng(cfg.seed)
        self.fluct = np.zeros((2, n_scenarios))
        self.track_energy = track_energy
        self.energy = {k: np.zeros(n_scenarios) for k in ("motor", "dissipated", "rail", "train")}
        self._u = np.zeros((n_scenarios, md.n_nl))
        self._u1 = np.zeros((n_scenarios, md.n_nl))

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
            self.curves[w] = np.array(
                [[c.mu_rise, c.rise_s_per_m, c.mu_fall, c.fall_scale_m_s] for c in lst]
            ).T

    def _mu(self, w: int, dv: FloatArray) -> tuple[FloatArray, FloatArray]:
        mr, b, mf, lam = self.curves[w]
        a = np.abs(dv)
        e1 = np.exp(-b * a)
        e2 = np.exp(-a / lam)
        mu = np.sign(dv) * (mr * (1 - e1) - mf * (1 - e2))
        grad = mr * b * e1 - mf / lam * e2
        return mu, grad

    def _nonlinear(self, z: FloatArray, out: FloatArray) -> tuple[FloatArray, FloatArray]:
        md = self.model
        v = z[:, md.i_v]
        mu_d, _ = self._mu(0, md.rw * z[:, md.id] - v)
        mu_i, _ = self._mu(1, md.rw * z[:, md.ii] - v)
        f_d = mu_d * (1 + self.fluct[0]) * md.wheel_load_n
        f_i = mu_i * (1 + self.fluct[1]) * md.wheel_load_n
        out[:] = 0.0
        out[:, md.col[md.id]] -= f_d * md.rw
        out[:, md.col[md.ii]] -= f_i * md.rw
        p = self.cfg.drivetrain
        for k in md.backlash:
            s = p.shafts[k]
            th = z[:, md.n + k]
            corr = md.dt.c[k] * (_deadband(th, s.backlash_rad) - th)
            out[:, md.col[s.a - 1]] -= s.ratio * corr
            out[:, md.col[s.b - 1]] += corr
        tr = self.cfg.train
        sv = np.abs(v)
        res = np.where(
            sv > 1e-3,
            np.sign(v)
            * (
                tr.resistance_n + tr.resistance_n_per_m_s * sv + tr.resistance_n_per_m2_s2 * sv * sv
            ),
            0.0,
        )
        out[:, -1] = (tr.n_axles * (f_d + f_i) - res) / tr.train_mass_kg
        return f_d, f_i

    def _power(self, z: FloatArray, f_d: FloatArray, f_i: FloatArray) -> dict[str, FloatArray]:
        md = self.model
        om = z[:, : md.n]
        diss = np.einsum("bi,ij,bj->b", om, md.dt.damping_matrix, om)
        return {
            "motor": z[:, md.i_te] * om[:, self.cfg.drivetrain.motor - 1],
            "dissipated": diss,
            "rail": md.rw * (f_d * om[:, md.id] + f_i * om[:, md.ii]),
            "train": self.cfg.train.n_axles * (f_d + f_i) * z[:, md.i_v],
        }

    def stored_energy(self) -> FloatArray:
        """Kinetic + elastic energy of the drive-train, J (backlash dead band included)."""
        md = self.model
        om = self.z[:, : md.n]
        th = self.z[:, md.n : md.n + md.m].copy()
        for k in md.backlash:
            th[:, k] = _deadband(th[:, k], self.cfg.drivetrain.shafts[k].backlash_rad)
        return 0.5 * (om**2 @ md.dt.j_kgm2) + 0.5 * (th**2 @ md.dt.c)

    def _update_adhesion(self) -> None:
        cfg = self.cfg
        prof = cfg.adhesion
        if len(prof.segments) > 1:
            t = self.step_index * cfg.dt_s
            # one scenario set shares the profile: use the mean distance for distance triggers
            idx = prof.segment_index(t, float(self.distance_m.mean()))
            seg = prof.segments[idx]
            if getattr(self, "_seg_idx", 0) != idx:
                self.set_curves(seg.direct, seg.indirect)
                self._seg_idx = idx
        if prof.fluctuation_std > 0:
            a = math.exp(-cfg.dt_s / prof.fluctuation_time_constant_s)
            self.fluct = a * self.fluct + prof.fluctuation_std * math.sqrt(
                1 - a * a
            ) * self.rng.standard_normal(self.fluct.shape)

    def advance(self, torque_reference_nm: FloatArray) -> None:
        """Integrate one control period with the given reference torques ``(N,)``."""
        cfg = self.cfg
        ref = np.clip(
            np.asarray(torque_reference_nm, dtype=float),
            -cfg.actuator.torque_limit_nm,
            cfg.actuator.torque_limit_nm,
        )
        if ref.shape != (self.n_scenarios,) or not np.all(np.isfinite(ref)):
            raise SimulationError(
                f"torque reference must be {self.n_scenarios} finite values, got {ref!r}"
            )
        self._update_adhesion()
        hist = self._ref_hist
        hist[1:] = hist[:-1]
        hist[0] = ref
        md = self.model
        z = self.z
        u0, u1 = self._u, self._u1
        h = cfg.h_s
        for j in range(cfg.substeps):
            lag = self._delay - j  # substeps of dead time left in this period
            r = hist[0] if lag <= 0 else hist[(lag + cfg.substeps - 1) // cfg.substeps]
            fd0, fi0 = self._nonlinear(z, u0)
            if self.track_energy:
                p0 = self._power(z, fd0, fi0)
            base = z @ self._phi_t + np.outer(r, md.gamma_ref)
            zp = base + u0 @ self._g0_t
            self._nonlinear(zp, u1)
            z = zp + (u1 - u0) @ self._g1_t
            if self.track_energy:
                # trapezoid of each power over the substep (corrector state for the end point)
                self.z = z
                fd2, fi2 = self._nonlinear(z, u1)
                p1 = self._power(z, fd2, fi2)
                for k in self.energy:
                    self.energy[k] += 0.5 * h * (p0[k] + p1[k])
        self.z = z
        self.distance_m += cfg.dt_s * z[:, md.i_v]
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
        self._phi, self._g0, self._g1, self._gr = md.phi, md.gamma0, md.gamma1, md.gamma_ref
        self._z = self.batch.z[0].copy()
        self._zp, self._base = np.zeros(md.nz), np.zeros(md.nz)
        self._u0, self._u1, self._du = np.zeros(md.n_nl), np.zeros(md.n_nl), np.zeros(md.n_nl)
        self._delay = round(cfg.actuator.dead_time_s / cfg.h_s)
        self._hist = [0.0] * (self._delay // cfg.substeps + 2)
        self._col_d, self._col_i = md.col[md.id], md.col[md.ii]
        self._backlash = [
            (k, md.col[sh.a - 1], md.col[sh.b - 1], sh.ratio, sh.backlash_rad, float(md.dt.c[k]))
            for k in md.backlash
            for sh in (cfg.drivetrain.shafts[k],)
        ]
        self._refresh_curves()

    def _refresh_curves(self) -> None:
        b = self.batch
        self._curve = [tuple(float(x) for x in b.curves[w, :, 0]) for w in (0, 1)]
        self._curve_src = b.curves
        self._seg_seen = getattr(b, "_seg_idx", 0)

    @property
    def step_index(self) -> int:
        """Control steps integrated so far (the ``k`` of the next output)."""
        return self.batch.step_index

    @property
    def state(self) -> FloatArray:
        """Augmented state ``z`` (view)."""
        return self.batch.z[0]

    def _nonlinear_scalar(self, z: FloatArray, out: FloatArray) -> None:
        """Scalar twin of :meth:`BatchSimulator._nonlinear` (same equations, floats)."""
        md = self.model
        v = float(z[md.i_v])
        fl = self.batch.fluct
        w = md.wheel_load_n
        forces = [0.0, 0.0]
        for k, idx in ((0, md.id), (1, md.ii)):
            mr, b, mf, lam = self._curve[k]
            dv = md.rw * float(z[idx]) - v
            a = abs(dv)
            mu = mr * (1.0 - math.exp(-b * a)) - mf * (1.0 - math.exp(-a / lam))
            forces[k] = math.copysign(mu, dv) * (1.0 + float(fl[k, 0])) * w
        out.fill(0.0)
        out[self._col_d] -= forces[0] * md.rw
        out[self._col_i] -= forces[1] * md.rw
        for k, ca, cb, ratio, width, c in self._backlash:
            th = float(z[md.n + k])
            half = 0.5 * width
            dz = th - half if th > half else (th + half if th < -half else 0.0)
            corr = c * (dz - th)
            out[ca] -= ratio * corr
            out[cb] += corr
        tr = self.cfg.train
        out[-1] = (tr.n_axles * (forces[0] + forces[1]) - tr.resistance(v)) / tr.train_mass_kg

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
        if b.curves is not self._curve_src or getattr(b, "_seg_idx", 0) != self._seg_seen:
            self._refresh_curves()
        hist = self._hist
        hist.pop()
        hist.insert(0, ref)
        z, zp, base, u0, u1, du = self._z, self._zp, self._base, self._u0, self._u1, self._du
        phi, g0, g1, gr = self._phi, self._g0, self._g1, self._gr
        nsub = cfg.substeps
        for j in range(nsub):
            lag = self._delay - j
            r = hist[0] if lag <= 0 else hist[(lag + nsub - 1) // nsub]
            self._nonlinear_scalar(z, u0)
            np.dot(phi, z, out=base)
            base += r * gr
            np.dot(g0, u0, out=zp)
            zp += base
            self._nonlinear_scalar(zp, u1)
            np.subtract(u1, u0, out=du)
            np.dot(g1, du, out=z)
            z += zp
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
        z = self.batch.z[0]
        n, m = md.n, md.m
        th = z[n : n + m].copy()
        for k in md.backlash:
            th[k] = _deadband(th[k], cfg.drivetrain.shafts[k].backlash_rad)
        torques = md.dt.c * th + md.dt.d * (md.dt.G.T @ z[:n])
        v = float(z[md.i_v])
        dvd = md.rw * float(z[md.id]) - v
        dvi = md.rw * float(z[md.ii]) - v
        mu_d, g_d = self.batch._mu(0, np.array([dvd]))
        mu_i, g_i = self.batch._mu(1, np.array([dvi]))
        fl = self.batch.fluct[:, 0]
        f_tot = md.wheel_load_n * (float(mu_d[0]) * (1 + fl[0]) + float(mu_i[0]) * (1 + fl[1]))
        tr = cfg.train
        acc = (tr.n_axles * f_tot - tr.resistance(v)) / tr.train_mass_kg
        te = float(z[md.i_te])
        tstd = cfg.sensor.torque_noise_std_nm
        seg_idx = cfg.adhesion.segment_index(
            self.step_index * cfg.dt_s, float(self.batch.distance_m[0])
        )
        return PlantOutputs(
            step=self.step_index,
            time_s=self.step_index * cfg.dt_s,
            inertia_speeds_rad_s=z[:n].copy(),
            shaft_torques_nm=torques,
            electromagnetic_torque_nm=te,
            estimated_torque_nm=te
            + (tstd * float(self._noise.standard_normal()) if tstd > 0 else 0.0),
            measured_motor_speed_rad_s=self._measured,
            hollow_shaft_torque_nm=float(torques[md.k_hollow]),
            wheelset_shaft_torque_nm=float(torques[md.k_wheelset]),
            direct_wheel_slip_m_s=dvd,
            indirect_wheel_slip_m_s=dvi,
            direct_adhesion_coefficient=float(mu_d[0] * (1 + fl[0])),
            indirect_adhesion_coefficient=float(mu_i[0] * (1 + fl[1])),
            direct_adhesion_gradient_s_m=float(g_d[0]),
            indirect_adhesion_gradient_s_m=float(g_i[0]),
            train_speed_m_s=v,
            train_acceleration_m_s2=acc,
            distance_m=float(self.batch.distance_m[0]),
            adhesion_condition=cfg.adhesion.segments[seg_idx].condition.value,
        )
