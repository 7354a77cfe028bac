"""The controller's design stage: what one drive-train series gives every core (seed Fig. 9.3, green).

:func:`controller_design` (cached per process) reduces the series to the design model, takes the scheme's
stored tuning and runtime form from its registry entry (:data:`traction_controller.schemes.REGISTRY`) and
calibrates the front end's gradient mapping on that form's linear controller; :func:`build_core` makes a
:class:`~traction_controller.core.TractionControllerCore` from it. :func:`design_model_at_wear` re-derives the
design model at an estimated wear state (``estimator/reduced_model``), rounded to :data:`WEAR_GRID`.
"""

from __future__ import annotations

import functools
import math
from typing import Any, NamedTuple

from traction_contract.errors import ParameterError
from traction_controller.core import CoreParameters, TractionControllerCore
from traction_controller.linear_analysis import DiscreteController
from traction_controller.modal_state import ModalStateDesign
from traction_controller.observer_absorber import (
    ObserverAbsorberTuning,
)
from traction_controller.passive import (
    GradientMapping,
    calibrate_mapping,
)
from traction_controller.schemes import REGISTRY, Scheme
from traction_controller.speed import PIParameters
from traction_controller.virtual_filters import VirtualFilterTuning
from traction_estimator.reduced_model import ThreeInertiaModel
from traction_plant.drivetrain import DriveTrainParameters


def standard_mapping(drivetrain_params: object, pi: PIParameters | None = None) -> GradientMapping:
    """The front end's mapping for the PI schemes on a full drive-train (design stage)."""
    p = PIParameters() if pi is None else pi
    ctrl: DiscreteController = p.linear()
    return calibrate_mapping(drivetrain_params, ctrl)  # type: ignore[arg-type]


class ControllerDesign(NamedTuple):
    """What :func:`controller_design` returns: the arguments of :class:`TractionControllerCore` after its parameters."""

    model: ThreeInertiaModel
    mapping: GradientMapping
    modal_design: ModalStateDesign | None = None
    absorber_tuning: ObserverAbsorberTuning | None = None
    filter_tuning: VirtualFilterTuning | None = None


@functools.lru_cache(maxsize=16)
def controller_design(scheme: Scheme, pi: PIParameters, drivetrain: str) -> ControllerDesign:
    """The design stage for one drive-train series: reduced model, front-end mapping and the scheme's tuning.

    The scheme's stored tuning and the form it faces an event in come from its registry entry
    (:data:`traction_controller.schemes.REGISTRY`); the front end's mapping is calibrated on that form's linear
    controller (:func:`~traction_controller.passive.calibrate_mapping`). Cached per process (a campaign builds
    one core per event from it).
    """
    from traction_controller.passive import calibrate_mapping
    from traction_controller.tuning import design_model_for
    from traction_plant.params_io import load_drivetrain

    entry = REGISTRY[scheme]
    params = load_drivetrain(drivetrain)
    model = design_model_for(params)
    tunings = entry.tune(params, model, pi)
    mapping = calibrate_mapping(params, entry.build(tunings, model, pi).linear())
    return ControllerDesign(model, mapping, tunings.modal_design, tunings.absorber_tuning, tunings.filter_tuning)


#: Grid of the wear estimates the controller re-derives its design model on (below their estimation accuracy:
#: r_w' 0.3 %, c_r' 3-6 %), so that repeated estimates hit the design-model cache.
WEAR_GRID = (1e-3, 1e-2)


#: How far outside the valid wear range an estimate is still taken as the range's end, per ratio
#: ``(r_w', c_r')``: the estimator's stated error (``r_w'`` 0.3 %; ``c_r'`` up to 6 % of the new-condition 1.0,
#: ``tests/estimator``: ``fig8_1`` estimates 0.943 for a new drive); beyond, the model is refused.
WEAR_SLACK = (0.02, 0.08)


def wear_parameters(drivetrain: str, wheel_radius_ratio: float, rubber_stiffness_ratio: float) -> DriveTrainParameters:
    """The drive-train series at an estimated wear state, rounded to :data:`WEAR_GRID` (cheap; validates).

    An estimate within :data:`WEAR_SLACK` outside the valid range is taken as the range's end.

    Raises
    ------
    ParameterError
        A wear ratio further outside the drive-train's valid range, or not finite.
    """
    from traction_plant.drivetrain import RUBBER_STIFFNESS_RATIO_RANGE, WHEEL_RADIUS_RATIO_RANGE
    from traction_plant.params_io import load_drivetrain

    ratios = []
    for name, value, step, (lo, hi), slack in (
        ("wheel_radius_ratio", wheel_radius_ratio, WEAR_GRID[0], WHEEL_RADIUS_RATIO_RANGE, WEAR_SLACK[0]),
        ("rubber_stiffness_ratio", rubber_stiffness_ratio, WEAR_GRID[1], RUBBER_STIFFNESS_RATIO_RANGE, WEAR_SLACK[1]),
    ):
        if not math.isfinite(value):
            raise ParameterError(f"{name} = {value!r} is not finite")
        # an estimate just outside the valid range is estimation noise: the range's end
        v = min(max(value, lo), hi) if lo - slack <= value <= hi + slack else value
        ratios.append(round(round(v / step) * step, 6))
    return load_drivetrain(drivetrain).with_wear(*ratios)


def design_model_at_wear(
    drivetrain: str, wheel_radius_ratio: float, rubber_stiffness_ratio: float
) -> ThreeInertiaModel:
    """The controller's reduced model of ``drivetrain`` at an estimated wear state (``estimator/reduced_model``).

    The estimator's five parameters are those of its *estimation* model (Sec. 4.4, Eq. 4.41-4.56: ``J_s = J1``
    and its fine-tuned ``phi33``): the same ``omega2``, ``omega3`` and ``J_t`` as the controller's design
    reduction (the modal approximation of :func:`traction_controller.tuning.design_model_for`) but other mode
    shapes (curved-tooth drive: ``J3`` 46.8 against 126 kg*m^2). The absorber's tuning is made on the latter;
    re-tuned on the former it lost its damping (Fig. 3.6 cycle, curved-tooth, virtual absorber: the peak on
    curve III rose from 11 to 48 kN*m, with passive T_r reductions). So the controller takes the *wear
    estimate* from the message and reduces the full model of its own series at that state
    (:func:`wear_parameters`: rounded to :data:`WEAR_GRID`, ``r_w'`` to 0.001, ``c_r'`` to 0.01; a new state
    costs about 1 s of design stage, a repeated one is cached).

    Raises
    ------
    ParameterError
        A wear ratio outside the drive-train's valid range, or not finite.
    """
    from traction_controller.tuning import design_model_for

    return design_model_for(wear_parameters(drivetrain, wheel_radius_ratio, rubber_stiffness_ratio))


def build_core(scheme: Scheme, pi: PIParameters, drivetrain: str, **extra: Any) -> TractionControllerCore:
    """A fresh :class:`TractionControllerCore` for ``scheme`` on ``drivetrain`` (``extra``: CoreParameters fields)."""
    return TractionControllerCore(CoreParameters(scheme, pi, **extra), *controller_design(scheme, pi, drivetrain))
