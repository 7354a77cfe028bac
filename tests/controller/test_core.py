"""The controller core on the plant: schemes, front end and the looping state machine (Fig. 6.9, 6.17)."""

from __future__ import annotations

import numpy as np
import pytest

from traction_contract.errors import ParameterError
from traction_controller.controller_design import standard_mapping
from traction_controller.core import CoreParameters, Scheme, State, TractionControllerCore
from traction_controller.modal_state import ModalStateController
from traction_controller.passive import calibrate_mapping
from traction_controller.schemes import REGISTRY
from traction_controller.tuning import design_model_for, load_tuning
from traction_plant.adhesion import AdhesionCondition
from traction_plant.components import AdhesionProfile
from traction_plant.params_io import load_drivetrain
from traction_plant.simulation import PlantConfig, Simulator

BRANCHED = load_drivetrain("branched")
CYCLE = AdhesionProfile.sequence(
    [(0.0, AdhesionCondition.CURVE_I), (3.0, AdhesionCondition.CURVE_II), (6.0, AdhesionCondition.CURVE_III)]
)


def _core(scheme: Scheme) -> TractionControllerCore:
    model = design_model_for(BRANCHED)
    if scheme is Scheme.MODAL_STATE:
        design = load_tuning("branched").design(model)
        return TractionControllerCore(
            CoreParameters(scheme), model, calibrate_mapping(BRANCHED, ModalStateController(design).linear()), design
        )
    if scheme in (Scheme.VIRTUAL_ABSORBER, Scheme.VIRTUAL_FILTERS):
        from traction_controller.controller_design import build_core
        from traction_controller.speed import PIParameters

        return build_core(scheme, PIParameters(), "branched")
    return TractionControllerCore(CoreParameters(scheme), model, standard_mapping(BRANCHED))


@pytest.fixture(scope="module")
def cycle_runs() -> dict[Scheme, tuple[TractionControllerCore, np.ndarray]]:
    """Curves (I) -> (II) -> (III) at 0.75 m/s (the cycle of Fig. 6.9), one run per scheme."""
    out = {}
    for scheme in (s for s in Scheme if REGISTRY[s].runtime):
        core = _core(scheme)
        sim = Simulator(PlantConfig(BRANCHED, adhesion=CYCLE))
        t67 = np.empty(9000)
        for k in range(9000):
            o = sim.outputs()
            w_ref = (o.train_speed_m_s + 0.75 * min(1.0, k / 400)) / BRANCHED.wheel_radius_m * 4.0
            sim.advance(core.step(k, w_ref, o.measured_motor_speed_rad_s, o.estimated_torque_nm))
            t67[k] = o.wheelset_shaft_torque_nm
        out[scheme] = (core, t67)
    return out


def _amp(t67: np.ndarray, start_s: float) -> float:
    seg = t67[round(start_s * 1000) : round(start_s * 1000) + 1000]
    return 0.5 * float(np.ptp(seg - np.convolve(seg, np.ones(50) / 50, mode="same")))


def test_standard_scheme_slip_sticks_and_the_state_machine_says_stop(cycle_runs: dict) -> None:
    core, t67 = cycle_runs[Scheme.STANDARD]
    assert _amp(t67, 5.0) > 50e3 and _amp(t67, 8.0) > 50e3  # (II) and (III) beyond the PI's -0.05 s/m
    assert core.state is State.STOP and core.torque_lost_nms == 0.0  # reported, no passive action
    stop = next(t for t in core.transitions if t.target is State.STOP)
    assert 3.0 < stop.step / 1000 < 4.5 and stop.cause.endswith(
        "T_r reduction recommended, not applied (no passive readhesion)"
    )


def test_passive_readhesion_stops_slip_stick_at_the_cost_of_torque(cycle_runs: dict) -> None:
    core, t67 = cycle_runs[Scheme.PASSIVE]
    stop = next(t for t in core.transitions if t.target is State.STOP)
    assert stop.cause.endswith(": T_r reduction")  # applied
    assert _amp(t67, 5.0) < 15e3 and _amp(t67, 8.0) < 15e3
    assert core.torque_lost_nms > 5_000.0
    targets = [t.target for t in core.transitions]
    assert targets.count(State.STOP) >= 2  # once on (II), once on (III)
    assert State.PROCEED_WITH_CAUTION in targets[targets.index(State.STOP) :]  # and it loops back


def test_modal_state_damps_all_three_curves_without_losing_torque(cycle_runs: dict) -> None:
    """Our branched drive's modal-state limit is -0.13 s/m linearised: (I) and (II) are damped actively, and
    (III) at -0.12 s/m, at the edge of the nonlinear limit, stays damped - actively, or after at most one short
    passive intervention: which of the two depends on the last bits of the arithmetic (on one machine, none
    under OpenBLAS's Nehalem and Sandybridge kernels, 11.8 kN*m*s lost once under Haswell / Zen)."""
    core, t67 = cycle_runs[Scheme.MODAL_STATE]
    passive_core, _ = cycle_runs[Scheme.PASSIVE]
    for start in (2.0, 5.0):
        assert _amp(t67, start) < 20e3, start
    assert _amp(t67, 8.0) < 25e3
    stops = [t.step for t in core.transitions if t.target is State.STOP]
    assert len(stops) <= 1 and all(step >= 6000 for step in stops)  # never on I or II
    assert core.torque_lost_nms < min(15_000.0, passive_core.torque_lost_nms)
    # the front end reads the falling branch: ATTENTION (negative gradient within the tolerance band)
    assert core.state is State.PROCEED_WITH_CAUTION and core.front.gradient_s_m < 0.0


def test_fault_on_non_finite_input_ramps_the_torque_to_zero() -> None:
    core = _core(Scheme.STANDARD)
    for k in range(200):
        last = core.step(k, 101.0, 100.0, 2000.0)
    assert last > 0
    out = core.step(200, 101.0, float("nan"), 2000.0)
    assert core.state is State.FAULT and "motor_speed_rad_s = nan" in core.transitions[-1].cause
    ramp = [core.step(201 + k, 101.0, 100.0, 2000.0) for k in range(2000)]
    assert out <= last and ramp[-1] == 0.0 and all(b <= a for a, b in zip([out, *ramp], ramp, strict=False))
    assert core.state is State.FAULT  # latched


def test_parameters_are_validated() -> None:
    with pytest.raises(ParameterError, match="hold_s"):
        CoreParameters(hold_s=0.0)
    with pytest.raises(ParameterError, match="ModalStateDesign"):
        TractionControllerCore(
            CoreParameters(Scheme.MODAL_STATE), design_model_for(BRANCHED), standard_mapping(BRANCHED)
        )


def test_kappa_switching_faster_transitions_stress_the_shaft_less() -> None:
    """Fig. 6.8: standard -> modal state on curve (II) during a growing event; hard beats soft, both recover."""
    model = design_model_for(BRANCHED)
    design = load_tuning("branched").design(model)
    mapping = calibrate_mapping(BRANCHED, ModalStateController(design).linear())
    stress, jump = {}, {}
    for ramp in (0.0, 1.0):
        params = CoreParameters(Scheme.MODAL_STATE, kappa_start_s=3.0, kappa_ramp_s=ramp, passive_coupling=False)
        core = TractionControllerCore(params, model, mapping, design)
        sim = Simulator(PlantConfig(BRANCHED, adhesion=AdhesionProfile.constant(AdhesionCondition.CURVE_II)))
        t67, cmd = np.empty(6000), np.empty(6000)
        for k in range(6000):
            o = sim.outputs()
            w_ref = (o.train_speed_m_s + 0.75 * min(1.0, k / 400)) / BRANCHED.wheel_radius_m * 4.0
            cmd[k] = core.step(k, w_ref, o.measured_motor_speed_rad_s, o.estimated_torque_nm)
            sim.advance(cmd[k])
            t67[k] = o.wheelset_shaft_torque_nm
        osc = t67 - np.convolve(t67, np.ones(50) / 50, mode="same")
        assert _amp(t67, 2.5) > 50e3  # the standard controller let the event grow
        assert _amp(t67, 5.0) < 20e3, ramp  # the active scheme took it down
        stress[ramp] = float(np.sqrt(np.mean(osc[3000:4500] ** 2)))
        jump[ramp] = abs(cmd[3000] - cmd[2999])
        assert core.kappa == 1.0  # slid over to modal state control
    assert stress[0.0] < 0.7 * stress[1.0]
    assert jump[1.0] < 200.0  # the soft start continues from the standard controller's torque (tracking)


def test_take_over_is_bumpless_even_in_a_chain() -> None:
    """Standard -> modal state (started by kappa) -> new K_p: the command continues without a step."""
    from traction_controller.controller_design import build_core
    from traction_controller.speed import PIParameters

    old = build_core(Scheme.STANDARD, PIParameters(), "branched")
    out = []
    for k in range(200):
        w = 40.0 + 0.002 * k
        out.append(old.step(k, w + 0.05 * min(1.0, k / 100), w, 4000.0))
    mid = build_core(Scheme.MODAL_STATE, PIParameters(), "branched", kappa_start_s=0.25, kappa_ramp_s=0.2)
    mid.take_over_from(old)  # two changes in one set_parameters call arrive one by one
    new = build_core(
        Scheme.MODAL_STATE, PIParameters(kp_nms_per_rad=1500.0), "branched", kappa_start_s=0.25, kappa_ramp_s=0.2
    )
    new.take_over_from(mid)
    for k in range(200, 260):
        w = 40.0 + 0.002 * k
        out.append(new.step(k, w + 0.05, w, 4000.0))
    d = np.abs(np.diff(out))
    assert d[199] <= 2 * float(d[150:199].max()) + 1.0
    assert new.state is old.state and new.transitions is old.transitions
