"""Scenario files: what one ``traction run`` simulates (drive-train, wear, adhesion, driver, controller).

Scenarios live in ``traction_bringup/scenarios/*.yaml`` (listed by ``traction
scenarios``) or anywhere as a path. Each cites the seed figure it reproduces.
Unknown keys and bad values are refused with the file, the key and the reason.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from traction_contract.errors import ParameterError, ScenarioError
from traction_controller.speed import SlipReference
from traction_plant.config import plant_config_from_parameters
from traction_plant.params_io import read_named_yaml
from traction_runtime.validation import require_positive

TOP_KEYS = {
    "name",
    "figure",
    "description",
    "drivetrain",
    "wheel_radius_ratio",
    "rubber_stiffness_ratio",
    "mechanical_absorber_ratio",
    "adhesion",
    "driver",
    "controller",
    "duration_s",
    "seed",
    "sensor",
    "train",
    "estimator",
    "sweep",
    "vehicle",
}
#: a scenario's ``vehicle:`` section (a locomotive: the vehicle node's parameters)
VEHICLE_KEYS = {"name", "gradient_improvement_s_m_per_axle", "load_shift", "axle_conditions"}
#: keys a scenario's ``sweep:`` may vary (one run per value)
SWEEP_KEYS = {"wheel_radius_ratio", "rubber_stiffness_ratio"}
ADHESION_KEYS = {
    "conditions",
    "starts",
    "trigger",
    "fluctuation_std",
    "fluctuation_time_constant_s",
    "direct_gradient_offset_s_m",
}
#: scenario key -> estimator node parameter
ESTIMATOR_KEYS = {
    "identification_interval_s": "identification.interval_s",
    "identification_window_s": "identification.window_s",
    "vibration_threshold_nm": "identification.vibration_threshold_nm",
}
DRIVER_KEYS = {"slip_reference", "tractive_effort_kn"}
CONTROLLER_KEYS = {
    "scheme",
    "kp_nms_per_rad",
    "tn_s",
    "anti_windup",
    "delta1_1_s",
    "kappa_start_s",
    "kappa_ramp_s",
    "passive_coupling",
    "max_amplitude_nm",
    "torque_limit_nm",
}
SENSOR_KEYS = {"encoder_counts_per_rev", "speed_noise_std_rad_s", "torque_noise_std_nm"}
TRAIN_KEYS = {"locomotive_mass_kg", "train_mass_kg", "n_axles", "initial_speed_m_s"}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: flat plant and controller parameters plus its metadata."""

    name: str
    figure: str
    description: str
    path: Path
    duration_s: float
    plant_parameters: dict[str, Any]
    controller_parameters: dict[str, Any]
    estimator_parameters: dict[str, Any] = field(default_factory=dict)
    sweep: tuple[tuple[str, float], ...] = ()
    #: a locomotive's scenario: the vehicle node's own parameters (``vehicle``, ``rail...``, ``load_shift``)
    vehicle_parameters: dict[str, Any] = field(default_factory=dict)
    #: the vehicle's driven axles (0: a scenario of one axle)
    n_axles: int = 0
    #: under group axle control the number of inverter groups, each commanded from ``/group<g>`` (0: individual)
    n_groups: int = 0

    def variants(self) -> list[Scenario]:
        """One scenario per value of ``sweep`` (named ``<name>-<key>-<value>``); ``[self]`` without a sweep."""
        out = []
        for key, value in self.sweep:
            plant = {**self.plant_parameters, key: value}
            out.append(dataclasses.replace(self, name=f"{self.name}-{key}-{value:g}", plant_parameters=plant, sweep=()))
        return out or [self]


def scenario_dir() -> Path:
    """The folder of the shipped scenarios."""
    return Path(str(resources.files("traction_bringup") / "scenarios"))


def list_scenarios() -> list[tuple[str, str, str]]:
    """``(name, figure, description)`` of every shipped scenario."""
    out = []
    for path in sorted(scenario_dir().glob("*.yaml")):
        data = yaml.safe_load(path.read_text())
        out.append((path.stem, str(data.get("figure", "")), str(data.get("description", ""))))
    return out


def _section(where: str, data: dict[str, Any], key: str, allowed: set[str]) -> dict[str, Any]:
    sec = data.get(key, {}) or {}
    if not isinstance(sec, dict):
        raise ScenarioError(f"{where}: {key} must be a mapping, got {type(sec).__name__}")
    unknown = sorted(set(sec) - allowed)
    if unknown:
        raise ScenarioError(
            f"{where}: unknown key(s) {key}.{', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}"
        )
    return sec


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario by name or path."""
    path, data = read_named_yaml(name_or_path, scenario_dir(), "scenario", ScenarioError)
    where = str(path)
    if not isinstance(data, dict):
        raise ScenarioError(f"{where}: a scenario is a mapping, got {type(data).__name__}")
    unknown = sorted(set(data) - TOP_KEYS)
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(TOP_KEYS))}")
    for req in ("name", "figure", "duration_s", "driver"):
        if req not in data:
            raise ScenarioError(f"{where}: missing key {req!r}")
    duration = data["duration_s"]
    if isinstance(duration, bool) or not isinstance(duration, int | float) or not 0 < duration <= 3600:
        raise ScenarioError(f"{where}: duration_s must be in (0, 3600] s, got {duration!r}")
    adhesion = _section(where, data, "adhesion", ADHESION_KEYS)
    driver = _section(where, data, "driver", DRIVER_KEYS)
    ctrl = _section(where, data, "controller", CONTROLLER_KEYS)
    sensor = _section(where, data, "sensor", SENSOR_KEYS)
    train = _section(where, data, "train", TRAIN_KEYS)
    plant: dict[str, Any] = {"duration_s": float(duration), "seed": int(data.get("seed", 0))}
    for key in (
        "drivetrain",
        "wheel_radius_ratio",
        "rubber_stiffness_ratio",
        "mechanical_absorber_ratio",
    ):
        if key in data:
            plant[key] = data[key]
    plant.update({f"adhesion.{k}": v for k, v in adhesion.items()})
    plant.update({f"sensor.{k}": v for k, v in sensor.items()})
    plant.update({f"train.{k}": v for k, v in train.items()})
    if "adhesion.starts" in plant:
        plant["adhesion.starts"] = [float(x) for x in plant["adhesion.starts"]]
    vehicle, n_axles, n_groups = _vehicle(where, data, plant) if "vehicle" in data else ({}, 0, 0)
    try:
        cfg, _ = plant_config_from_parameters(plant)  # validates every value, names the parameter
        ref = SlipReference.from_points(driver.get("slip_reference", []))
    except ParameterError as exc:
        raise ScenarioError(f"{where}: {exc}") from exc
    demand = _traction_demand(where, driver, ctrl, cfg, n_axles or cfg.train.n_axles)
    from traction_controller import schemes  # the registry's names (it imports the controllers)

    scheme = ctrl.get("scheme", "standard_pi")
    try:
        schemes.lookup(str(scheme), runtime=True)
    except ParameterError as exc:
        raise ScenarioError(f"{where}: controller.{exc}") from exc
    est = _section(where, data, "estimator", set(ESTIMATOR_KEYS))
    estimator: dict[str, Any] = {}
    for key, value in est.items():
        try:
            estimator[ESTIMATOR_KEYS[key]] = require_positive(f"estimator.{key}", value, allow_zero=True)
        except ParameterError as exc:
            raise ScenarioError(f"{where}: {exc}") from exc
    sweep: list[tuple[str, float]] = []
    if "sweep" in data:
        sw = data["sweep"]
        if not isinstance(sw, dict) or len(sw) != 1:
            raise ScenarioError(f"{where}: sweep must map one of {', '.join(sorted(SWEEP_KEYS))} to a list of values")
        ((key, values),) = sw.items()
        if key not in SWEEP_KEYS:
            raise ScenarioError(f"{where}: sweep.{key} cannot be swept; allowed: {', '.join(sorted(SWEEP_KEYS))}")
        if not isinstance(values, list) or not values:
            raise ScenarioError(f"{where}: sweep.{key} must be a non-empty list, got {values!r}")
        for v in values:
            try:
                plant_config_from_parameters({**plant, key: v})
            except ParameterError as exc:
                raise ScenarioError(f"{where}: sweep.{key} value {v!r}: {exc}") from exc
            sweep.append((key, float(v)))
    controller = {k: v for k, v in ctrl.items()}
    controller["drivetrain"] = str(plant.get("drivetrain", "branched"))
    controller["slip_reference.times_s"] = list(ref.times_s)
    controller["slip_reference.slips_m_s"] = list(ref.slips_m_s)
    if demand is not None:
        controller["traction_demand.times_s"], controller["traction_demand.fractions"] = demand
    # the simulated drive's lockstep owns the timing (a stall of the loaded machine is no lost drive, and the
    # feedback ends with the run); a scenario may still set it
    controller.setdefault("feedback_timeout_s", 0.0)
    return Scenario(
        name=str(data["name"]),
        figure=str(data["figure"]),
        description=str(data.get("description", "")),
        path=path,
        duration_s=float(duration),
        plant_parameters=plant,
        controller_parameters=controller,
        estimator_parameters=estimator,
        sweep=tuple(sweep),
        vehicle_parameters=vehicle,
        n_axles=n_axles,
        n_groups=n_groups,
    )


def _traction_demand(
    where: str, driver: dict[str, Any], ctrl: dict[str, Any], cfg: Any, n_axles: int
) -> tuple[list[float], list[float]] | None:
    """``driver.tractive_effort_kn`` (``[[t_s, F_kN], ...]``: the locomotive's tractive effort at the rail,
    shared equally by its ``n_axles`` axles) as each controller's traction demand: the fraction
    ``F r_w / (n_axles i_g T_max)`` of its reference-torque limit ``T_max`` (``controller.torque_limit_nm``),
    the drive-train's losses neglected. ``None`` without one; a demand above ``T_max`` is refused."""
    if "tractive_effort_kn" not in driver:
        return None
    from traction_controller.session import PARAMETERS
    from traction_controller.speed import TractionDemand
    from traction_plant.drivetrain import DriveTrain

    points = driver["tractive_effort_kn"]
    try:
        times = [float(p[0]) for p in points]
        forces_kn = [float(p[1]) for p in points]
    except (TypeError, IndexError, ValueError):
        raise ScenarioError(f"{where}: driver.tractive_effort_kn must be [time_s, kN] pairs, got {points!r}") from None
    limit = ctrl.get("torque_limit_nm", PARAMETERS["torque_limit_nm"][0])
    if isinstance(limit, bool) or not isinstance(limit, int | float) or not 1.0 <= limit <= 1e6:
        raise ScenarioError(f"{where}: controller.torque_limit_nm must be a number in [1, 1e6] N*m, got {limit!r}")
    per_kn = 1e3 * cfg.drivetrain.wheel_radius_m / (n_axles * DriveTrain(cfg.drivetrain).gear_ratio())
    for f in forces_kn:
        if not (math.isfinite(f) and f >= 0.0):
            raise ScenarioError(f"{where}: driver.tractive_effort_kn must be >= 0 kN, got {f!r}")
        if f * per_kn > limit:
            raise ScenarioError(
                f"{where}: driver.tractive_effort_kn {f:g} kN needs {f * per_kn:.0f} N*m per axle at the motor "
                f"({n_axles} axles), above controller.torque_limit_nm {limit:g}"
            )
    try:
        demand = TractionDemand(tuple(times), tuple(f * per_kn / limit for f in forces_kn))
    except ParameterError as exc:
        raise ScenarioError(f"{where}: driver.tractive_effort_kn: {exc}") from exc
    return list(demand.times_s), list(demand.fractions)


def _vehicle(where: str, data: dict[str, Any], plant: dict[str, Any]) -> tuple[dict[str, Any], int, int]:
    """The ``vehicle:`` section checked (the file loads, the rail is in range), its drive-train set as the
    scenario's (a different ``drivetrain:`` is refused); the vehicle node's parameters, ``n_axles`` and the
    inverter groups under group control (0 under individual control)."""
    from traction_plant.vehicle import AxleControl, RailConditions, load_vehicle

    sec = _section(where, data, "vehicle", VEHICLE_KEYS)
    if "name" not in sec:
        raise ScenarioError(f"{where}: vehicle.name is missing (a vehicle file: bobo_eurosprinter, ...)")
    conditions = sec.get("axle_conditions", {}) or {}
    if not isinstance(conditions, dict):
        raise ScenarioError(
            f"{where}: vehicle.axle_conditions must map axle numbers to conditions (3: II), got {conditions!r}"
        )
    try:
        v = load_vehicle(str(sec["name"]))
        rail = RailConditions(
            sec.get("gradient_improvement_s_m_per_axle", RailConditions().gradient_improvement_s_m_per_axle),
            tuple((axle, str(cond)) for axle, cond in conditions.items()),
        )
        rail.check_axles(v.n_axles, v.name)
    except ParameterError as exc:
        raise ScenarioError(f"{where}: vehicle: {exc}") from exc
    load_shift = sec.get("load_shift", True)
    if not isinstance(load_shift, bool):
        raise ScenarioError(f"{where}: vehicle.load_shift must be true or false, got {load_shift!r}")
    if plant.setdefault("drivetrain", v.drivetrains[0]) != v.drivetrains[0]:
        raise ScenarioError(
            f"{where}: drivetrain {plant['drivetrain']!r} is not the vehicle's ({v.name}: {v.drivetrains[0]}); "
            "leave drivetrain out of a vehicle's scenario"
        )
    for key in ("train.n_axles", "train.locomotive_mass_kg"):
        if key in plant:
            raise ScenarioError(f"{where}: {key} comes from the vehicle file ({v.name}); leave it out")
    params = {
        "vehicle": str(sec["name"]),
        "rail.gradient_improvement_s_m_per_axle": rail.gradient_improvement_s_m_per_axle,
        "rail.axle_conditions": ", ".join(f"{axle}={cond}" for axle, cond in rail.axle_conditions),
        "load_shift": load_shift,
    }
    return params, v.n_axles, len(v.groups) if v.control is AxleControl.GROUP else 0
