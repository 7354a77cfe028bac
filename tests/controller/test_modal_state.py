"""Modal state control (Sec. 6.2): placed poles equal eigenvalues, separation, time domain = frequency domain."""

from __future__ import annotations

import numpy as np
import pytest

from traction_contract.errors import ParameterError
from traction_controller.linear_analysis import LinearPlant, closed_loop
from traction_controller.modal_state import (
    ModalStateController,
    ModalStateDesign,
    ModalStatePoles,
    design_model,
)
from traction_estimator.observers import ObserverPoles
from traction_estimator.reduced_model import ThreeInertiaModel

MODEL = ThreeInertiaModel(422.0, 4.55e6, 200.0, 1.55e7, 199.0, gear_ratio=4.0)
DESIGN = ModalStateDesign(
    MODEL,
    ModalStatePoles(decay_1_s=6.0, rigid_pole_rad_s=35.0, integral_pole_rad_s=12.0),
    ObserverPoles(zeta=0.3, rigid_pole_rad_s=70.0, disturbance_pole_rad_s=45.0),
)


def _assert_same_poles(actual: np.ndarray, wanted: np.ndarray, rtol: float = 1e-6) -> None:
    """Every wanted pole has its own actual pole within ``rtol`` (relative to its magnitude)."""
    left = list(np.asarray(actual, dtype=complex))
    assert len(left) == len(wanted)
    for w in np.asarray(wanted, dtype=complex):
        i = int(np.argmin([abs(x - w) for x in left]))
        assert abs(left[i] - w) <= rtol * max(abs(w), 1.0), (w, left[i])
        left.pop(i)


def test_continuous_placed_poles_are_the_eigenvalues() -> None:
    """Eq. 6.7: eig(A_ic - b_ic r) equals the assigned poles (python-control's statefbk test, relative 1e-6)."""
    cf = DESIGN.continuous()
    ev = np.linalg.eigvals(cf.a_ic - np.outer(cf.b_ic, cf.gains))
    _assert_same_poles(ev, cf.controller_poles)
    obs = np.linalg.eigvals(cf.observer_a - np.outer(cf.observer_l, cf.observer_c))
    _assert_same_poles(obs, cf.observer_poles)


def test_discrete_placed_poles_are_the_eigenvalues() -> None:
    phi, gam = DESIGN.discrete_model()
    r, pz = DESIGN.discrete_gains()
    _assert_same_poles(np.linalg.eigvals(phi - np.outer(gam, r)), pz)


def test_discrete_closed_loop_on_the_design_model_separates() -> None:
    """Runtime controller + current observer on the design model: controller poles and observer poles."""
    ctl = ModalStateController(DESIGN)
    phi_ic, gam_ic = DESIGN.discrete_model()
    u = MODEL.gear_ratio
    # plant: [x_m (5), T_e] in wheelset units; motor-side input and outputs
    plant = LinearPlant(
        phi=np.pad(phi_ic[:6, :6], ((0, 1), (0, 1))),
        gamma=np.append(gam_ic[:6] * u, 0.0),
        c=np.array([[u, 0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 1.0 / u, 0]]),
        c_te=np.zeros(7),
        i_eps=6,
    )
    ev = np.linalg.eigvals(closed_loop(plant, ctl.linear()))
    ev = ev[np.abs(ev) > 1e-6]  # the storage states (noise slot, held torque) sit at 0
    want = np.concatenate([ctl.discrete_poles, ctl.observer.discrete_poles])
    _assert_same_poles(ev, want)


def _time_domain_closed_loop(design: ModalStateDesign) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous plant (6) + observer (6) + integrator; input omega1*, output omega1."""
    cf = design.continuous()
    a, b, c = design_model(design.model, design.tau_s)
    r = cf.gains
    r_a = np.array([*r[:5], 0.0])
    ao, bo, co, lo = cf.observer_a, cf.observer_b, cf.observer_c, cf.observer_l
    n = 13
    acl = np.zeros((n, n))
    # u = -r_a xo - r6 T_e - r[6] x_i  (T_e = plant state 5)
    u_row = np.zeros(n)
    u_row[6:12] = -r_a
    u_row[5] = -r[5]
    u_row[12] = -r[6]
    acl[:6, :6] = a
    acl[:6, :] += np.outer(b, u_row)
    acl[6:12, 6:12] = ao - np.outer(lo, co)
    acl[6:12, :6] += np.outer(bo, np.eye(6)[5]) + np.outer(lo, c)  # observer inputs T_e and omega1
    acl[12, :6] = -c
    bcl = np.zeros(n)
    bcl[12] = 1.0
    ccl = np.zeros(n)
    ccl[:6] = c
    return acl, bcl, ccl


def test_frequency_domain_form_equals_the_time_domain_form() -> None:
    """Eq. 6.22-6.29 against the observer + state feedback: same closed-loop poles and responses."""
    acl, bcl, ccl = _time_domain_closed_loop(DESIGN)
    cf = DESIGN.continuous()
    ev = np.linalg.eigvals(acl)
    _assert_same_poles(ev, np.concatenate([cf.controller_poles, cf.observer_poles]))
    ff = DESIGN.frequency_domain()
    ff_ind = DESIGN.frequency_domain(method="indirect")
    np.testing.assert_allclose(ff.n_omega, ff_ind.n_omega, rtol=1e-6, atol=1e-8 * np.max(np.abs(ff.n_omega)))
    np.testing.assert_allclose(ff.n_t, ff_ind.n_t, rtol=1e-6, atol=1e-8 * np.max(np.abs(ff.n_t)))
    assert ff.n_t[0] == pytest.approx(cf.gains[5])  # N_t6 = r6 (Eq. 6.27)
    # closed loop of the polynomial form: omega1/omega1* = G_w (r7/s) / (1 + F_T G_T + F_W G_w + (r7/s) G_w)
    a, b, _c = design_model(DESIGN.model, DESIGN.tau_s)
    w = np.logspace(0, 3.3, 120)
    eye = np.eye(6)
    for wk in w:
        s = 1j * wk
        x = np.linalg.solve(s * eye - a, b)
        g_w, g_t = x[0], x[5]
        f_t = np.polyval(ff.n_t, s) / np.polyval(ff.delta, s)
        f_w = np.polyval(ff.n_omega, s) / np.polyval(ff.delta, s)
        h_poly = g_w * (ff.r7 / s) / (1 + f_t * g_t + f_w * g_w + (ff.r7 / s) * g_w)
        h_ss = ccl @ np.linalg.solve(s * np.eye(13) - acl, bcl)
        assert h_poly == pytest.approx(h_ss, rel=1e-6)


def test_runtime_step_follows_the_linear_form() -> None:
    """The runtime step with zero reference equals the linear controller state space, sample by sample."""
    ctl = ModalStateController(DESIGN, torque_limit_nm=1e9)  # the linear range
    lin = ModalStateController(DESIGN).linear()
    rng = np.random.default_rng(0)
    y = np.column_stack([rng.normal(0, 2.0, 300), rng.normal(0, 500.0, 300)])
    x = np.zeros(8)
    ctl.observer.reset(0.0)
    for k in range(300):
        u_lin = lin.c @ x + lin.d @ y[k]
        x = lin.a @ x + lin.b @ y[k]
        u = ctl.step(0.0, float(y[k, 0]), float(y[k, 1]))
        assert u == pytest.approx(u_lin, rel=1e-9, abs=1e-6)


def test_bad_inputs() -> None:
    ctl = ModalStateController(DESIGN)
    with pytest.raises(ParameterError, match="motor_speed_rad_s"):
        ctl.step(10.0, float("nan"), 0.0)
    with pytest.raises(ParameterError, match="tau_s"):
        ModalStateDesign(MODEL, tau_s=0.0)
    with pytest.raises(ParameterError, match="zeta"):
        ModalStatePoles(zeta=1.5)
