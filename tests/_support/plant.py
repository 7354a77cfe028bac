"""Plant configurations the tests share."""

from __future__ import annotations

import dataclasses

from traction_plant.adhesion import AdhesionCondition
from traction_plant.components import AdhesionProfile, SensorParameters
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import PlantConfig


def plant_config(
    condition: AdhesionCondition = AdhesionCondition.CURVE_III,
    sensor: SensorParameters | None = None,
) -> PlantConfig:
    """The branched drive on one adhesion condition (curve III by default), optionally another sensor."""
    cfg = PlantConfig(load_drivetrain("branched"), adhesion=AdhesionProfile.constant(condition))
    return cfg if sensor is None else dataclasses.replace(cfg, sensor=sensor)
