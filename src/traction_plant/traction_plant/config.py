"""Flat parameter sets (ROS parameters, YAML files) to a validated :class:`PlantConfig`.

The plant node declares exactly the keys of :data:`PLANT_PARAMETER_DEFAULTS`
(dotted names, as ROS 2 parameter files nest them). Every value is checked
here, so a bad value is refused with the parameter's name and the value,
whether it comes from a YAML file, the command line or a test.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum
from typing import Any

from traction_contract.errors import ParameterError
from traction_plant.adhesion import AdhesionCondition, AdhesionCurve
from traction_plant.components import (
    ActuatorParameters,
    AdhesionProfile,
    AdhesionSegment,
    SegmentTrigger,
    SensorParameters,
    TrainParameters,
)
from traction_plant.drivetrain import with_mechanical_absorber
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import PlantConfig


class PlantMode(Enum):
    """How the plant node paces itself (docs/design.md, *Lockstep and real time*)."""

    LOCKSTEP = "lockstep"
    REALTIME = "realtime"


#: Every plant parameter with its default (types matter: ROS declares them from these).
PLANT_PARAMETER_DEFAULTS: dict[str, Any] = {
    "drivetrain": "branched",
    "wheel_radius_ratio": 1.0,
    "rubber_stiffness_ratio": 1.0,
    "mechanical_absorber_ratio": 0.0,
    "adhesion.conditions": ["III"],
    "adhesion.starts": [0.0],
    "adhesion.trigger": "time",
    "adhesion.fluctuation_std": 0.0,
    "adhesion.fluctuation_time_constant_s": 0.05,
    "adhesion.direct_gradient_offset_s_m": 0.0,
    "train.locomotive_mass_kg": 86_000.0,
    "train.train_mass_kg": 1_500_000.0,
    "train.n_axles": 4,
    "train.initial_speed_m_s": 5.0,
    "actuator.bandwidth_hz": 200.0,
    "actuator.damping": 0.7,
    "actuator.dead_time_s": 0.25e-3,
    "actuator.torque_limit_nm": 10_000.0,
    "sensor.encoder_counts_per_rev": 8192,
    "sensor.speed_noise_std_rad_s": 0.02,
    "sensor.torque_noise_std_nm": 0.0,
    "dt_s": 1e-3,
    "substeps": 8,
    "seed": 0,
    "mode": "lockstep",
    "duration_s": 0.0,
    "lockstep.timeout_s": 5.0,
    "lockstep.start_timeout_s": 30.0,
    "lockstep.wait_for_state_subscribers": 0,
    "lockstep.start_delay_s": 0.3,
    "lockstep.discovery_settle_s": 3.0,
    "lockstep.min_subscribers": [0, 1, 0, 0],
    "watchdog.timeout_s": 0.01,
    "watchdog.ramp_nm_per_s": 50_000.0,
    "watchdog.start_grace_s": 3.0,
}


#: One-line description of every plant parameter (shown by ROS parameter introspection).
PLANT_PARAMETER_DESCRIPTIONS: dict[str, str] = {
    "drivetrain": "drive-train name (branched, unbranched_rubber, unbranched_curved_tooth, "
    "axle_hung) or a YAML parameter file",
    "wheel_radius_ratio": "wheel wear r_w' = r_w / r_w,new in [0.8, 1] (Eq. 4.37)",
    "rubber_stiffness_ratio": "rubber ageing c_r' = c_r / c_r,new in [1, 4] (Eq. 4.36)",
    "mechanical_absorber_ratio": "> 0 adds a tuned absorber at the indirect wheel (Fig. 6.10)",
    "adhesion.conditions": (
        "adhesion curve per segment: dry, I, II, III (Fig. 3.2) or gradient:G (falling branch with "
        "dmu/dDv = G s/m at 0.75 m/s)"
    ),
    "adhesion.starts": "segment starts, s or m (see adhesion.trigger)",
    "adhesion.trigger": "time or distance",
    "adhesion.fluctuation_std": "relative std of the adhesion-force noise (OU process)",
    "adhesion.fluctuation_time_constant_s": "correlation time of that noise, s",
    "adhesion.direct_gradient_offset_s_m": "falling-gradient offset, direct-driven wheel, s/m",
    "train.locomotive_mass_kg": "m_l: sets the wheel load (Eq. 2.14)",
    "train.train_mass_kg": "m_t: whole train (Eq. 2.16)",
    "train.n_axles": "n_a: driven axles",
    "train.initial_speed_m_s": "train speed at t = 0, wheels rolling",
    "actuator.bandwidth_hz": "torque-control bandwidth of Eq. 2.2",
    "actuator.damping": "damping of the second-order lag of Eq. 2.2",
    "actuator.dead_time_s": "inverter dead time t_d (multiple of dt_s / substeps)",
    "actuator.torque_limit_nm": "limit of the reference torque at the motor",
    "sensor.encoder_counts_per_rev": "encoder counts per revolution after quadrature (0: ideal)",
    "sensor.speed_noise_std_rad_s": "white noise on the measured motor speed",
    "sensor.torque_noise_std_nm": "white noise on the estimated torque T~e",
    "dt_s": "control period",
    "substeps": "integrator substeps per control period",
    "seed": "seed of all noise sources",
    "mode": "lockstep or realtime",
    "duration_s": "stop after this simulated time (0: run until stopped)",
    "lockstep.timeout_s": "stop with an error when no command arrives within this time",
    "lockstep.start_timeout_s": "stop with an error when no controller appears within this time",
    "lockstep.wait_for_state_subscribers": "start when this many subscribers are on plant/state",
    "lockstep.start_delay_s": "wait this long once everything is matched (DDS discovery settles)",
    "lockstep.discovery_settle_s": "start no earlier than this after the node came up: the domain's other "
    "/clock publishers are discovered (about 0.6 s after a participant appears on a quiet machine, "
    "over 1.5 s beside a real-time run)",
    "lockstep.min_subscribers": "matched subscribers to wait for on /clock, drive/feedback, vehicle/speed, plant/state",
    "watchdog.timeout_s": "real time: commands older than this trip the watchdog",
    "watchdog.ramp_nm_per_s": "real time: torque ramp to zero after a watchdog trip",
    "watchdog.start_grace_s": "real time: no command this long after the first period, or after a command "
    "publisher matched if later, is a fault (no command source)",
}


@dataclass(frozen=True)
class PlantNodeSettings:
    """The node-level settings that are not part of the physics."""

    mode: PlantMode
    duration_s: float
    lockstep_timeout_s: float
    start_timeout_s: float
    wait_for_state_subscribers: int
    start_delay_s: float
    discovery_settle_s: float
    min_subscribers: tuple[int, int, int, int]
    watchdog_timeout_s: float
    watchdog_ramp_nm_per_s: float
    watchdog_start_grace_s: float = 3.0


#: the inclusive range of every numeric plant parameter (validated here, declared as the ROS parameter range)
PLANT_PARAMETER_RANGES: dict[str, tuple[float, float]] = {
    "wheel_radius_ratio": (0.8, 1.0),
    "rubber_stiffness_ratio": (1.0, 4.0),
    "mechanical_absorber_ratio": (0.0, 1.0),
    "adhesion.direct_gradient_offset_s_m": (-0.1, 0.1),
    "adhesion.fluctuation_std": (0, 0.5),
    "adhesion.fluctuation_time_constant_s": (1e-4, 10.0),
    "train.locomotive_mass_kg": (1e3, 1e6),
    "train.train_mass_kg": (1e3, 1e8),
    "train.n_axles": (1, 12),
    "actuator.bandwidth_hz": (1.0, 5000.0),
    "actuator.damping": (0.1, 5.0),
    "actuator.dead_time_s": (0.0, 0.05),
    "actuator.torque_limit_nm": (1.0, 1e6),
    "sensor.encoder_counts_per_rev": (0, 10**7),
    "sensor.speed_noise_std_rad_s": (0.0, 100.0),
    "sensor.torque_noise_std_nm": (0.0, 1e5),
    "dt_s": (1e-5, 0.1),
    "substeps": (1, 1000),
    "seed": (0, 2**31 - 1),
    "train.initial_speed_m_s": (0.0, 100.0),
    "duration_s": (0.0, 1e7),
    "lockstep.timeout_s": (1e-3, 3600.0),
    "lockstep.start_timeout_s": (0.1, 3600.0),
    "lockstep.wait_for_state_subscribers": (0, 100),
    "lockstep.start_delay_s": (0.0, 60.0),
    "lockstep.discovery_settle_s": (0.0, 60.0),
    "watchdog.timeout_s": (1e-4, 10.0),
    "watchdog.ramp_nm_per_s": (1.0, 1e8),
    "watchdog.start_grace_s": (0.1, 3600.0),
}


def _get(params: Mapping[str, Any], key: str) -> Any:
    unknown = sorted(set(params) - set(PLANT_PARAMETER_DEFAULTS))
    if unknown:
        raise ParameterError(f"unknown plant parameter(s): {', '.join(unknown)}")
    return params.get(key, PLANT_PARAMETER_DEFAULTS[key])


def _num(params: Mapping[str, Any], key: str) -> float:
    lo, hi = PLANT_PARAMETER_RANGES[key]
    value = _get(params, key)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(f"parameter {key} must be a number, got {value!r}")
    value = float(value)
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ParameterError(f"parameter {key} must be in [{lo}, {hi}], got {value!r}")
    return value


def _int(params: Mapping[str, Any], key: str) -> int:
    lo, hi = (int(x) for x in PLANT_PARAMETER_RANGES[key])
    value = _get(params, key)
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ParameterError(f"parameter {key} must be an integer in [{lo}, {hi}], got {value!r}")
    return int(value)


def _wrap(key: str, exc: ParameterError) -> ParameterError:
    return ParameterError(f"parameter {key}: {exc}")


def _min_subscribers(params: Mapping[str, Any]) -> tuple[int, int, int, int]:
    value = _get(params, "lockstep.min_subscribers")
    if (
        not isinstance(value, list | tuple)
        or len(value) != 4
        or not all(isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 100 for v in value)
    ):
        raise ParameterError(
            f"parameter lockstep.min_subscribers must be 4 integers in [0, 100] (/clock, drive/feedback, "
            f"vehicle/speed, plant/state), got {value!r}"
        )
    return (int(value[0]), int(value[1]), int(value[2]), int(value[3]))


def plant_config_from_parameters(
    params: Mapping[str, Any],
) -> tuple[PlantConfig, PlantNodeSettings]:
    """Build and validate the plant's configuration from flat parameters."""
    try:
        drive = load_drivetrain(
            str(_get(params, "drivetrain")),
            _num(params, "wheel_radius_ratio"),
            _num(params, "rubber_stiffness_ratio"),
        )
    except ParameterError as exc:
        raise _wrap("drivetrain", exc) from exc
    absorber = _num(params, "mechanical_absorber_ratio")
    if absorber > 0:
        drive = with_mechanical_absorber(drive, absorber)
    conds = _get(params, "adhesion.conditions")
    starts = _get(params, "adhesion.starts")
    if not isinstance(conds, list | tuple) or not conds:
        raise ParameterError(f"parameter adhesion.conditions must be a non-empty list, got {conds!r}")
    if not isinstance(starts, list | tuple) or len(starts) != len(conds):
        raise ParameterError(
            f"parameter adhesion.starts must list one start per condition ({len(conds)}), got {starts!r}"
        )
    trig_text = str(_get(params, "adhesion.trigger"))
    try:
        trigger = SegmentTrigger(trig_text)
    except ValueError:
        raise ParameterError(f"parameter adhesion.trigger must be 'time' or 'distance', got {trig_text!r}") from None
    offset = _num(params, "adhesion.direct_gradient_offset_s_m")
    segments = []
    for i, (text, start) in enumerate(zip(conds, starts, strict=True)):
        try:
            if str(text).strip().lower().startswith("gradient:"):  # a falling branch given by its gradient
                g = float(str(text).split(":", 1)[1])
                cond = AdhesionCondition.CUSTOM
                curve = AdhesionCurve.from_falling_gradient(g)
                direct = AdhesionCurve.from_falling_gradient(g + offset) if offset != 0.0 else curve
            else:
                cond = AdhesionCondition.parse(str(text))
                curve = AdhesionCurve.for_condition(cond)
                direct = curve
            if offset != 0.0 and cond not in (AdhesionCondition.DRY, AdhesionCondition.CUSTOM):
                from traction_plant.adhesion import SEED_GRADIENTS_S_M

                direct = AdhesionCurve.from_falling_gradient(SEED_GRADIENTS_S_M[cond] + offset)
            segments.append(AdhesionSegment(float(start), direct, curve, cond))
        except (ParameterError, TypeError, ValueError) as exc:
            raise ParameterError(f"parameter adhesion.conditions[{i}] = {text!r}: {exc}") from exc
    try:
        adhesion = AdhesionProfile(
            tuple(segments),
            trigger,
            _num(params, "adhesion.fluctuation_std"),
            _num(params, "adhesion.fluctuation_time_constant_s"),
        )
        train = TrainParameters(
            locomotive_mass_kg=_num(params, "train.locomotive_mass_kg"),
            train_mass_kg=_num(params, "train.train_mass_kg"),
            n_axles=_int(params, "train.n_axles"),
        )
        actuator = ActuatorParameters(
            bandwidth_hz=_num(params, "actuator.bandwidth_hz"),
            damping=_num(params, "actuator.damping"),
            dead_time_s=_num(params, "actuator.dead_time_s"),
            torque_limit_nm=_num(params, "actuator.torque_limit_nm"),
        )
        sensor = SensorParameters(
            encoder_counts_per_rev=_int(params, "sensor.encoder_counts_per_rev"),
            speed_noise_std_rad_s=_num(params, "sensor.speed_noise_std_rad_s"),
            torque_noise_std_nm=_num(params, "sensor.torque_noise_std_nm"),
        )
        cfg = PlantConfig(
            drivetrain=drive,
            actuator=actuator,
            sensor=sensor,
            train=train,
            adhesion=adhesion,
            dt_s=_num(params, "dt_s"),
            substeps=_int(params, "substeps"),
            seed=_int(params, "seed"),
            initial_speed_m_s=_num(params, "train.initial_speed_m_s"),
        )
    except ParameterError as exc:
        if str(exc).startswith("parameter "):
            raise
        raise ParameterError(f"plant parameters: {exc}") from exc
    mode_text = str(_get(params, "mode"))
    try:
        mode = PlantMode(mode_text)
    except ValueError:
        raise ParameterError(f"parameter mode must be 'lockstep' or 'realtime', got {mode_text!r}") from None
    settings = PlantNodeSettings(
        mode=mode,
        duration_s=_num(params, "duration_s"),
        lockstep_timeout_s=_num(params, "lockstep.timeout_s"),
        start_timeout_s=_num(params, "lockstep.start_timeout_s"),
        wait_for_state_subscribers=_int(params, "lockstep.wait_for_state_subscribers"),
        start_delay_s=_num(params, "lockstep.start_delay_s"),
        discovery_settle_s=_num(params, "lockstep.discovery_settle_s"),
        min_subscribers=_min_subscribers(params),
        watchdog_timeout_s=_num(params, "watchdog.timeout_s"),
        watchdog_ramp_nm_per_s=_num(params, "watchdog.ramp_nm_per_s"),
        watchdog_start_grace_s=_num(params, "watchdog.start_grace_s"),
    )
    return cfg, settings
