"""The plant's configuration, model and adhesion state, shared by the steppers (:mod:`traction_plant.simulation`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from traction_contract.errors import ParameterError, SimulationError
from traction_plant.adhesion import AdhesionCurve
from traction_plant.components import (
    ActuatorParameters,
    AdhesionProfile,
    SensorParameters,
    TrainParameters,
)
from traction_plant.drivetrain import DriveTrain, DriveTrainParameters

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


def checked_brake_torques(torques_nm: Any, held: FloatArray, brakes: Any) -> FloatArray:
    """``torques_nm`` for a simulator whose brake torques are ``held``: ``(n_brakes,)`` (one drive: any array of
    ``n_brakes`` values) or ``(n_brakes, N)`` (a batch: one torque per brake, or one per brake and drive), N*m.

    Raises
    ------
    SimulationError
        The wrong number of torques (naming the drive's ``brakes`` and the shape given), or one not finite.
    """
    arr = np.asarray(torques_nm, dtype=float)
    n = held.shape[0]
    if held.ndim == 1:
        arr = arr.reshape(-1)
    if arr.shape[:1] != (n,):  # one drive: arr is flat by now, so this is its whole shape
        raise SimulationError(f"need {n} brake torques (brakes {brakes}), got shape {np.shape(torques_nm)}")
    out = arr if held.ndim == 1 else np.broadcast_to(arr.reshape(n, -1), held.shape)
    if not np.all(np.isfinite(out)):
        raise SimulationError(f"brake torques must be finite, got {torques_nm!r}")
    return out


def mu_scalar(curve: tuple[float, ...], dv: float) -> tuple[float, float]:
    """``(mu, dmu/d(dv))`` of one curve ``(mu_r, B, mu_f, lambda)`` at slip ``dv`` (Python floats).

    The scalar form of :meth:`traction_plant.adhesion.AdhesionCurve.mu` / ``gradient``:
    ``mu = sign(dv) ((mu_r - mu_f) - mu_r e^(-B |dv|) + mu_f e^(-|dv| / lambda))``, written in the order
    the batch stepper folds it (``_forces``), so that the scalar stepper's torque is this times the lever.
    """
    mr, b, mf, lam = curve
    a = dv if dv >= 0.0 else -dv
    e1, e2 = math.exp(-b * a), math.exp(-a / lam)
    mu = mr - mf - mr * e1 + mf * e2
    return (-mu if dv < 0.0 else mu), mr * b * e1 - mf / lam * e2


def deadband(theta: Any, width: float) -> Any:
    """Eq. 2.8: zero inside ``|theta| < width/2``, shifted identity outside."""
    half = 0.5 * width
    return np.where(theta > half, theta - half, np.where(theta < -half, theta + half, 0.0))


@dataclass(frozen=True)
class Sensed:
    """What a drive's sensors give for one sample, beside the ground truth (:func:`sample`)."""

    estimated_torque_nm: float
    measured_motor_speed_rad_s: float


def sample(
    model: PlantModel,
    cfg: PlantConfig,
    z: FloatArray,
    curves: tuple[tuple[float, ...], tuple[float, ...]],
    fluctuation: tuple[float, float],
    wheel_load_n: float,
    sensed: Sensed,
    step: int,
    distance_m: float,
    segment: int,
    train_force_n: float | None = None,
) -> PlantOutputs:
    """One drive's :class:`PlantOutputs` from its state ``z`` (the shaft torques with the backlash dead bands,
    Eq. 2.8-2.9; the wheels' slips, adhesion coefficients and gradients on ``curves`` with the ``fluctuation``
    of each wheel, Eq. 2.14-2.17; the train's acceleration, Eq. 2.16: from ``train_force_n``, the sum of a
    vehicle's axles' tractive forces, or else ``n_a`` axles like this one). The steppers' one form of it."""
    md = model
    n, m = md.n, md.m
    th = z[n : n + m].copy()
    for k in md.backlash:
        th[k] = deadband(th[k], cfg.drivetrain.shafts[k].backlash_rad)
    torques = md.dt.c * th + md.dt.d * (md.gt_contiguous @ z[:n])
    v = float(z[md.i_v])
    dvd = md.rw * float(z[md.id]) - v
    dvi = md.rw * float(z[md.ii]) - v
    (mu_d, g_d), (mu_i, g_i) = mu_scalar(curves[0], dvd), mu_scalar(curves[1], dvi)
    fl_d, fl_i = fluctuation
    tr = cfg.train
    if train_force_n is None:
        f_tot = wheel_load_n * (mu_d * (1 + fl_d) + mu_i * (1 + fl_i))
        train_force_n = tr.n_axles * f_tot
    acc = (train_force_n - tr.resistance(v)) / tr.train_mass_kg
    segs = cfg.adhesion.segments
    return PlantOutputs(
        step=step,
        time_s=step * cfg.dt_s,
        inertia_speeds_rad_s=z[:n].copy(),
        shaft_torques_nm=torques,
        electromagnetic_torque_nm=float(z[md.i_te]),
        estimated_torque_nm=sensed.estimated_torque_nm,
        measured_motor_speed_rad_s=sensed.measured_motor_speed_rad_s,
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
        distance_m=distance_m,
        adhesion_condition=segs[segment if len(segs) > 1 else 0].condition.value,
    )


class PlantModel:
    """The plant's augmented linear model, its exact discretisation and the Heun operators (module docstring).

    One model, two steppers: :class:`~traction_plant.simulation.BatchSimulator` (``N`` scenarios as arrays)
    and :class:`~traction_plant.simulation.Simulator` (one, scalar fast path) both advance with the
    operators built here (:attr:`m1s`, :attr:`m2s`, one pair per backlash contact mode) and read the slips
    and backlash twists through :attr:`sel_ext`.
    """

    def __init__(self, cfg: PlantConfig) -> None:
        self.cfg = cfg
        p = cfg.drivetrain
        dt = DriveTrain(p)
        self.dt = dt
        #: ``G^T`` in C order, as the steppers multiply it (one product form: the same bits in every stepper)
        self.gt_contiguous = np.ascontiguousarray(dt.G.T)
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
        self._operators(cfg)

    def _operators(self, cfg: PlantConfig) -> None:
        """The stacked Heun operators (BatchSimulator's docstring) and the backlash offsets' data."""
        nz, p = self.nz, cfg.drivetrain
        nbl = len(self.backlash)
        sel = np.zeros((2 + nbl, nz))  # slips, then the twists of the backlash shafts
        sel[0, self.id] += self.rw
        sel[1, self.ii] += self.rw
        sel[:2, self.i_v] -= 1.0
        for j, kk in enumerate(self.backlash):
            sel[2 + j, self.n + kk] = 1.0
        #: state -> ``[slip_d, slip_i, backlash twists...]``, and its first two rows
        self.sel_ext, self.sel = sel, sel[:2]
        self.ns = ns = 2 + nbl
        zero = np.zeros((nz, ns))
        self.m1s: list[FloatArray] = []
        self.m2s: list[FloatArray] = []
        for phi, g_ref, g0, g1 in self.modes:
            m1 = np.column_stack([phi, zero, g0, g_ref])
            m2 = np.column_stack([np.eye(nz), zero, g1, -g1])
            self.m1s.append(np.ascontiguousarray(np.vstack([m1, sel @ m1])))
            self.m2s.append(np.ascontiguousarray(np.vstack([m2, sel @ m2])))
        #: ``dv_t/dt`` per N*m of adhesion torque: ``n_axles / (r_w m_t)`` (Eq. 2.16)
        self.acc_gain = cfg.train.n_axles / (self.rw * cfg.train.train_mass_kg)
        k = self.n_nl
        self.backlash_half = np.array([[0.5 * p.shafts[kk].backlash_rad] for kk in self.backlash]).reshape(nbl, 1)
        self.backlash_c = np.array([[self.dt.c[kk]] for kk in self.backlash]).reshape(nbl, 1)
        g_bl = np.zeros((k - 3, nbl))
        for j, kk in enumerate(self.backlash):
            g_bl[self.col[p.shafts[kk].a - 1] - 2, j] += p.shafts[kk].ratio
            g_bl[self.col[p.shafts[kk].b - 1] - 2, j] -= 1.0
        #: backlash offsets -> node torques
        self.g_bl = g_bl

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


class AdhesionState:
    """What the wheels of ``N`` scenarios stand on: the profile's active segment, its curves, the fluctuation.

    The curves are kept per wheel as ``(mu_r, B, mu_f, lambda)`` rows of ``(N,)`` arrays (:attr:`curves`),
    and folded with the lever ``r_w N (1 + n_w)`` into the amplitudes the batch stepper's in-place
    adhesion law uses (:attr:`exp_coef`, :attr:`exp_amp`, :attr:`c0`). The fluctuation ``n_w`` is a
    first-order Gauss-Markov process per wheel (:class:`~traction_plant.components.AdhesionProfile`), drawn
    from the generator seeded with ``cfg.seed``.
    """

    def __init__(self, model: PlantModel, n_scenarios: int) -> None:
        cfg = model.cfg
        self.cfg = cfg
        self.n = n = n_scenarios
        self.rw = model.rw
        #: the wheel load ``N`` in the lever, N: one for all scenarios, or one per scenario (a vehicle's axles)
        self.wheel_load_n: float | FloatArray = model.wheel_load_n
        self.curves = np.zeros((2, 4, n))  # wheel, (mu_r, B, mu_f, lambda), scenario
        self.fluct = np.zeros((2, n))
        self.lever = np.full((2, n), model.rw * model.wheel_load_n)  # z = lever * mu
        self.exp_coef = np.zeros((4, n))
        self.exp_amp = np.zeros((4, n))
        self.c0 = np.zeros((2, n))
        self.segment = 0
        seg = cfg.adhesion.segments[0]
        self.set_curves(seg.direct, seg.indirect)
        self.rng = np.random.default_rng(cfg.seed)

    def set_curves(
        self,
        direct: AdhesionCurve | list[AdhesionCurve],
        indirect: AdhesionCurve | list[AdhesionCurve],
    ) -> None:
        """Set the adhesion curve of each wheel (one for all, or one per scenario)."""
        for w, curves in enumerate((direct, indirect)):
            lst = curves if isinstance(curves, list) else [curves] * self.n
            if len(lst) != self.n:
                raise ParameterError(f"need {self.n} curves, got {len(lst)}")
            self.curves[w] = np.array([[c.mu_rise, c.rise_s_per_m, c.mu_fall, c.fall_scale_m_s] for c in lst]).T
        self.exp_coef[:2] = -self.curves[:, 1]
        self.exp_coef[2:] = -1.0 / self.curves[:, 3]
        self._scale()

    def _scale(self) -> None:
        """Fold the lever ``r_w N (1 + fluctuation)`` into the curve amplitudes."""
        self.exp_amp[:2] = -self.curves[:, 0] * self.lever
        self.exp_amp[2:] = self.curves[:, 2] * self.lever
        self.c0[:] = (self.curves[:, 0] - self.curves[:, 2]) * self.lever

    def update(self, step_index: int, distance_m: float) -> bool:
        """The segment at this step (time or mean distance trigger) and one fluctuation step; True on a change."""
        cfg = self.cfg
        prof = cfg.adhesion
        changed = False
        if len(prof.segments) > 1:
            idx = prof.segment_index(step_index * cfg.dt_s, distance_m)
            if idx != self.segment:
                seg = prof.segments[idx]
                self.segment = idx
                self.set_curves(seg.direct, seg.indirect)
                changed = True
        if prof.fluctuation_std > 0:
            a = math.exp(-cfg.dt_s / prof.fluctuation_time_constant_s)
            noise = self.rng.standard_normal(self.fluct.shape)
            self.fluct = a * self.fluct + prof.fluctuation_std * math.sqrt(1 - a * a) * noise
            self.lever[:] = self.rw * self.wheel_load_n * (1.0 + self.fluct)
            self._scale()
        return changed

    def curve(self, wheel: int, scenario: int = 0) -> tuple[float, float, float, float]:
        """``(mu_r, B, mu_f, lambda)`` of one wheel (0 direct, 1 indirect) as floats, for :func:`mu_scalar`."""
        c = self.curves[wheel, :, scenario]
        return float(c[0]), float(c[1]), float(c[2]), float(c[3])
