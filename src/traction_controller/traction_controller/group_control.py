"""Group axle control: one inverter, one torque reference, two drives (seed Sec. 2.1.1, Fig. 2.8).

The Japanese locomotive drives two asynchronous machines from one PWM inverter. The seed says an
anti-vibration control is then "more difficult to apply ... because of the impression of only one stator
voltage system for both asynchronous machines", and that "the mechanical structure of the traction
drive-train has to exhibit sufficient ruggedness so that torsional vibrations in the drive-train are well
damped. The axle-hung drive satisfies this requirement." This module makes that claim testable.

**Model.** Two identical drive-trains, each linearised at the same gradient ``g`` (Eq. 3.1-3.2, the wheel
damping ``d_ad = N r_w^2 g``; :func:`traction_controller.linear_analysis.linear_plant`). The inverter's
torque control sets the group's mean torque; one controller reads the **mean** of the two measured speeds
and of the two measured torques (the documented combination) and commands one reference ``T*_c``. How the
two machines share it is not the inverter's choice: on one stator frequency, the faster machine runs at
less slip and gives less torque. Linearised (the machines' torque-slip slope ``k_s`` in their stable
region, at the motor shaft)::

    T*_i = T*_c - k_s (omega_m,i - (omega_m,1 + omega_m,2) / 2),    i = 1, 2

taken, like every torque reference of the plant, at the sampling instant and held over the period through
each axle's actuator (Eq. 2.2), so that the nonlinear plant can be driven the same way. This is an
approximation on the safe side: the machines' slope acts continuously, and sampled and held it lags about
half a period more (21 degrees at 117 Hz), which damps a mode a little less. ``k_s = 0`` is an
ideal torque source per machine (the torque controller of Fig. 2.7 acting on each machine, which a shared
stator voltage cannot do); a rated slope is :meth:`MachinePair.from_rating`.

**Decomposition.** In the coordinates ``x_s = (x_1 + x_2) / 2`` and ``x_d = (x_1 - x_2) / 2`` the
two-axle closed loop splits exactly (both plants equal, the combination the mean):

* the **sum mode** sees ``T*_c`` and feeds the controller: it *is* the single-axle closed loop
  (:func:`~traction_controller.linear_analysis.closed_loop`), so every scheme's one-axle damping limit holds
  for it unchanged;
* the **difference mode** never reaches the controller (its mean is zero) and is driven only by
  ``T*_d = (T*_1 - T*_2) / 2 = -k_s omega_m,d``: ``x_d[k+1] = (Phi - k_s Gamma e_m^T) x_d[k]``. Only the
  drive-train's own damping and the machines' slope hold it: this is the mode the seed's "ruggedness"
  must damp.

With ``k_s = 0`` the difference mode's rigid-body motion (the two wheelsets creeping apart) has the
eigenvalue ``-2 d_ad / J_tot > 0`` for every ``g < 0`` (``J_tot`` the drive's inertia referred to the
wheel): without the machines' slope no drive-train, however rugged, keeps two axles of one inverter
together on the falling branch. The checks (``tests/controller/test_group_control.py``): the union of the
two modes' eigenvalues equals the full two-axle closed loop's (:func:`two_axle_closed_loop`,
``scipy.linalg.eigvals``), the rigid creep eigenvalue above, and a difference-mode event in the nonlinear
plant (:func:`difference_event_growth_rate_1_s`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from traction_contract.errors import ParameterError
from traction_controller.linear_analysis import (
    DiscreteController,
    LinearPlant,
    closed_loop,
    damping_limit,
    linear_plant,
    most_negative_stable,
)
from traction_plant.components import ActuatorParameters, TrainParameters, torque_slip_slope_nms_per_rad
from traction_plant.drivetrain import DriveTrainParameters
from traction_runtime.validation import require_positive

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


@dataclass(frozen=True)
class MachinePair:
    """The two asynchronous machines of one inverter group, linearised in their stable region.

    Parameters
    ----------
    torque_slip_slope_nms_per_rad
        ``k_s = -dT/domega_m`` at a fixed stator frequency, at the motor shaft, N·m·s/rad (0: two ideal
        torque sources).
    """

    torque_slip_slope_nms_per_rad: float

    def __post_init__(self) -> None:
        require_positive("torque_slip_slope_nms_per_rad", self.torque_slip_slope_nms_per_rad, allow_zero=True)

    @classmethod
    def from_rating(cls, rated_torque_nm: float, rated_slip_frequency_hz: float, pole_pairs: int) -> MachinePair:
        """The slope of a machine's linear torque-slip range: ``k_s = T_r p / (2 pi f_slip,r)``.

        Parameters
        ----------
        rated_torque_nm
            The torque at the rated slip, at the motor shaft, N·m.
        rated_slip_frequency_hz
            The rotor (slip) frequency at that torque, Hz.
        pole_pairs
            ``p``: the mechanical slip speed is ``2 pi f_slip / p``.
        """
        require_positive("rated_torque_nm", rated_torque_nm)
        require_positive("rated_slip_frequency_hz", rated_slip_frequency_hz)
        if not isinstance(pole_pairs, int) or not 1 <= pole_pairs <= 12:
            raise ParameterError(f"pole_pairs must be an int in [1, 12], got {pole_pairs!r}")
        return cls(torque_slip_slope_nms_per_rad(rated_torque_nm, rated_slip_frequency_hz, pole_pairs))


@dataclass(frozen=True)
class GroupLimits:
    """Damping limits of one inverter group, s/m (the most negative stable gradient; Tab. 6.5's measure).

    Attributes
    ----------
    sum_s_per_m
        The sum mode's: the controller's single-axle limit.
    sum_mode_hz
        The frequency of the sum-mode pole that leaves the unit circle just beyond it, Hz (``None``: stable
        down to the searched edge).
    difference_s_per_m
        The difference mode's: the drive-train's own damping and the machines' slope.
    difference_mode_hz
        As ``sum_mode_hz`` for the difference mode (0: the rigid creep of the two wheelsets apart).
    """

    sum_s_per_m: float
    sum_mode_hz: float | None
    difference_s_per_m: float
    difference_mode_hz: float | None

    @property
    def group_s_per_m(self) -> float:
        """The group's limit: the less negative of the two modes'."""
        return max(self.sum_s_per_m, self.difference_s_per_m)


def _dominant(matrix: FloatArray, dt_s: float) -> tuple[float, float]:
    """``(|z|, f Hz)`` of the largest eigenvalue of a discrete transition matrix."""
    lam = scipy.linalg.eigvals(matrix)
    z = complex(lam[int(np.argmax(np.abs(lam)))])
    return abs(z), abs(math.atan2(z.imag, z.real)) / (2.0 * math.pi * dt_s)


def _motor_row(plant: LinearPlant, drivetrain: DriveTrainParameters) -> FloatArray:
    row = np.zeros(plant.phi.shape[0])
    row[drivetrain.motor - 1] = 1.0  # the state starts with the inertias' speeds (DriveTrain.state_space)
    return row


def difference_mode(plant: LinearPlant, drivetrain: DriveTrainParameters, machines: MachinePair) -> FloatArray:
    """The difference mode's transition matrix ``Phi - k_s Gamma e_m^T`` (module docstring)."""
    k_s = machines.torque_slip_slope_nms_per_rad
    return np.asarray(plant.phi - k_s * np.outer(plant.gamma, _motor_row(plant, drivetrain)))


def two_axle_closed_loop(
    plant: LinearPlant, ctrl: DiscreteController, drivetrain: DriveTrainParameters, machines: MachinePair
) -> FloatArray:
    """The full closed loop of two axles, one controller on their mean feedback, the machines' split.

    State ``[x_1, x_2, x_c]``; built directly from the model of the module docstring, without the
    decomposition, so that it checks it.
    """
    n, k = plant.phi.shape[0], ctrl.a.shape[0]
    e_m = _motor_row(plant, drivetrain)
    k_s = machines.torque_slip_slope_nms_per_rad
    a = np.zeros((2 * n + k, 2 * n + k))
    for i in range(2):
        rows = slice(i * n, (i + 1) * n)
        a[rows, rows] = plant.phi
        for j in range(2):
            cols = slice(j * n, (j + 1) * n)
            # T*_c = C x_c + D (y_1 + y_2) / 2
            a[rows, cols] += 0.5 * np.outer(plant.gamma, ctrl.d @ plant.c)
            # -k_s (omega_m,i - (omega_m,1 + omega_m,2) / 2)
            a[rows, cols] -= k_s * ((1.0 if i == j else 0.0) - 0.5) * np.outer(plant.gamma, e_m)
            a[2 * n :, cols] = 0.5 * ctrl.b @ plant.c
        a[rows, 2 * n :] = np.outer(plant.gamma, ctrl.c)
    a[2 * n :, 2 * n :] = ctrl.a
    return a


def mode_eigenvalues(
    plant: LinearPlant, ctrl: DiscreteController, drivetrain: DriveTrainParameters, machines: MachinePair
) -> tuple[ComplexArray, ComplexArray]:
    """``(sum, difference)`` eigenvalues of the decomposed two-axle loop (discrete, ``z``)."""
    return (
        np.asarray(scipy.linalg.eigvals(closed_loop(plant, ctrl)), dtype=complex),
        np.asarray(scipy.linalg.eigvals(difference_mode(plant, drivetrain, machines)), dtype=complex),
    )


def difference_limit(
    drivetrain: DriveTrainParameters,
    machines: MachinePair,
    dt_s: float = 1e-3,
    actuator: ActuatorParameters | None = None,
    train: TrainParameters | None = None,
    lowest_s_m: float = -0.3,
    tolerance_s_m: float = 1e-4,
) -> tuple[float, float | None]:
    """The difference mode's damping limit and the frequency of the pole that goes unstable there.

    Parameters
    ----------
    drivetrain
        One drive of the group (both are this one).
    machines
        The machines' torque-slip slope.
    dt_s, actuator, train
        As :func:`~traction_controller.linear_analysis.linear_plant` (the train's wheel load sets
        ``d_ad``).
    lowest_s_m, tolerance_s_m
        The search's edge and tolerance, s/m.

    Returns
    -------
    tuple
        ``(limit_s_per_m, frequency_hz)``: ``frequency_hz`` of the first pole past ``|z| = 1`` just beyond
        the limit (0 for the rigid creep), ``None`` when stable down to ``lowest_s_m``.

    Raises
    ------
    ParameterError
        The difference mode unstable already at ``dmu/dDv = 0``.
    """

    def radius(g: float) -> tuple[float, float]:
        plant = linear_plant(drivetrain, g, dt_s, actuator, train)
        return _dominant(difference_mode(plant, drivetrain, machines), dt_s)

    # with k_s = 0 the rigid creep is a pure integrator at g = 0 (|z| = 1): marginal, unstable below
    if radius(0.0)[0] > 1.0 + 1e-9:
        raise ParameterError("the difference mode is unstable already at dmu/dDv = 0")
    limit = most_negative_stable(lambda g: radius(g)[0] < 1.0, lowest_s_m, tolerance_s_m)
    return limit, None if limit <= lowest_s_m else radius(limit - tolerance_s_m)[1]


def group_limits(
    drivetrain: DriveTrainParameters,
    ctrl: DiscreteController,
    machines: MachinePair,
    dt_s: float = 1e-3,
    train: TrainParameters | None = None,
    lowest_s_m: float = -0.3,
) -> GroupLimits:
    """Both modes' damping limits of a group of two ``drivetrain`` axles under ``ctrl`` (module docstring).

    The sum mode's is :func:`~traction_controller.linear_analysis.damping_limit` of one axle with the same
    train (the decomposition's first half); the difference mode's is :func:`difference_limit`.
    """
    tol = 1e-4
    diff, diff_hz = difference_limit(drivetrain, machines, dt_s, train=train, lowest_s_m=lowest_s_m, tolerance_s_m=tol)
    total = damping_limit(drivetrain, ctrl, dt_s, lowest_s_m=lowest_s_m, tolerance_s_m=tol, train=train)
    sum_hz = None
    if total > lowest_s_m:
        sum_hz = _dominant(closed_loop(linear_plant(drivetrain, total - tol, dt_s, train=train), ctrl), dt_s)[1]
    return GroupLimits(total, sum_hz, diff, diff_hz)


def with_damping_factor(drivetrain: DriveTrainParameters, factor: float) -> DriveTrainParameters:
    """The drive-train with every shaft's damping multiplied by ``factor`` (stiffnesses and inertias kept)."""
    require_positive("factor", factor)
    shafts = tuple(
        dataclasses.replace(s, damping_nms_per_rad=s.damping_nms_per_rad * factor) for s in drivetrain.shafts
    )
    return dataclasses.replace(drivetrain, shafts=shafts)


def modal_damping_ratios(drivetrain: DriveTrainParameters) -> FloatArray:
    """``(f_i Hz, zeta_i)`` of the free drive-train's damped vibration modes, rows sorted by frequency.

    From the continuous eigenvalues ``lambda = -zeta omega_0 +- j omega_0 sqrt(1 - zeta^2)`` of
    ``DriveTrain.state_space`` with no contact.
    """
    from traction_plant.drivetrain import DriveTrain

    a, _ = DriveTrain(drivetrain).state_space()
    lam = scipy.linalg.eigvals(a)
    lam = lam[lam.imag > 1e-6]
    w0 = np.abs(lam)
    rows = np.column_stack([lam.imag / (2 * math.pi), -lam.real / w0])
    return np.asarray(rows[np.argsort(rows[:, 0])])


def required_damping_factor(
    drivetrain: DriveTrainParameters,
    limit_s_m: Callable[[DriveTrainParameters], float],
    target_s_m: float,
    largest: float = 64.0,
) -> float | None:
    """The factor on every shaft damping that brings ``limit_s_m(drivetrain)`` down to ``target_s_m``.

    Parameters
    ----------
    drivetrain
        The drive-train as parameterised.
    limit_s_m
        The limit to move: for example the difference mode's (:func:`difference_limit`) or the group's
        (:func:`group_limits`), of a drive-train with scaled damping (:func:`with_damping_factor`).
    target_s_m
        The gradient it must hold, s/m (curve III of Fig. 3.2: -0.12).
    largest
        The largest factor tried.

    Returns
    -------
    float or None
        The factor to 1 %, bisected on its logarithm over ``[1, largest]`` (the limits fall monotonically
        with the damping there); ``1.0`` when the drive already holds the target, ``None`` when even
        ``largest`` does not (then the controller or the machines' slope, not the drive-train, set it).
    """
    if not (math.isfinite(target_s_m) and target_s_m < 0):
        raise ParameterError(f"target_s_m must be a negative gradient, got {target_s_m!r}")

    def holds(factor: float) -> bool:
        return limit_s_m(with_damping_factor(drivetrain, factor)) <= target_s_m

    if holds(1.0):
        return 1.0
    if not holds(largest):
        return None
    lo, hi = 0.0, math.log(largest)
    while hi - lo > 0.01:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if holds(math.exp(mid)) else (mid, hi)
    return math.exp(hi)


def difference_event_growth_rate_1_s(
    drivetrain: DriveTrainParameters,
    gradient_s_m: float,
    machines: MachinePair,
    controller: Callable[[], Callable[[float, float, float], float]],
    train: TrainParameters | None = None,
    slip_m_s: float = 0.75,
    kick_at_s: float = 2.5,
    kick_nm: float = 500.0,
    kick_cycles: int = 4,
    observe_s: float = 0.8,
) -> tuple[float, float]:
    """A difference-mode event's growth rate in the nonlinear plant, and the linearised prediction, 1/s.

    The nonlinear counterpart of :func:`difference_limit` (a second integrator: the project's plant,
    :class:`~traction_plant.simulation.Simulator`, twice). Two equal drives on a curve whose falling branch
    has exactly ``gradient_s_m`` at ``slip_m_s``, an ideal encoder, the same adhesion noise on both; one
    ``controller()`` reads their mean measured speed and torque on the slip demand of Fig. 2.10 and its
    ``T*_c`` is shared by the machines' slope (module docstring). At ``kick_at_s`` a burst of
    ``kick_cycles`` periods at the difference mode's frequency goes to the two drives with opposite signs,
    so that it starts the difference mode only; the rate is the least-squares slope of the log envelope of
    ``(T67_1 - T67_2) / 2``, band-passed around that frequency, over ``observe_s`` after the burst.

    Returns
    -------
    tuple
        ``(nonlinear_rate, linear_rate)``: ``linear_rate = ln|z| / T`` of the difference mode's least damped
        oscillatory pole at ``gradient_s_m``, whose frequency the burst and the band use. ``inf`` for the
        nonlinear rate when the mean slip is not within 0.05 m/s of the demand at the kick (the sum mode does
        not hold the operating point).
    """
    import scipy.signal

    from traction_controller.design import SlipLoop, ramp
    from traction_controller.limits import IDEAL_SENSOR
    from traction_plant.adhesion import AdhesionCurve
    from traction_plant.components import AdhesionProfile, AdhesionSegment
    from traction_plant.simulation import PlantConfig

    tr = TrainParameters() if train is None else train
    curve = AdhesionCurve.from_falling_gradient(gradient_s_m, at_slip_m_s=slip_m_s)
    cfg = PlantConfig(
        drivetrain,
        adhesion=AdhesionProfile(segments=(AdhesionSegment(0.0, curve, curve),)),
        sensor=IDEAL_SENSOR,
        train=tr,
    )
    dt = cfg.dt_s
    lam = scipy.linalg.eigvals(
        difference_mode(linear_plant(drivetrain, gradient_s_m, dt, train=tr), drivetrain, machines)
    )
    lam = lam[lam.imag > 1e-9]
    z = complex(lam[int(np.argmax(np.abs(lam)))])
    mode_hz = math.atan2(z.imag, z.real) / (2 * math.pi * dt)
    linear_rate = math.log(abs(z)) / dt
    loops = [SlipLoop(cfg, ramp(slip_m_s, 0.3)) for _ in range(2)]
    ctrl = controller()
    motor = drivetrain.motor - 1
    k_s = machines.torque_slip_slope_nms_per_rad
    burst_s = kick_cycles / mode_hz
    kick_k = round(kick_at_s / dt)
    n = kick_k + round((burst_s + observe_s + 0.2) / dt)
    d67 = np.empty(n)
    slip_at_kick = math.nan
    for k in range(n):
        o1, o2 = loops[0].sim.outputs(), loops[1].sim.outputs()
        w_ref = loops[0].motor_speed_reference_rad_s(k, 0.5 * (o1.train_speed_m_s + o2.train_speed_m_s))
        t_c = ctrl(
            w_ref,
            0.5 * (o1.measured_motor_speed_rad_s + o2.measured_motor_speed_rad_s),
            0.5 * (o1.estimated_torque_nm + o2.estimated_torque_nm),
        )
        t_d = -k_s * 0.5 * (o1.inertia_speeds_rad_s[motor] - o2.inertia_speeds_rad_s[motor])
        t = k * dt
        if kick_k <= k and t < kick_k * dt + burst_s:
            t_d += kick_nm * math.sin(2 * math.pi * mode_hz * (t - kick_k * dt))
        if k == kick_k:
            slip_at_kick = 0.5 * (o1.indirect_wheel_slip_m_s + o2.indirect_wheel_slip_m_s)
        loops[0].sim.advance(t_c + t_d)
        loops[1].sim.advance(t_c - t_d)
        d67[k] = 0.5 * (o1.wheelset_shaft_torque_nm - o2.wheelset_shaft_torque_nm)
    if not abs(slip_at_kick - slip_m_s) <= 0.05:
        return math.inf, linear_rate
    b, a = scipy.signal.butter(2, (0.75 * mode_hz, 1.25 * mode_hz), btype="band", fs=1.0 / dt)
    env = np.abs(scipy.signal.hilbert(scipy.signal.filtfilt(b, a, d67)))
    time_s = np.arange(n) * dt
    t0 = kick_k * dt + burst_s + 0.05
    window = (time_s >= t0) & (time_s < t0 + observe_s)
    slope = np.polyfit(time_s[window] - t0, np.log(np.maximum(env[window], 1e-9)), 1)[0]
    return float(slope), linear_rate
