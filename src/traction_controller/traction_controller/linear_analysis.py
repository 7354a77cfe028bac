"""Linearised closed loops of the full plant and a discrete controller: stability, damping limit, noise.

The plant is linearised at a slip on the falling branch (seed Eq. 3.1-3.2): the
adhesion torque of each wheel changes by ``N r_w^2 (dmu/dDv) omega`` with the
wheel load ``N``, i.e. a wheel damping ``d_ad = N r_w^2 g`` that is negative for
``g < 0``; the train speed is held (its inertia is four orders larger). Added:

* the actuator of Eq. 2.2 (second-order lag; the dead time as a first-order
  Pade element),
* the encoder's period-average speed ``omega_meas[k] = (phi[k] - phi[k-1]) / T``
  (the plant's sensor model), as an angle increment restarted every period,
* the measured torque ``T~e[k] = T_e(t_k)``.

The continuous part is discretised with a zero-order hold at the control
period (the lockstep plant holds ``T*[k]`` over one period) and closed with a
discrete controller given as a state space ``(A_k, B_k, C_k, D_k)`` from
``[omega_meas, T~e]`` to ``T*``.

* :func:`spectral_radius` - stability of the closed loop;
* :func:`damping_limit` - the most negative gradient ``g`` with every
  closed-loop pole inside the unit circle (bisection; stability is monotone in
  ``g`` over the searched range, checked on a grid first);
* :func:`noise_torque_rms` - the RMS of ``T_e`` caused by the encoder alone:
  the angle quantisation error (uniform, variance ``q^2/12``, white) enters as
  ``(eps[k] - eps[k-1]) / T`` plus the additive white speed noise; the
  stationary covariance comes from ``scipy.linalg.solve_discrete_lyapunov``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from traction_contract.errors import ParameterError
from traction_plant.components import ActuatorParameters, SensorParameters, TrainParameters
from traction_plant.drivetrain import DriveTrain, DriveTrainParameters
from traction_runtime.validation import require_positive

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class DiscreteController:
    """Linear discrete controller ``x+ = A x + B y``, ``T* = C x + D y``, ``y = [omega_meas, T~e]``."""

    a: FloatArray
    b: FloatArray
    c: FloatArray
    d: FloatArray

    def __post_init__(self) -> None:
        n = self.a.shape[0]
        if self.a.shape != (n, n) or self.b.shape != (n, 2) or self.c.shape != (n,) or self.d.shape != (2,):
            raise ParameterError(
                f"controller shapes must be A (n,n), B (n,2), C (n,), D (2,); got {self.a.shape}, {self.b.shape}, "
                f"{self.c.shape}, {self.d.shape}"
            )


@dataclass(frozen=True)
class LinearPlant:
    """ZOH-discretised linear plant ``x+ = Phi x + Gamma T*``, ``y = C x = [omega_meas, T~e]``, ``T_e = c_te x``."""

    phi: FloatArray
    gamma: FloatArray
    c: FloatArray
    c_te: FloatArray
    i_eps: int  # index of the state holding the previous quantisation error (noise model only)
    #: ZOH input columns of a torque at the direct and the indirect wheel, shape (n, 2), with
    #: ``linear_plant(..., wheel_inputs=True)``: the contact's fluctuation enters here
    #: (``tools/identification_study.py``'s ``linear_fft_shift``)
    gamma_wheels: FloatArray | None = None


def adhesion_damping_nms_per_rad(gradient_s_m: float, wheel_radius_m: float, train: TrainParameters) -> float:
    """The damping the wheel-rail contact adds to one wheel (Eq. 3.2).

    Parameters
    ----------
    gradient_s_m
        The adhesion gradient ``dmu/dDv`` at the operating point, s/m (negative on the falling branch).
    wheel_radius_m
        Wheel radius, m.
    train
        The train: its wheel load is the normal force ``N``.

    Returns
    -------
    float
        ``d_ad = N r_w^2 dmu/dDv``, N·m·s/rad (negative damping on the falling branch).
    """
    return train.wheel_load_n * wheel_radius_m**2 * gradient_s_m


def linear_plant(
    drivetrain: DriveTrainParameters,
    gradient_s_m: float,
    dt_s: float = 1e-3,
    actuator: ActuatorParameters | None = None,
    train: TrainParameters | None = None,
    wheel_inputs: bool = False,
) -> LinearPlant:
    """The full drive-train with actuator and encoder, linearised at ``gradient_s_m``, ZOH at ``dt_s``
    (with ``wheel_inputs``, also the ZOH columns of torques at the two wheels, ``gamma_wheels``).

    A pure function of its arguments, kept in a bounded cache (:data:`LINEAR_PLANT_CACHE` entries): a damping
    limit asks for the same gradients of one drive-train for every controller a tuner tries (its grid and
    the bisection's midpoints between two grid points), and the matrix exponential is most of a limit's
    cost. The returned arrays are read-only, so that no caller can change what another one is given.
    """
    if not math.isfinite(gradient_s_m):
        raise ParameterError(f"gradient_s_m must be finite, got {gradient_s_m!r}")
    act = ActuatorParameters() if actuator is None else actuator
    tr = TrainParameters() if train is None else train
    plant = _linear_plant(drivetrain, float(gradient_s_m), float(dt_s), act, tr, bool(wheel_inputs))
    for arr in (plant.phi, plant.gamma, plant.c, plant.c_te, plant.gamma_wheels):
        if arr is not None:
            arr.setflags(write=False)  # shared with every later caller of the same arguments
    return plant


#: linearised plants kept by :func:`linear_plant` (each some kB: a tuner's whole grid fits many times over)
LINEAR_PLANT_CACHE = 4096


@functools.lru_cache(maxsize=LINEAR_PLANT_CACHE)
def _linear_plant(
    drivetrain: DriveTrainParameters,
    gradient_s_m: float,
    dt_s: float,
    act: ActuatorParameters,
    tr: TrainParameters,
    wheel_inputs: bool,
) -> LinearPlant:
    dt = DriveTrain(drivetrain)
    d_ad = adhesion_damping_nms_per_rad(gradient_s_m, drivetrain.wheel_radius_m, tr)
    a_m, b_m = dt.state_space((d_ad, d_ad))
    nm = a_m.shape[0]
    motor = drivetrain.motor - 1
    # actuator: Pade dead time (1 state) in series with the 2nd-order lag (2 states: T_e, dT_e)
    w0 = 2 * math.pi * act.bandwidth_hz
    zeta = act.damping
    td = act.dead_time_s
    n = nm + 4  # + pade, T_e, dT_e, phi
    i_p, i_te, i_dte, i_phi = nm, nm + 1, nm + 2, nm + 3
    a = np.zeros((n, n))
    b = np.zeros(n)
    a[:nm, :nm] = a_m
    a[:nm, i_te] = b_m[:, motor]  # T_e drives the motor inertia
    # Pade (1 - s td/2)/(1 + s td/2): x_p' = -(2/td) x_p + (2/td) u, out = -u + 2 x_p... written as
    # out = 2 x_p - u with x_p' = (2/td)(u - x_p)
    if td > 0:
        a[i_p, i_p] = -2.0 / td
        b[i_p] = 2.0 / td
    # T_e'' = w0^2 (v - T_e) - 2 zeta w0 T_e', v = 2 x_p - u (or u without dead time)
    a[i_te, i_dte] = 1.0
    a[i_dte, i_te] = -(w0**2)
    a[i_dte, i_dte] = -2 * zeta * w0
    if td > 0:
        a[i_dte, i_p] = 2 * w0**2
        b[i_dte] = -(w0**2)
    else:
        b[i_dte] = w0**2
    a[i_phi, motor] = 1.0
    m = np.zeros((n + 1, n + 1))
    m[:n, :n] = a
    m[:n, n] = b
    e = scipy.linalg.expm(m * dt_s)
    phi_c, gam_c = e[:n, :n], e[:n, n]
    # the angle state integrates the motor speed over one period and restarts from 0 at every sample,
    # so its own previous value never matters: y[k] = phi[k] / T is the period-average speed
    phi_c[:, i_phi] = 0.0
    # discrete extra: the previous quantisation error (noise model only)
    nd = n + 1
    i_eps = n
    phi = np.zeros((nd, nd))
    phi[:n, :n] = phi_c
    gam = np.zeros(nd)
    gam[:n] = gam_c
    c = np.zeros((2, nd))
    c[0, i_phi] = 1.0 / dt_s
    c[1, i_te] = 1.0
    c_te = np.zeros(nd)
    c_te[i_te] = 1.0
    if not wheel_inputs:
        return LinearPlant(phi, gam, c, c_te, i_eps)
    # a second exponential for the wheel-torque columns: the first stays the one every limit was made with
    mw = np.zeros((n + 2, n + 2))
    mw[:n, :n] = a
    mw[:nm, n] = b_m[:, drivetrain.direct_wheel - 1]
    mw[:nm, n + 1] = b_m[:, drivetrain.indirect_wheel - 1]
    gam_w = np.zeros((nd, 2))
    gam_w[:n] = scipy.linalg.expm(mw * dt_s)[:n, n:]
    return LinearPlant(phi, gam, c, c_te, i_eps, gam_w)


def closed_loop(plant: LinearPlant, ctrl: DiscreteController) -> FloatArray:
    """Closed-loop matrix of ``plant`` and ``ctrl``."""
    n, k = plant.phi.shape[0], ctrl.a.shape[0]
    a = np.zeros((n + k, n + k))
    a[:n, :n] = plant.phi + np.outer(plant.gamma, ctrl.d @ plant.c)
    a[:n, n:] = np.outer(plant.gamma, ctrl.c)
    a[n:, :n] = ctrl.b @ plant.c
    a[n:, n:] = ctrl.a
    return a


def spectral_radius(plant: LinearPlant, ctrl: DiscreteController) -> float:
    """``max |eig|`` of the closed loop; < 1 is stable. The noise-only state (eigenvalue 0) is included."""
    return float(np.max(np.abs(np.linalg.eigvals(closed_loop(plant, ctrl)))))


def damping_limit(
    drivetrain: DriveTrainParameters,
    ctrl: DiscreteController,
    dt_s: float = 1e-3,
    lowest_s_m: float = -0.3,
    tolerance_s_m: float = 1e-4,
    margin_1_s: float = 0.0,
    train: TrainParameters | None = None,
) -> float:
    """The damping limit (Tab. 6.5): the most negative ``dmu/dDv`` with a stable linearised closed loop.

    The drive-train, actuator and encoder are linearised at each gradient (:func:`linear_plant`, the
    adhesion damping of Eq. 3.2 on both wheels) and closed with ``ctrl``; the limit is bracketed on a grid
    of 31 gradients from 0 to ``lowest_s_m`` and bisected to ``tolerance_s_m``.

    Parameters
    ----------
    drivetrain
        The full drive-train.
    ctrl
        The discrete controller (:func:`pi_controller`, or a scheme's ``linear()`` form).
    dt_s
        Control period, s.
    lowest_s_m
        The steepest gradient searched, s/m.
    tolerance_s_m
        The bisection's tolerance, s/m.
    margin_1_s
        With a margin > 0, "stable" means every pole decays at least that fast (``|z| < exp(-margin T)``),
        1/s: the limit a design keeps for what the linearisation leaves out (the curvature of the adhesion
        characteristic at large slip amplitudes, saturation).
    train
        The train whose wheel load sets the contact's damping (default: :class:`TrainParameters`).

    Returns
    -------
    float
        The limit, s/m (``lowest_s_m`` when the loop is stable all the way down).

    Raises
    ------
    ParameterError
        A negative margin, or a closed loop unstable already at ``dmu/dDv = 0``.
    """
    require_positive("margin_1_s", margin_1_s, allow_zero=True)
    radius = math.exp(-margin_1_s * dt_s)

    def stable(g: float) -> bool:
        return spectral_radius(linear_plant(drivetrain, g, dt_s, train=train), ctrl) < radius

    if not stable(0.0):
        raise ParameterError(f"the closed loop is unstable already at dmu/dDv = 0 (decay margin {margin_1_s} 1/s)")
    return most_negative_stable(stable, lowest_s_m, tolerance_s_m)


def most_negative_stable(stable: Callable[[float], bool], lowest_s_m: float, tolerance_s_m: float) -> float:
    """The most negative gradient of ``[lowest_s_m, 0]`` at which ``stable`` holds, stable at 0 assumed.

    Bracketed on a grid of 31 gradients from 0 to ``lowest_s_m`` (the first unstable one) and bisected to
    ``tolerance_s_m``; ``lowest_s_m`` when stable all the way down.
    """
    grid = np.linspace(0.0, lowest_s_m, 31)
    last_ok = 0.0
    for g in grid[1:]:
        if not stable(float(g)):
            lo, hi = float(g), last_ok  # unstable, stable
            while hi - lo > tolerance_s_m:
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if stable(mid) else (mid, hi)
            return hi
        last_ok = float(g)
    return lowest_s_m


def noise_torque_rms(
    drivetrain: DriveTrainParameters,
    ctrl: DiscreteController,
    gradient_s_m: float = 0.0,
    dt_s: float = 1e-3,
    sensor: SensorParameters | None = None,
) -> float:
    """RMS of ``T_e`` caused by the sensors alone, N*m.

    The encoder (quantisation + speed noise) and, when the sensor model has it,
    white noise of the torque estimate ``T~e`` (``torque_noise_std_nm``; 0 in
    the plant's default model).
    """
    sen = SensorParameters() if sensor is None else sensor
    plant = linear_plant(drivetrain, gradient_s_m, dt_s)
    a = closed_loop(plant, ctrl)
    n = plant.phi.shape[0]
    q = 2 * math.pi / sen.encoder_counts_per_rev if sen.encoder_counts_per_rev > 0 else 0.0
    var_eps = q * q / 12.0
    var_w = sen.speed_noise_std_rad_s**2
    # noise inputs: eps[k] (angle quantisation error) and w[k]; y0 += (eps[k] - eps_prev)/dt + w
    nz = a.shape[0]
    g = np.zeros((nz, 3))
    dy = np.array([1.0 / dt_s, 1.0])  # d(y0)/d(eps, w) at this step
    # y enters the plant through Gamma D and the controller through B
    g[:n, 0] = plant.gamma * ctrl.d[0] * dy[0]
    g[:n, 1] = plant.gamma * ctrl.d[0] * dy[1]
    g[n:, 0] = ctrl.b[:, 0] * dy[0]
    g[n:, 1] = ctrl.b[:, 0] * dy[1]
    # the -eps_prev/dt part: eps is stored in state i_eps and read back next step
    a = a.copy()
    a[:n, plant.i_eps] += plant.gamma * ctrl.d[0] * (-1.0 / dt_s)
    a[n:, plant.i_eps] += ctrl.b[:, 0] * (-1.0 / dt_s)
    g[plant.i_eps, 0] = 1.0
    # the torque estimate's noise: y1 += n_t, into the plant through Gamma D1, the controller through B1
    g[:n, 2] = plant.gamma * ctrl.d[1]
    g[n:, 2] = ctrl.b[:, 1]
    if float(np.max(np.abs(np.linalg.eigvals(a)))) >= 1.0:
        raise ParameterError(f"closed loop unstable at dmu/dDv = {gradient_s_m}: noise RMS is infinite")
    w = np.diag([var_eps, var_w, sen.torque_noise_std_nm**2])
    c = np.zeros(nz)
    c[:n] = plant.c_te
    # balance first: a controller realisation can span 30 orders of magnitude between states (tf2ss of a
    # stiff impedance), where the Lyapunov solver silently returns garbage; check the residual after
    # (with permute=False scipy still casts gebal's scale factors to int for the unused permutation; factors
    # beyond the int range raise numpy's harmless "invalid value encountered in cast": silenced here only)
    with np.errstate(invalid="ignore"):
        _bal, (scale, _perm) = scipy.linalg.matrix_balance(a, permute=False, separate=True)
    a_b = a / scale[:, None] * scale[None, :]
    g_b = g / scale[:, None]
    c_b = c * scale
    q = g_b @ w @ g_b.T
    p = scipy.linalg.solve_discrete_lyapunov(a_b, q)
    q_norm = max(float(np.linalg.norm(q)), 1e-300)
    residual = float(np.linalg.norm(a_b @ p @ a_b.T - p + q)) / q_norm
    if not residual < 1e-6:
        p = scipy.linalg.solve_discrete_lyapunov(a_b, q, method="direct")
        residual = float(np.linalg.norm(a_b @ p @ a_b.T - p + q)) / q_norm
    var = float(c_b @ p @ c_b)
    if not (residual < 1e-6 and var >= 0.0):
        raise ParameterError(
            f"noise covariance not solvable to precision (residual {residual:.1e}, variance {var:.3g}): "
            "the closed loop is too badly conditioned"
        )
    return float(math.sqrt(var))


def pi_controller(
    kp_nms_per_rad: float, tn_s: float, delta1_1_s: float = 20.0, dt_s: float = 1e-3
) -> DiscreteController:
    """The standard PI speed controller (Eq. 2.1) in the modified windup form of Fig. 6.6b, as a discrete
    linear controller: its linear range, zero reference; the discretisation of
    :class:`traction_controller.speed.PISpeedController`.

    Parameters
    ----------
    kp_nms_per_rad
        Proportional gain ``K_p``, N·m·s/rad.
    tn_s
        Integral time ``T_N``, s.
    delta1_1_s
        The modified anti-windup's feedback ``delta_1``, 1/s (Fig. 6.6b).
    dt_s
        Control period, s.

    Returns
    -------
    DiscreteController
        The controller's state-space form from ``y = [omega_meas, T~e]`` (the PI reads the speed only) to
        ``T*``.
    """
    a = math.exp(-delta1_1_s * dt_s)
    ki = kp_nms_per_rad / tn_s
    # u = Kp e + x1 + x2, e = -omega_meas; x1+ = a x1 + (1-a)/d1 (ki - kp d1) e; x2+ = a x2 + (1-a) u
    g1 = (1 - a) / delta1_1_s * (ki - kp_nms_per_rad * delta1_1_s)
    am = np.array([[a, 0.0], [1 - a, 1.0]])
    bm = np.array([[-g1, 0.0], [-(1 - a) * kp_nms_per_rad, 0.0]])
    return DiscreteController(am, bm, np.array([1.0, 1.0]), np.array([-kp_nms_per_rad, 0.0]))
