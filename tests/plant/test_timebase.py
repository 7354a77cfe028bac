"""Stamps and seconds (one conversion of a ROS stamp for every node and tool)."""

from __future__ import annotations

import math

from traction_runtime.timebase import join_ns, ns_to_seconds, split_ns, stamp_seconds


def test_a_stamp_is_one_float_everywhere_within_an_ulp_of_the_exact_one() -> None:
    for step in (0, 1, 2999, 123_456, 10**7 + 1):
        sec, nsec = divmod(step * 1_000_000, 1_000_000_000)
        t = stamp_seconds(sec, nsec)
        assert t == sec + nsec * 1e-9  # the form the recorded figures were made with
        assert abs(t - ns_to_seconds(join_ns(sec, nsec))) <= math.ulp(t)


def test_split_and_join_are_inverse() -> None:
    for t_ns in (0, 1, 999_999_999, 1_000_000_000, 123_456_789_012):
        assert join_ns(*split_ns(t_ns)) == t_ns
