"""The inverters of a locomotive (traction_plant.inverter_groups): one torque reference per group, shared by the
machines' torque-slip slope (seed Sec. 2.1.1, Fig. 2.8)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from traction_contract.errors import ParameterError
from traction_plant.inverter_groups import InverterGroups
from traction_plant.params_io import load_drivetrain
from traction_plant.vehicle import load_vehicle


def test_individual_control_is_the_identity_bit_for_bit() -> None:
    inv = InverterGroups(((1,), (2,), (3,), (4,)), 2000.0)
    torques, speeds = np.array([1.5e3, 2.0e3, 3.3e3, 0.1]), np.array([10.0, 11.0, 12.5, 9.0])
    out = np.zeros(4)
    assert inv.identity and inv.split(torques, speeds, out) is out
    assert out.tolist() == torques.tolist()


def test_a_group_shares_its_torque_by_the_machines_slope() -> None:
    """T*_i = T*_c - k_s (omega_i - the group's mean), by hand for the Bo'Bo'Bo' pairing: the group's torque
    is kept (the deviations sum to zero), the faster machine gives less."""
    inv = InverterGroups(((1, 3), (2, 5), (4, 6)), 2000.0)
    tc = np.array([5000.0, 6000.0, 7000.0])
    w = np.array([100.0, 101.0, 104.0, 99.0, 100.0, 99.5])
    out = inv.split(tc, w, np.zeros(6))
    want = [5000.0 - 2000.0 * (100.0 - 102.0), 6000.0 - 2000.0 * (101.0 - 100.5), 5000.0 - 2000.0 * (104.0 - 102.0)]
    want += [7000.0 - 2000.0 * (99.0 - 99.25), 6000.0 - 2000.0 * (100.0 - 100.5), 7000.0 - 2000.0 * (99.5 - 99.25)]
    np.testing.assert_allclose(out, want, rtol=1e-13)
    np.testing.assert_allclose(inv.combine(out), tc, rtol=1e-13)  # each group's mean torque is its reference
    np.testing.assert_allclose(inv.combine(w), [102.0, 100.5, 99.25], rtol=1e-13)
    bad = w.copy()
    bad[0] = np.nan  # one axle's NaN reaches its own group's mean only
    assert np.isnan(inv.combine(bad)).tolist() == [inv.group_of(1) == g for g in range(1, inv.n_groups + 1)]
    assert [inv.group_of(a) for a in range(1, 7)] == [1, 2, 1, 3, 2, 3]


def test_the_japanese_machines_slope_is_the_rated_torque_over_the_slip_speed() -> None:
    """k_s = T_max p / (2 pi f_slip): 9.58 kN*m (400 kN over six motors through i_g 4 at 0.575 m), two pole
    pairs, 1.5 Hz: 2034 N*m*s/rad, the figure traction group-control uses."""
    v = load_vehicle("bobobo_japanese")
    k_s = v.machine_slope_nms_per_rad(load_drivetrain("axle_hung"))
    assert k_s == pytest.approx(400e3 * 0.575 / 24.0 * 2 / (2 * math.pi * 1.5), rel=1e-12)
    assert round(k_s) == 2034


@pytest.mark.parametrize(
    ("groups", "message"),
    [
        (((1, 2), (2, 3)), "every axle 1..n once"),
        (((1, 3),), "every axle 1..n once"),
        ((), "every axle 1..n once"),
    ],
)
def test_groups_that_miss_or_double_an_axle_are_refused(groups: tuple[tuple[int, ...], ...], message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        InverterGroups(groups, 1000.0)
    with pytest.raises(ParameterError, match="torque_slip_slope_nms_per_rad"):
        InverterGroups(((1,),), -1.0)


def test_one_axle_groups_in_any_order_give_each_axle_its_own_reference() -> None:
    """Individual control with the groups listed out of order: channel g drives the axle of group g."""
    inv = InverterGroups(((2,), (1,), (3,)), 2000.0)
    out = inv.split(np.array([10.0, 20.0, 30.0]), np.array([1.0, 5.0, 9.0]), np.zeros(3))
    assert not inv.identity and out.tolist() == [20.0, 10.0, 30.0]
