"""The one registry of the controller schemes (Tab. 6.5, Sec. 6.1-6.5), and the :class:`Controller` protocol.

Every place that names a scheme reads :data:`REGISTRY`: the controller node's ``scheme`` parameter and its
``controller/status`` code, the scenario loader, ``traction damping-limit``, the watch, the campaign's
columns (Tab. 8.1) and the benchmarks. A scheme is one :class:`SchemeEntry`:

* its name (:class:`Scheme`) and the aliases the node accepts;
* its ``ControllerStatus.SCHEME_*`` constant and code (``None``: an analysis-only scheme, which the node and
  the scenario loader refuse with the reason);
* its tuning (:attr:`SchemeEntry.tune`: the stored design of the drive-train series) and its runtime factory
  (:attr:`SchemeEntry.build`: a fresh :class:`Controller` in the form that faces a slip-stick event);
* its linear form, :meth:`Controller.linear` of what it builds (for :mod:`~traction_controller.linear_analysis`
  and the front end's gradient mapping, :func:`~traction_controller.passive.calibrate_mapping`);
* the campaign column it runs in (Tab. 8.1; every active scheme there is coupled with passive readhesion).

A new scheme is then one entry here and one module with its controller.

Analysis-only schemes: ``virtual_absorber_eq631`` (case I of Eq. 6.31 solved exactly: the documented finding
that it cannot damp the wheelset mode, ``README``), ``virtual_absorber_case3`` (Eq. 6.49's noise-optimal split
of the two feedbacks, which damps like case I) and ``virtual_filters_resonant`` (the resonant yellow filter the
virtual filters had before the absorber became their yellow pair, kept for comparison).
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple, Protocol

from traction_contract.errors import ParameterError

if TYPE_CHECKING:  # the factories import the controllers when called: naming a scheme costs no scipy import
    from traction_controller.linear_analysis import DiscreteController
    from traction_controller.modal_state import ModalStateDesign
    from traction_controller.observer_absorber import ObserverAbsorberTuning
    from traction_controller.speed import PIParameters
    from traction_controller.virtual_absorber import AbsorberTuning
    from traction_controller.virtual_filters import VirtualFilterTuning
    from traction_estimator.reduced_model import ThreeInertiaModel
    from traction_plant.drivetrain import DriveTrainParameters


class Controller(Protocol):
    """What every scheme's runtime controller offers (motor-side quantities in and out)."""

    def step(self, omega1_ref_rad_s: float, motor_speed_rad_s: float, electromagnetic_torque_nm: float) -> float:
        """One control period: speed reference, measured speed and ``T~e`` in, the limited ``T*`` out."""
        ...

    def linear(self) -> DiscreteController:
        """The controller in its linear range (zero reference), input ``[omega_meas, T~e]``, output ``T*``."""
        ...

    def reset(self) -> None:
        """Back to the state it was built in (integrators, observer and filter states at rest)."""
        ...


class Scheme(enum.Enum):
    """Names of the control schemes (the keys of :data:`REGISTRY`)."""

    STANDARD = "standard"
    PASSIVE = "passive"
    MODAL_STATE = "modal_state"
    VIRTUAL_ABSORBER = "virtual_absorber"
    VIRTUAL_FILTERS = "virtual_filters"
    VIRTUAL_ABSORBER_EQ631 = "virtual_absorber_eq631"
    VIRTUAL_ABSORBER_CASE3 = "virtual_absorber_case3"
    VIRTUAL_FILTERS_RESONANT = "virtual_filters_resonant"


class Tunings(NamedTuple):
    """A scheme's stored design for one drive-train series (only the fields the scheme uses are set)."""

    modal_design: ModalStateDesign | None = None
    absorber_tuning: ObserverAbsorberTuning | None = None
    filter_tuning: VirtualFilterTuning | None = None
    eq631_tuning: AbsorberTuning | None = None


#: ``tune(drive-train, its design model, PI) -> Tunings``
Tune = Callable[["DriveTrainParameters", "ThreeInertiaModel", "PIParameters"], Tunings]
#: ``build(tunings, design model, PI) -> Controller``
Build = Callable[[Tunings, "ThreeInertiaModel", "PIParameters"], Controller]


@dataclass(frozen=True)
class SchemeEntry:
    """One control scheme (module docstring)."""

    scheme: Scheme
    #: how an operator reads it (the watch, the report)
    title: str
    #: the seed's equations and figures
    reference: str
    tune: Tune
    build: Build
    #: ``ControllerStatus.SCHEME_*`` constant and its value; ``None`` for an analysis-only scheme
    status_constant: str | None = None
    status_code: int | None = None
    #: other names the node's ``scheme`` parameter accepts
    aliases: tuple[str, ...] = ()
    #: the column of the campaign (Tab. 8.1) that runs this scheme, if any
    campaign_column: str | None = None
    #: passive readhesion reduces ``T*`` in STOP (Fig. 6.1): the passive scheme, and the active ones coupled to it
    passive_readhesion: bool = False
    #: the scheme's ``T*`` is blended in by the sliding factor kappa (Fig. 6.7, Tab. 6.4)
    sliding_factor: bool = False
    #: what ``traction damping-limit`` adds, or why the node does not run an analysis-only scheme
    note: str = ""

    def __post_init__(self) -> None:
        if (self.status_constant is None) != (self.status_code is None):
            raise ParameterError(f"scheme {self.name}: status_constant and status_code go together")

    @property
    def name(self) -> str:
        """The scheme's name (the node's ``scheme`` parameter)."""
        return self.scheme.value

    @property
    def runtime(self) -> bool:
        """Whether the controller node runs it (it has a ``controller/status`` code)."""
        return self.status_code is not None

    def controller(self, params: DriveTrainParameters, pi: PIParameters | None = None) -> Controller:
        """A fresh controller of this scheme for ``params`` at its stored tuning (design model cached on disk)."""
        from traction_controller.speed import PIParameters
        from traction_controller.tuning import design_model_for

        p = PIParameters() if pi is None else pi
        model = design_model_for(params)
        return self.build(self.tune(params, model, p), model, p)


def _no_tuning(params: DriveTrainParameters, model: ThreeInertiaModel, pi: PIParameters) -> Tunings:
    return Tunings()


def _standard(t: Tunings, model: ThreeInertiaModel, pi: PIParameters) -> Controller:
    from traction_controller.speed import StandardController

    return StandardController(pi)


def _tune_modal(params: DriveTrainParameters, model: ThreeInertiaModel, pi: PIParameters) -> Tunings:
    from traction_controller.tuning import load_tuning

    return Tunings(modal_design=load_tuning(params.name).design(model, pi.dt_s))


def _modal(t: Tunings, model: ThreeInertiaModel, pi: PIParameters) -> Controller:
    from traction_controller.modal_state import ModalStateController

    assert t.modal_design is not None
    return ModalStateController(t.modal_design, pi.torque_limit_nm)


def _tune_absorber(params: DriveTrainParameters, model: ThreeInertiaModel, pi: PIParameters) -> Tunings:
    from traction_controller.observer_absorber import load_observer_absorber

    return Tunings(absorber_tuning=load_observer_absorber(params.name))


def _absorber(t: Tunings, model: ThreeInertiaModel, pi: PIParameters) -> Controller:
    from traction_controller.observer_absorber import ObserverAbsorberController

    assert t.absorber_tuning is not None
    return ObserverAbsorberController(t.absorber_tuning, model, pi)


def _tune_filters(params: DriveTrainParameters, model: ThreeInertiaModel, pi: PIParameters) -> Tunings:
    from traction_controller.observer_absorber import load_observer_absorber
    from traction_controller.virtual_filters import load_virtual_filters

    return Tunings(absorber_tuning=load_observer_absorber(params.name), filter_tuning=load_virtual_filters(params.name))


def _yellow_filters(t: Tunings, model: ThreeInertiaModel, pi: PIParameters) -> Controller:
    """The yellow filter pair (PROCEED WITH CAUTION), the one that faces an event (Fig. 6.17)."""
    from traction_controller.observer_absorber import ObserverAbsorberController
    from traction_controller.virtual_filters import VirtualFilterController

    assert t.filter_tuning is not None
    yellow = None if t.absorber_tuning is None else ObserverAbsorberController(t.absorber_tuning, model, pi)
    return VirtualFilterController(t.filter_tuning, pi, yellow, green=0.0, yellow=1.0)


def _tune_resonant(params: DriveTrainParameters, model: ThreeInertiaModel, pi: PIParameters) -> Tunings:
    from traction_controller.virtual_filters import load_virtual_filters

    return Tunings(filter_tuning=load_virtual_filters(params.name))


def _tune_eq631(params: DriveTrainParameters, model: ThreeInertiaModel, pi: PIParameters) -> Tunings:
    from traction_controller.virtual_absorber import AbsorberTuning

    return Tunings(eq631_tuning=AbsorberTuning())


def _tune_case3(params: DriveTrainParameters, model: ThreeInertiaModel, pi: PIParameters) -> Tunings:
    from traction_controller.design.absorber_noise_split import (
        noise_optimal_blend,  # analysis: only this scheme's tuning
    )
    from traction_controller.virtual_absorber import AbsorberCase, AbsorberTuning

    blend = noise_optimal_blend(params, model).blend
    return Tunings(eq631_tuning=AbsorberTuning(case=AbsorberCase.NOISE_OPTIMAL, blend=blend))


def _eq631(t: Tunings, model: ThreeInertiaModel, pi: PIParameters) -> Controller:
    from traction_controller.virtual_absorber import VirtualAbsorberController

    assert t.eq631_tuning is not None
    return VirtualAbsorberController(t.eq631_tuning, model, pi)


_ANALYSIS_ONLY = "an analysis-only scheme (traction damping-limit)"

#: every control scheme, by name
REGISTRY: dict[Scheme, SchemeEntry] = {
    e.scheme: e
    for e in (
        SchemeEntry(
            Scheme.STANDARD,
            "standard PI",
            "Eq. 2.1, Fig. 6.6",
            _no_tuning,
            _standard,
            "SCHEME_STANDARD_PI",
            0,
            aliases=("standard_pi",),
            campaign_column="standard",
        ),
        SchemeEntry(
            Scheme.PASSIVE,
            "passive",
            "Fig. 6.1, Tab. 6.1",
            _no_tuning,
            _standard,
            "SCHEME_PASSIVE",
            4,
            campaign_column="standard_passive",
            passive_readhesion=True,
            note="passive readhesion reduces T* once an event has grown; its active damping is the standard PI's",
        ),
        SchemeEntry(
            Scheme.MODAL_STATE,
            "modal state",
            "Eq. 6.1-6.21, Fig. 6.9",
            _tune_modal,
            _modal,
            "SCHEME_MODAL_STATE",
            1,
            campaign_column="modal_state_passive",
            passive_readhesion=True,
            sliding_factor=True,
        ),
        SchemeEntry(
            Scheme.VIRTUAL_ABSORBER,
            "virtual absorber",
            "Eq. 6.30-6.50, Sec. 6.4.2",
            _tune_absorber,
            _absorber,
            "SCHEME_VIRTUAL_ABSORBER",
            2,
            campaign_column="virtual_absorber_passive",
            passive_readhesion=True,
            sliding_factor=True,
        ),
        SchemeEntry(
            Scheme.VIRTUAL_FILTERS,
            "virtual filters",
            "Sec. 6.5, Fig. 6.17-6.18",
            _tune_filters,
            _yellow_filters,
            "SCHEME_VIRTUAL_FILTERS",
            3,
            campaign_column="virtual_filters_passive",
            passive_readhesion=True,
        ),
        SchemeEntry(
            Scheme.VIRTUAL_ABSORBER_EQ631,
            "virtual absorber, Eq. 6.31 case I",
            "Eq. 6.31, 6.45",
            _tune_eq631,
            _eq631,
            note=f"{_ANALYSIS_ONLY}: case I of Eq. 6.31 solved exactly provably cannot damp the wheelset mode",
        ),
        SchemeEntry(
            Scheme.VIRTUAL_ABSORBER_CASE3,
            "virtual absorber, Eq. 6.49 case III",
            "Eq. 6.47-6.49",
            _tune_case3,
            _eq631,
            note=f"{_ANALYSIS_ONLY}: case III (the noise-optimal split of Eq. 6.49) damps like case I, which cannot",
        ),
        SchemeEntry(
            Scheme.VIRTUAL_FILTERS_RESONANT,
            "virtual filters, resonant yellow filter",
            "Eq. 6.51-6.53",
            _tune_resonant,
            _yellow_filters,
            note=f"{_ANALYSIS_ONLY}: the resonant yellow filter the virtual filters had before the absorber",
        ),
    )
}


def names(runtime_only: bool = False) -> tuple[str, ...]:
    """Every name a scheme answers to (aliases included), or only the node's."""
    out: list[str] = []
    for e in REGISTRY.values():
        if e.runtime or not runtime_only:
            out += [e.name, *e.aliases]
    return tuple(out)


def lookup(name: str, runtime: bool = False) -> SchemeEntry:
    """The entry named ``name`` (or one of its aliases).

    Raises
    ------
    ParameterError
        An unknown name, naming the available ones; with ``runtime``, also an analysis-only scheme, with why.
    """
    for e in REGISTRY.values():
        if name == e.name or name in e.aliases:
            if runtime and not e.runtime:
                raise ParameterError(
                    f"scheme {name!r} is {e.note}; the node runs {', '.join(names(runtime_only=True))}"
                )
            return e
    raise ParameterError(f"scheme {name!r} is unknown; available: {', '.join(names(runtime_only=runtime))}")


def by_status_code(code: int) -> SchemeEntry | None:
    """The runtime scheme behind a ``ControllerStatus.scheme`` code (``None``: not one of ours)."""
    return next((e for e in REGISTRY.values() if e.status_code == code), None)


def by_campaign_column(column: str) -> SchemeEntry:
    """The scheme a campaign column (Tab. 8.1) runs.

    Raises
    ------
    ParameterError
        Not a campaign column, naming the columns.
    """
    for e in REGISTRY.values():
        if e.campaign_column == column:
            return e
    raise ParameterError(f"campaign scheme {column!r} is unknown; available: {', '.join(campaign_columns())}")


def campaign_columns() -> tuple[str, ...]:
    """The campaign's columns (Tab. 8.1), in the registry's order."""
    return tuple(e.campaign_column for e in REGISTRY.values() if e.campaign_column is not None)
