"""PI speed controller (Eq. 2.1) and its windup prevention (Fig. 6.6), against python-control."""

from __future__ import annotations

import control
import numpy as np
import pytest

from traction_contract.errors import ParameterError
from traction_controller.speed import AntiWindup, PIParameters, PISpeedController, SlipReference, TractionDemand

J = 40.0  # rigid drive referred to the motor, kg*m^2


@pytest.mark.parametrize("scheme", list(AntiWindup))
def test_unsaturated_controller_is_the_pi_of_eq_2_1(scheme: AntiWindup) -> None:
    p = PIParameters(anti_windup=scheme, torque_limit_nm=1e6)
    c = PISpeedController(p)
    e = 0.5
    u = np.array([c.step(e) for _ in range(500)])
    t = np.arange(500) * p.dt_s
    expected = p.kp_nms_per_rad * e + p.ki_nm_per_rad * e * t
    np.testing.assert_allclose(u, expected, rtol=0.01, atol=0.02 * p.kp_nms_per_rad * e)


@pytest.mark.parametrize("scheme", list(AntiWindup))
def test_closed_loop_on_a_rigid_drive_matches_python_control(scheme: AntiWindup) -> None:
    """Discrete loop at 1 kHz vs the continuous loop C P / (1 + C P), P = 1/(J s)."""
    p = PIParameters(anti_windup=scheme, torque_limit_nm=1e6)
    c = PISpeedController(p)
    omega, dt = 0.0, p.dt_s
    y = []
    for _ in range(400):
        y.append(omega)
        torque = c.step(1.0 - omega)
        omega += torque / J * dt
    s = control.tf("s")
    loop = control.feedback(p.kp_nms_per_rad * (1 + 1 / (p.tn_s * s)) / (J * s))
    t = np.arange(400) * dt
    _, y_ref = control.step_response(loop, T=t)
    np.testing.assert_allclose(y, y_ref, atol=0.03)
    poles = control.poles(loop)
    assert np.all(poles.real < 0)
    # the discrete loop's poles map to the continuous ones (z = e^{s dt}) to first order
    assert np.allclose(sorted(poles.real), sorted(np.roots([J, p.kp_nms_per_rad, p.ki_nm_per_rad]).real))


@pytest.mark.parametrize(("scheme", "bound_s"), [(AntiWindup.CLASSIC, 0.01), (AntiWindup.MODIFIED, 0.01)])
def test_windup_prevention_releases_saturation_at_once(scheme: AntiWindup, bound_s: float) -> None:
    def release_time(s: AntiWindup) -> float:
        c = PISpeedController(PIParameters(anti_windup=s, torque_limit_nm=5000.0))
        for _ in range(1000):
            c.step(20.0)  # saturated for 1 s
        for k in range(5000):
            if c.step(-0.5) < 5000.0:
                return k * 1e-3
        return 5.0

    assert release_time(scheme) <= bound_s
    assert release_time(AntiWindup.NONE) > 0.5  # the wound-up integral holds the saturation


def test_saturation_flag_and_bad_values() -> None:
    c = PISpeedController(PIParameters(torque_limit_nm=100.0))
    assert c.step(10.0) == 100.0 and c.saturated
    with pytest.raises(ParameterError, match="speed error must be finite, got nan"):
        c.step(float("nan"))
    with pytest.raises(ParameterError, match=r"PIParameters\.tn_s .* got 0\.0"):
        PIParameters(tn_s=0.0)


def test_slip_reference() -> None:
    ref = SlipReference.from_points([[0, 0], [1, 0.6], [4, 0.6], [4.5, 0.9]])
    assert ref.slip(0.5) == pytest.approx(0.3) and ref.slip(10) == pytest.approx(0.9)
    assert ref.motor_speed_reference(2.0, 10.0, 0.575, 4.0) == pytest.approx((10.6) / 0.575 * 4.0)
    with pytest.raises(ParameterError, match="ascending"):
        SlipReference.from_points([[1, 0], [0, 1]])
    with pytest.raises(ParameterError, match="pairs"):
        SlipReference.from_points([[1]])


def test_the_tuning_notes_inertia_at_the_motor_is_the_drives() -> None:
    """The PI's tuning note quotes J_total referred to the motor: 51.3 kg*m^2 (branched), 39.8 (curved-tooth),
    the rigid mode's ``sum J_i (omega_i / omega_1)^2`` (it said about 40 for the branched)."""
    import numpy as np

    from traction_controller.speed import PIParameters
    from traction_plant.drivetrain import DriveTrain
    from traction_plant.params_io import load_drivetrain

    note = " ".join((PIParameters.__doc__ or "").split())
    for name, quoted in (("branched", 51.3), ("unbranched_curved_tooth", 39.8)):
        dt = DriveTrain(load_drivetrain(name))
        rel = np.asarray(dt.rigid_mode) / dt.rigid_mode[0]
        assert float(np.sum(np.asarray(dt.j_kgm2) * rel**2)) == pytest.approx(quoted, abs=0.05), name
        assert f"{quoted}" in note, name


def test_the_traction_demand_scales_the_limit_the_pi_saturates_at() -> None:
    """The driver's lever (TractionDemand): a saturated PI commands exactly f(t) T_max, its windup prevention
    holds it there, and a demand of 1 is the plain limit."""
    demand = TractionDemand((0.0, 1.0), (0.0, 0.5))
    assert demand.fraction(-1.0) == 0.0 and demand.fraction(0.5) == 0.25 and demand.fraction(9.0) == 0.5
    assert TractionDemand().full and not demand.full
    pi = PISpeedController(PIParameters())
    for k in range(1000):
        pi.limit_nm = 10_000.0 * demand.fraction(k * 1e-3)
        u = pi.step(50.0)  # far below the reference: saturated
        assert u == pytest.approx(10_000.0 * demand.fraction(k * 1e-3), abs=1e-9) and pi.saturated
    with pytest.raises(ParameterError, match=r"traction_demand\.fractions must be finite and in \[0, 1\]"):
        TractionDemand((0.0,), (1.2,))
    with pytest.raises(ParameterError, match=r"traction_demand\.times_s must be finite and ascending"):
        TractionDemand((1.0, 0.0), (0.5, 0.5))
    with pytest.raises(ParameterError, match="equally long"):
        TractionDemand((0.0, 1.0), (0.5,))
