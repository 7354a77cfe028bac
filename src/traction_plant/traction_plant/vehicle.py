"""A locomotive: ``N`` driven axles on one train (seed Sec. 2.1, Tab. 2.1, Fig. 2.3, 2.8; Eq. 2.16 with all axles).

Three things one axle cannot show are modelled here, as a pure core (no ROS):

* **One train.** Every axle is a full drive-train of the existing models; the tractive forces of all of them
  drive one train speed, ``m_t dv_t/dt = sum_i F_i - F_res(v_t)`` (Eq. 2.16 written for ``N`` individual
  axles instead of ``n_a`` equal ones). :class:`VehicleSimulator` advances all axles in one numpy step: they
  are the columns of a :class:`~traction_plant.batch_stepper.BatchSimulator` whose train acceleration is
  the axles' mean of ``n_a (z_d + z_i) / (r_w m_t) - F_res / m_t``, which is exactly the sum above.
* **Axle-load shift** (:func:`axle_load_shift_n`): the tractive effort, pulled back at the coupler height and
  passed from the bogies to the body at the pivot height, unloads the front of the body and of every bogie.
* **The rail along the train** (:class:`RailConditions`): the leading axle meets the scenario's rail; each
  following one a cleaner rail, its falling-branch gradient less steep by a set amount per axle.

The axle-load shift (quasi-static; the drawbar pull taken equal to the tractive effort, the locomotive's own
inertia neglected, as the classic weight-transfer estimate does): with ``F = sum_i F_i`` at the rail, the
coupler at height ``h_c``, the pivots at ``h_p`` and positions ``x_b`` from the body's centre (forward > 0),
and the axles of bogie ``b`` at ``xi_j`` from its pivot, carrying ``F_b = sum_{j in b} F_j``::

    body:   dQ_b = -F (h_c - h_p) x_b / sum_b x_b^2
    bogie:  dN_j = dQ_b / n_b - F_b h_p xi_j / sum_{j in b} xi_j^2

From the moment balances ``sum_b x_b dQ_b = -F (h_c - h_p)`` (body, about the pivots' height) and
``sum_j xi_j (dN_j - dQ_b / n_b) = -F_b h_p`` (bogie, about its pivot), with ``sum dQ_b = 0`` and
``sum dN_j = dQ_b`` (vertical balance). Three bogies make the body's load statically indeterminate; the form
above is the rigid body on equal secondary springs (the minimum-norm solution). For a Bo'Bo' with pivot
spacing ``L`` and bogie wheelbase ``a`` it is ``dN = -F (h_c - h_p) / (2 L) -+ F_b h_p / a`` on the front
bogie's leading and trailing axle, ``+F (h_c - h_p) / (2 L) -+ F_b h_p / a`` on the rear one's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from traction_contract.errors import ParameterError, SimulationError
from traction_plant.adhesion import AdhesionCurve
from traction_plant.batch_stepper import BatchSimulator
from traction_plant.components import G_M_S2, TrainParameters, torque_slip_slope_nms_per_rad
from traction_plant.drivetrain import DriveTrain, DriveTrainParameters
from traction_plant.params_io import DRIVETRAIN_NAMES, dataclass_from_mapping, is_path, read_named_yaml
from traction_plant.plant_model import AdhesionState, PlantConfig, PlantModel, PlantOutputs, Sensed, sample
from traction_plant.rail import RailConditions
from traction_plant.single_stepper import Encoder

FloatArray = NDArray[np.float64]

#: Directory of the shipped vehicle files.
VEHICLE_DIR = Path(str(resources.files("traction_plant") / "data" / "vehicles"))
VEHICLE_SCHEMA_VERSION = 1


class AxleControl(Enum):
    """How the inverters drive the axles (seed Sec. 2.1.1)."""

    #: one PWM inverter per drive (the European locomotive, Fig. 2.3)
    INDIVIDUAL = "individual"
    #: one inverter for two motors (the Japanese locomotive, Fig. 2.8)
    GROUP = "group"


@dataclass(frozen=True)
class VehicleParameters:
    """A locomotive's axles, their drives and inverter groups, and the geometry of its load shift.

    Parameters
    ----------
    name
        The vehicle's name (its file's stem).
    n_axles
        Driven axles, numbered 1 (leading) to ``n_axles``.
    axle_load_t
        Static axle load, t (Tab. 2.1: 20-22.5 t Siemens, 16.8 t Toshiba/Mitsubishi).
    starting_tractive_effort_kn
        The vehicle's starting tractive effort, kN (Tab. 2.1: 280-420 kN, 330-460 kN).
    drivetrains
        One drive-train name per axle (all alike: the axles share one discretisation).
    control
        :class:`AxleControl`.
    groups
        The inverter groups: tuples of axle numbers; every axle in exactly one. Individual control: one axle
        per group; group control: two.
    axles_per_bogie
        Axles of each bogie (the bogies take consecutive axles).
    coupler_height_m
        ``h_c``, height of the draw gear above the rail, m.
    pivot_height_m
        ``h_p``, height at which the bogies pass the tractive force to the body, m.
    pivot_spacing_m
        Distance between neighbouring bogie pivots, m.
    bogie_wheelbase_m
        Distance between the outer axles of a bogie, m.
    machine_slip_frequency_hz, machine_pole_pairs
        The traction motors' rotor frequency at the starting torque and their pole pairs: the slope of the
        torque-slip characteristic that shares a group's torque between its machines
        (:meth:`machine_slope_nms_per_rad`). Assumptions (the seed gives neither): 1.5 Hz, 2.
    """

    name: str
    n_axles: int
    axle_load_t: float
    starting_tractive_effort_kn: float
    drivetrains: tuple[str, ...]
    control: AxleControl
    groups: tuple[tuple[int, ...], ...]
    axles_per_bogie: int
    coupler_height_m: float
    pivot_height_m: float
    pivot_spacing_m: float
    bogie_wheelbase_m: float
    machine_slip_frequency_hz: float = 1.5
    machine_pole_pairs: int = 2

    def __post_init__(self) -> None:
        where = f"VehicleParameters({self.name!r})"
        if not isinstance(self.n_axles, int) or not 1 <= self.n_axles <= 12:
            raise ParameterError(f"{where}.n_axles must be an int in [1, 12], got {self.n_axles!r}")
        if len(self.drivetrains) != self.n_axles:
            raise ParameterError(
                f"{where}.drivetrains lists {len(self.drivetrains)} drives for n_axles = {self.n_axles}"
            )
        if len(set(self.drivetrains)) != 1:
            raise ParameterError(f"{where}.drivetrains must all be one drive-train, got {list(self.drivetrains)}")
        for name in (
            "axle_load_t",
            "starting_tractive_effort_kn",
            "coupler_height_m",
            "pivot_height_m",
            "pivot_spacing_m",
            "bogie_wheelbase_m",
            "machine_slip_frequency_hz",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(f"{where}.{name} must be a positive number, got {value!r}")
        if not isinstance(self.control, AxleControl):
            raise ParameterError(f"{where}.control must be an AxleControl, got {self.control!r}")
        pole_pairs = self.machine_pole_pairs
        if isinstance(pole_pairs, bool) or not isinstance(pole_pairs, int) or not 1 <= pole_pairs <= 12:
            raise ParameterError(f"{where}.machine_pole_pairs must be an int in [1, 12], got {pole_pairs!r}")
        if not isinstance(self.axles_per_bogie, int) or self.axles_per_bogie < 1:
            raise ParameterError(f"{where}.axles_per_bogie must be a positive int, got {self.axles_per_bogie!r}")
        if self.n_axles % self.axles_per_bogie:
            raise ParameterError(
                f"{where}.axles_per_bogie = {self.axles_per_bogie} does not divide n_axles = {self.n_axles}"
            )
        self._check_groups(where)

    def _check_groups(self, where: str) -> None:
        seen: dict[int, int] = {}
        size = 1 if self.control is AxleControl.INDIVIDUAL else 2
        for g, group in enumerate(self.groups, start=1):
            if len(group) != size:
                raise ParameterError(
                    f"{where}.groups[{g}] = {list(group)}: {self.control.value} control drives {size} axle(s) "
                    "per inverter"
                )
            for axle in group:
                if not isinstance(axle, int) or not 1 <= axle <= self.n_axles:
                    raise ParameterError(f"{where}.groups[{g}] names axle {axle!r}, not one of 1-{self.n_axles}")
                if axle in seen:
                    raise ParameterError(f"{where}.groups names axle {axle} twice (groups {seen[axle]} and {g})")
                seen[axle] = g
        missing = sorted(set(range(1, self.n_axles + 1)) - set(seen))
        if missing:
            raise ParameterError(f"{where}.groups: axle(s) {missing} in no group")

    @property
    def n_bogies(self) -> int:
        """Bogies, each of :attr:`axles_per_bogie` consecutive axles."""
        return self.n_axles // self.axles_per_bogie

    @property
    def static_axle_load_n(self) -> float:
        """Normal force of one axle at rest, N."""
        return self.axle_load_t * 1000.0 * G_M_S2

    @property
    def locomotive_mass_kg(self) -> float:
        """``n_axles`` times the axle load, kg."""
        return self.n_axles * self.axle_load_t * 1000.0

    def machine_slope_nms_per_rad(self, drivetrain: DriveTrainParameters) -> float:
        """``k_s = T_max p / (2 pi f_slip)``: the slope ``-dT/domega_m`` of a machine's linear torque-slip range
        at one stator frequency, at the motor shaft, N*m*s/rad, with ``T_max`` the starting torque
        (:func:`starting_motor_torque_nm`): on one inverter the faster machine gives that much less torque
        (:class:`~traction_plant.inverter_groups.InverterGroups`)."""
        rated = starting_motor_torque_nm(self, drivetrain)
        return torque_slip_slope_nms_per_rad(rated, self.machine_slip_frequency_hz, self.machine_pole_pairs)

    def pivot_positions_m(self) -> FloatArray:
        """``x_b``: the pivots from the body's centre, the leading bogie first (forward > 0), m."""
        nb = self.n_bogies
        return np.asarray(((nb - 1) / 2.0 - np.arange(nb)) * self.pivot_spacing_m)

    def axle_offsets_m(self) -> FloatArray:
        """``xi_j``: a bogie's axles from its pivot, the leading one first, m (zero for a single axle)."""
        na = self.axles_per_bogie
        if na == 1:
            return np.zeros(1)
        return np.asarray(((na - 1) / 2.0 - np.arange(na)) * (self.bogie_wheelbase_m / (na - 1)))

    def train(self, train_mass_kg: float, base: TrainParameters | None = None) -> TrainParameters:
        """The per-axle model's train: this locomotive's mass and axle count, the whole train's mass."""
        b = TrainParameters() if base is None else base
        return TrainParameters(
            locomotive_mass_kg=self.locomotive_mass_kg,
            train_mass_kg=train_mass_kg,
            n_axles=self.n_axles,
            resistance_n=b.resistance_n,
            resistance_n_per_m_s=b.resistance_n_per_m_s,
            resistance_n_per_m2_s2=b.resistance_n_per_m2_s2,
        )


def starting_motor_torque_nm(vehicle: VehicleParameters, drivetrain: DriveTrainParameters) -> float:
    """The motor torque limit that gives the vehicle its starting tractive effort on new wheels, N*m.

    ``T_max = F_st r_w,new / (n_axles i_g)``: each inverter's reference-torque limit (the drive's
    ``actuator.torque_limit_nm``), the drive-train's losses neglected. Bo'Bo' (300 kN, four branched drives,
    ``i_g`` 4, 0.575 m): 10.78 kN*m; Bo'Bo'Bo' (400 kN, six axle-hung drives): 9.58 kN*m.
    """
    gear = DriveTrain(drivetrain).gear_ratio()
    return vehicle.starting_tractive_effort_kn * 1e3 * drivetrain.wheel_radius_new_m / (vehicle.n_axles * gear)


def axle_load_shift_n(vehicle: VehicleParameters, axle_forces_n: FloatArray) -> FloatArray:
    """The change of every axle's normal force under the axles' tractive forces (module docstring), N.

    Parameters
    ----------
    vehicle
        The geometry.
    axle_forces_n
        ``F_i``, each axle's tractive force at the rail, ``(n_axles,)``, N (positive: traction).

    Returns
    -------
    ndarray
        ``dN_i``, ``(n_axles,)``, N; they sum to zero.
    """
    forces = np.asarray(axle_forces_n, dtype=float)
    if forces.shape != (vehicle.n_axles,):
        raise SimulationError(f"axle forces must be {vehicle.n_axles} values, got shape {forces.shape}")
    x = vehicle.pivot_positions_m()
    xi = vehicle.axle_offsets_m()
    total = float(forces.sum())
    sum_x2 = float(x @ x)
    dq = -total * (vehicle.coupler_height_m - vehicle.pivot_height_m) * x / sum_x2 if sum_x2 > 0 else 0.0 * x
    per_bogie = forces.reshape(vehicle.n_bogies, vehicle.axles_per_bogie)
    sum_xi2 = float(xi @ xi)
    inner = (
        -np.outer(per_bogie.sum(axis=1) * vehicle.pivot_height_m, xi) / sum_xi2
        if sum_xi2 > 0
        else np.zeros_like(per_bogie)
    )
    return np.asarray((dq[:, None] / vehicle.axles_per_bogie + inner).ravel())


class _VehicleAdhesion(AdhesionState):
    """The adhesion of a vehicle's axles (the columns): the rail along the train and each axle's load."""

    def __init__(self, model: PlantModel, n_axles: int, rail: RailConditions) -> None:
        self.rail = rail
        super().__init__(model, n_axles)
        self.wheel_load_n = np.full(n_axles, model.wheel_load_n)  # per axle: the base update's lever follows

    def set_curves(
        self,
        direct: AdhesionCurve | list[AdhesionCurve],
        indirect: AdhesionCurve | list[AdhesionCurve],
    ) -> None:
        """One curve per wheel is the leading axle's: the following axles get theirs from :attr:`rail`."""
        if not isinstance(direct, list):
            direct = self.rail.curves(direct, self.n)
        if not isinstance(indirect, list):
            indirect = self.rail.curves(indirect, self.n)
        super().set_curves(direct, indirect)

    def set_wheel_loads(self, wheel_loads_n: FloatArray) -> None:
        """Each axle's wheel load ``N_i / 2`` (both wheels alike), N; the lever ``r_w N (1 + n_w)`` follows."""
        self.wheel_load_n = np.array(wheel_loads_n, dtype=float)
        self.lever[:] = self.rw * self.wheel_load_n * (1.0 + self.fluct)
        self._scale()


class _VehicleBatch(BatchSimulator):
    """The batch stepper with one train: the acceleration rows are the axles' mean (Eq. 2.16, all axles)."""

    def __init__(self, cfg: PlantConfig, n_axles: int, rail: RailConditions) -> None:
        super().__init__(cfg, n_axles)
        self.adhesion = self.vehicle_adhesion = ad = _VehicleAdhesion(self.model, n_axles, rail)
        self._inverse_axles = 1.0 / n_axles
        self._exp_coef, self._exp_amp, self._c0 = ad.exp_coef, ad.exp_amp, ad.c0

    def _forces(self, views: tuple[Any, ...]) -> None:
        super()._forces(views)
        u_acc = views[5]
        # each column holds n_a z / (r_w m_t) - F_res / m_t: their mean is (sum_i z_i / r_w - F_res) / m_t
        u_acc.fill(u_acc.sum() * self._inverse_axles)


@dataclass
class VehicleSimulator:
    """A locomotive's axles advanced together on one train (module docstring).

    Parameters
    ----------
    vehicle
        The axles, their drive-train and the geometry of the load shift.
    cfg
        The per-axle plant configuration: its drive-train (the vehicle's), actuator, sensor, the leading
        axle's adhesion profile, seeds; its ``train`` is replaced by :meth:`VehicleParameters.train` with
        ``cfg.train.train_mass_kg``.
    rail
        The rail along the train.
    load_shift
        Whether the axle loads follow :func:`axle_load_shift_n` (evaluated with the tractive forces of the
        previous control period and held over the period, as the train resistance is).

    Attributes
    ----------
    axle_loads_n
        Each axle's normal force in the current period, N.
    """

    vehicle: VehicleParameters
    cfg: PlantConfig
    rail: RailConditions = field(default_factory=RailConditions)
    load_shift: bool = True

    def __post_init__(self) -> None:
        v = self.vehicle
        self.rail.check_axles(v.n_axles, v.name)
        train = v.train(max(self.cfg.train.train_mass_kg, v.locomotive_mass_kg), self.cfg.train)
        self.cfg = PlantConfig(
            self.cfg.drivetrain,
            actuator=self.cfg.actuator,
            sensor=self.cfg.sensor,
            train=train,
            adhesion=self.cfg.adhesion,
            dt_s=self.cfg.dt_s,
            substeps=self.cfg.substeps,
            seed=self.cfg.seed,
            initial_speed_m_s=self.cfg.initial_speed_m_s,
        )
        self.batch = _VehicleBatch(self.cfg, v.n_axles, self.rail)
        self.model = self.batch.model
        self.axle_loads_n = np.full(v.n_axles, v.static_axle_load_n)
        self._forces_n = np.zeros(v.n_axles)
        self._forces_n[:] = self.tractive_forces_n()
        md, z, motor = self.model, self.batch.z, self.cfg.drivetrain.motor - 1
        # each axle's encoder and torque estimate, on its own generator (axle 1 draws what one drive of this
        # seed draws: Simulator's seed + 1_000_003)
        self._noise = [np.random.default_rng(self.cfg.seed + 1_000_003 + 7919 * i) for i in range(v.n_axles)]
        self.encoders = [
            Encoder(self.cfg.sensor, self.cfg.dt_s, float(z[i, md.i_phi]), float(z[i, motor]), rng)
            for i, rng in enumerate(self._noise)
        ]
        self._estimated_nm = np.zeros(v.n_axles)
        self._mu_max = np.zeros((2, v.n_axles))
        self._peaks_of: FloatArray | None = None
        self._measure_torques()

    @property
    def n_axles(self) -> int:
        """Driven axles."""
        return self.vehicle.n_axles

    @property
    def step_index(self) -> int:
        """Control periods advanced."""
        return self.batch.step_index

    @property
    def z(self) -> FloatArray:
        """States ``(n_axles, n_z)``, row ``i`` the axle ``i + 1``."""
        return self.batch.z

    @property
    def train_speed_m_s(self) -> float:
        """``v_t``, the one train speed, m/s."""
        return float(self.batch.z[0, self.model.i_v])

    def tractive_forces_n(self) -> FloatArray:
        """Each axle's tractive force ``F_i = (z_d + z_i) / r_w`` at the current state (its wheels' adhesion
        law on its own rail and load, the fluctuation included), N."""
        md = self.model
        ad = self.batch.adhesion
        slips = md.sel @ self.batch.z.T  # (2, n_axles): direct, indirect slip
        a = np.abs(slips)
        mu_r, b, mu_f, lam = ad.curves[:, 0], ad.curves[:, 1], ad.curves[:, 2], ad.curves[:, 3]
        mu = np.sign(slips) * (mu_r * -np.expm1(-b * a) - mu_f * -np.expm1(-a / lam))
        return np.asarray((mu * ad.lever).sum(axis=0) / md.rw)

    @property
    def current_tractive_forces_n(self) -> FloatArray:
        """:meth:`tractive_forces_n` at the current step, as :meth:`advance` computed it (a read-only view:
        no second evaluation of the adhesion laws per step), N."""
        view = self._forces_n.view()
        view.flags.writeable = False
        return view

    def available_forces_n(self) -> FloatArray:
        """Each axle's ``mu_max N_i`` on its own rail and load, N."""
        ad = self.batch.adhesion
        if self._peaks_of is None or not np.array_equal(self._peaks_of, ad.curves):
            # the peaks of the curves, found again only when the rail changes (a search per wheel)
            self._peaks_of = ad.curves.copy()
            for i in range(self.n_axles):
                for w in (0, 1):
                    self._mu_max[w, i] = AdhesionCurve(*ad.curve(w, i)).peak()[1]
        return np.asarray(self._mu_max.sum(axis=0) * 0.5 * self.axle_loads_n)

    def shaft_torques_nm(self, shaft: int) -> FloatArray:
        """The torque of shaft ``shaft`` (0-based, the drive-train's order) of every axle, N*m."""
        md = self.model
        nz_lin = md.torque_matrix.shape[1]
        return np.asarray(self.batch.z[:, :nz_lin] @ md.torque_matrix[shaft])

    def wheelset_shaft_torques_nm(self) -> FloatArray:
        """``T67`` of every axle (the linear part of the wheelset shaft's torque), N*m."""
        return self.shaft_torques_nm(self.model.k_wheelset)

    def advance(self, torque_reference_nm: FloatArray) -> None:
        """One control period with each axle's torque reference ``(n_axles,)``, N*m."""
        if self.load_shift:
            self.axle_loads_n[:] = self.vehicle.static_axle_load_n + axle_load_shift_n(self.vehicle, self._forces_n)
            if np.any(self.axle_loads_n <= 0.0):
                worst = int(np.argmin(self.axle_loads_n)) + 1
                raise SimulationError(
                    f"axle {worst} lifts off: normal force {self.axle_loads_n[worst - 1]:.0f} N under the load shift"
                )
            self.batch.vehicle_adhesion.set_wheel_loads(0.5 * self.axle_loads_n)
        self.batch.advance(torque_reference_nm)
        z = self.batch.z  # a view: the columns' train speeds, equal up to the rounding of the operators
        z[:, self.model.i_v] = z[:, self.model.i_v].sum() / self.n_axles
        self._forces_n[:] = self.tractive_forces_n()
        i_phi = self.model.i_phi
        for i, encoder in enumerate(self.encoders):
            encoder.measure(float(z[i, i_phi]))
        self._measure_torques()

    def _measure_torques(self) -> None:
        std = self.cfg.sensor.torque_noise_std_nm
        te = self.batch.z[:, self.model.i_te]
        for i, rng in enumerate(self._noise):
            self._estimated_nm[i] = float(te[i]) + (std * float(rng.standard_normal()) if std > 0 else 0.0)

    def outputs(self, axle: int) -> PlantOutputs:
        """The sample of axle ``axle`` (1-based) at the current step: what :meth:`Simulator.outputs
        <traction_plant.single_stepper.Simulator.outputs>` gives for one drive, its wheels on their own rail
        and load, the train's speed and acceleration shared (Eq. 2.16 with all axles)."""
        if not (isinstance(axle, int) and 1 <= axle <= self.n_axles):
            raise SimulationError(f"axle must be 1..{self.n_axles}, got {axle!r}")
        i = axle - 1
        ad = self.batch.adhesion
        return sample(
            self.model,
            self.cfg,
            self.batch.z[i],
            (ad.curve(0, i), ad.curve(1, i)),
            (float(ad.fluct[0, i]), float(ad.fluct[1, i])),
            float(np.atleast_1d(ad.wheel_load_n)[i]),
            Sensed(float(self._estimated_nm[i]), self.encoders[i].measured_rad_s),
            self.step_index,
            float(self.batch.distance_m[i]),
            ad.segment,
            train_force_n=float(self._forces_n.sum()),
        )


def load_vehicle(name_or_path: str | Path) -> VehicleParameters:
    """A vehicle file by name (``data/vehicles/<name>.yaml``) or path.

    Raises
    ------
    ParameterError
        No such file, not YAML, a wrong ``schema_version``, an unknown or missing field, an unknown
        drive-train, or a value :class:`VehicleParameters` refuses; the message names the file and the field.
    """
    path, raw = read_named_yaml(name_or_path, VEHICLE_DIR, "vehicle file")
    where = str(path)
    if not isinstance(raw, dict):
        raise ParameterError(f"{where}: expected a mapping, got {type(raw).__name__}")
    data = dict(raw)
    if data.pop("schema_version", None) != VEHICLE_SCHEMA_VERSION:
        raise ParameterError(f"{where}: schema_version must be {VEHICLE_SCHEMA_VERSION}")
    for key in ("description", "reference"):
        data.pop(key, None)
    try:
        data["control"] = AxleControl(data.get("control"))
    except ValueError as exc:
        choices = ", ".join(c.value for c in AxleControl)
        raise ParameterError(f"{where}: control must be one of {choices}, got {data.get('control')!r}") from exc
    drives = data.get("drivetrains")
    if isinstance(drives, str):
        drives = [drives] * int(data.get("n_axles", 0) or 0)
    if not isinstance(drives, list):
        raise ParameterError(f"{where}: drivetrains must be a name or a list of names, got {drives!r}")
    for d in drives:
        if not is_path(str(d)) and d not in DRIVETRAIN_NAMES:
            raise ParameterError(f"{where}: drivetrains names {d!r}, not one of {', '.join(DRIVETRAIN_NAMES)}")
    data["drivetrains"] = tuple(str(d) for d in drives)
    groups = data.get("groups")
    if not isinstance(groups, list) or not all(isinstance(g, list) for g in groups):
        raise ParameterError(f"{where}: groups must be a list of lists of axle numbers, got {groups!r}")
    data["groups"] = tuple(tuple(g) for g in groups)
    data.setdefault("name", path.stem)
    vehicle: VehicleParameters = dataclass_from_mapping(VehicleParameters, data, where)
    return vehicle
