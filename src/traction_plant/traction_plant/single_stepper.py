"""The single-plant stepper with its sensors: the plant node's core (:mod:`traction_plant.simulation`)."""

from __future__ import annotations

import math

import numpy as np

from traction_contract.errors import SimulationError
from traction_plant.components import SensorParameters
from traction_plant.plant_model import (
    AdhesionState,
    FloatArray,
    PlantConfig,
    PlantModel,
    PlantOutputs,
    Sensed,
    checked_brake_torques,
    mu_scalar,
    sample,
)


class Encoder:
    """The motor-speed encoder (:class:`~traction_plant.components.SensorParameters`).

    The speed of one control period is the difference of the quantised motor angles at its ends over the
    period (quantum ``angle_quantum_rad``; 0 = the exact angle), plus white noise of
    ``speed_noise_std_rad_s`` drawn from ``rng`` (the generator the torque estimate's noise shares).
    """

    def __init__(
        self, sensor: SensorParameters, dt_s: float, angle_rad: float, speed_rad_s: float, rng: np.random.Generator
    ) -> None:
        self.sensor = sensor
        self.dt_s = dt_s
        self.rng = rng
        q = sensor.angle_quantum_rad
        self._q = q
        self._last_count: float = float(math.floor(angle_rad / q)) if q > 0 else float(angle_rad)
        #: the last measured speed, rad/s (before the first period: the true initial speed)
        self.measured_rad_s = float(speed_rad_s)

    def measure(self, angle_rad: float) -> float:
        """The measured speed of the period that ends at ``angle_rad``, rad/s."""
        count: float
        if self._q > 0:
            count = float(math.floor(angle_rad / self._q))
            speed = (count - self._last_count) * self._q / self.dt_s
        else:
            count = angle_rad
            speed = (angle_rad - self._last_count) / self.dt_s
        self._last_count = count
        std = self.sensor.speed_noise_std_rad_s
        self.measured_rad_s = speed + (std * float(self.rng.standard_normal()) if std > 0 else 0.0)
        return self.measured_rad_s


class Simulator:
    """One plant (the plant node's core), with encoder, torque estimate and outputs.

    The same model and Heun operators as :class:`~traction_plant.simulation.BatchSimulator`
    (:class:`PlantModel`), advanced on 1-D buffers with Python floats for the nonlinear inputs (no per-step
    allocation in the substep loop); checked against the batch stepper.

    Examples
    --------
    >>> from traction_plant.params_io import load_drivetrain
    >>> sim = Simulator(PlantConfig(load_drivetrain("branched")))
    >>> out = sim.outputs()
    >>> sim.advance(2000.0)
    """

    def __init__(self, cfg: PlantConfig) -> None:
        self.cfg = cfg
        self.model = md = PlantModel(cfg)
        self.adhesion = AdhesionState(md, 1)
        nz, k, ns = md.nz, md.n_nl, md.ns
        self._w1 = np.zeros(nz + ns + k + 1)  # [z; dv; theta_bl; u0; r]
        self._w2 = np.zeros(nz + ns + 2 * k)  # [zp; dvp; theta_bl_p; u1; u0]
        self._w1[:nz] = md.initial_state(cfg.initial_speed_m_s)
        self._z, self._u0 = self._w1[:nz], self._w1[nz + ns : nz + ns + k]
        self._u1, self._u0c = self._w2[nz + ns : nz + ns + k], self._w2[nz + ns + k :]
        self._dv1, self._dv2 = self._w1[nz : nz + 2], self._w2[nz : nz + 2]
        self._out1, self._out2 = self._w2[: nz + ns], self._w1[: nz + ns]
        self._noise = np.random.default_rng(cfg.seed + 1_000_003)
        self.encoder = Encoder(
            cfg.sensor, cfg.dt_s, float(self._z[md.i_phi]), float(self._z[cfg.drivetrain.motor - 1]), self._noise
        )
        self.step_index = 0
        self.distance_m = 0.0
        self.brake_torques_nm = np.zeros(len(cfg.drivetrain.brakes))
        self._delay = round(cfg.actuator.dead_time_s / cfg.h_s)
        self._hist = [0.0] * (self._delay // cfg.substeps + 2)
        self._brakes_now: list[tuple[int, float]] = []
        self._backlash = [
            (k, md.col[sh.a - 1], md.col[sh.b - 1], sh.ratio, sh.backlash_rad, float(md.dt.c[k]))
            for k in md.backlash
            for sh in (cfg.drivetrain.shafts[k],)
        ]
        self._c_vec, self._d_vec, self._gt = md.dt.c, md.dt.d, np.ascontiguousarray(md.dt.G.T)
        self._res_over_m = 0.0
        self._lever_d = self._lever_i = md.rw * md.wheel_load_n
        self._refresh_curves()

    def _refresh_curves(self) -> None:
        self._curve = [self.adhesion.curve(0), self.adhesion.curve(1)]

    @property
    def state(self) -> FloatArray:
        """Augmented state ``z`` (view)."""
        return self._z

    def set_brake_torques(self, torques_nm: FloatArray) -> None:
        """Brake torques on the drive's brake inertias, ``(n_brakes,)``, N*m (positive opposes forward rotation).

        Raises
        ------
        SimulationError
            The wrong number of torques, or one not finite.
        """
        self.brake_torques_nm[:] = checked_brake_torques(torques_nm, self.brake_torques_nm, self.cfg.drivetrain.brakes)

    def _node_torques(self, z: FloatArray, out: FloatArray) -> int:
        """Backlash offsets and brake torques (Eq. 2.8-2.9) into ``out``; returns the backlash contact mode."""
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
            for col, torque in zip(self.model.brake_cols, self.brake_torques_nm, strict=True):
                out[col] -= torque
        return mode

    def _nonlinear(self, dv: FloatArray, out: FloatArray) -> None:
        """Adhesion torques ``lever * mu(dv)`` (:func:`mu_scalar`) and the train acceleration (Eq. 2.14-2.17)."""
        zd = mu_scalar(self._curve[0], dv.item(0))[0] * self._lever_d
        zi = mu_scalar(self._curve[1], dv.item(1))[0] * self._lever_i
        out[0] = zd
        out[1] = zi
        out[-1] = (zd + zi) * self.model.acc_gain - self._res_over_m

    def advance(self, torque_reference_nm: float) -> None:
        """Integrate one control period with reference torque ``T*`` (N*m at the motor).

        Same scheme as :meth:`BatchSimulator.advance`, on 1-D arrays with
        preallocated buffers (no per-step allocation in the substep loop).
        """
        if not math.isfinite(torque_reference_nm):
            raise SimulationError(f"torque reference must be finite, got {torque_reference_nm!r}")
        cfg = self.cfg
        md = self.model
        lim = cfg.actuator.torque_limit_nm
        ref = min(max(float(torque_reference_nm), -lim), lim)
        ad = self.adhesion
        if ad.update(self.step_index, self.distance_m):
            self._refresh_curves()
        self._lever_d = float(ad.lever[0, 0])
        self._lever_i = float(ad.lever[1, 0])
        self._brakes_now = [
            (col, float(t)) for col, t in zip(md.brake_cols, self.brake_torques_nm, strict=True) if t != 0.0
        ]
        hist = self._hist
        hist.pop()
        hist.insert(0, ref)
        z, u0, u1, u0c, dv1, dv2 = self._z, self._u0, self._u1, self._u0c, self._dv1, self._dv2
        w1, w2, out1, out2 = self._w1, self._w2, self._out1, self._out2
        m1s, m2s = md.m1s, md.m2s
        np.dot(md.sel, z, out=dv1)
        tr = cfg.train
        v = z.item(md.i_v)
        self._res_over_m = tr.resistance(v) / tr.train_mass_kg
        nsub = cfg.substeps
        i_r = w1.size - 1
        for j in range(nsub):
            lag = self._delay - j
            w1[i_r] = hist[0] if lag <= 0 else hist[(lag + nsub - 1) // nsub]
            mode = self._node_torques(z, u0)
            self._nonlinear(dv1, u0)
            u0c[:] = u0
            np.dot(m1s[mode], w1, out=out1)
            u1[2:-1] = u0[2:-1]  # offsets and brakes are held over the substep
            self._nonlinear(dv2, u1)
            np.dot(m2s[mode], w2, out=out2)
        self.distance_m += cfg.dt_s * float(z[md.i_v])
        self.step_index += 1
        self.encoder.measure(float(z[md.i_phi]))

    def outputs(self) -> PlantOutputs:
        """The sample at the current step (ground truth and measured signals; :func:`plant_model.sample`)."""
        md, cfg = self.model, self.cfg
        te, tstd = float(self._z[md.i_te]), cfg.sensor.torque_noise_std_nm
        sensed = Sensed(
            te + (tstd * float(self._noise.standard_normal()) if tstd > 0 else 0.0), self.encoder.measured_rad_s
        )
        fl = self.adhesion.fluct
        return sample(
            md,
            cfg,
            self._z,
            (self._curve[0], self._curve[1]),
            (float(fl[0, 0]), float(fl[1, 0])),
            md.wheel_load_n,
            sensed,
            self.step_index,
            self.distance_m,
            self.adhesion.segment,
        )
