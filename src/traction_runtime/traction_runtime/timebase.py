"""The one place where float seconds and integer nanoseconds meet.

Inside the numerical cores time is ``float`` seconds; at every I/O boundary
(ROS stamps, ``/clock``, MCAP ``log_time``) it is integer nanoseconds
(docs/design.md, *The contract*). Converting the integer step index
directly avoids accumulating float error over long runs.
"""

from __future__ import annotations

from traction_contract.errors import ParameterError

NS_PER_S = 1_000_000_000


def seconds_to_ns(t_s: float) -> int:
    """Round float seconds to integer nanoseconds."""
    return round(t_s * NS_PER_S)


def ns_to_seconds(t_ns: int) -> float:
    """Integer nanoseconds to float seconds."""
    return t_ns / NS_PER_S


def step_to_ns(step: int, dt_s: float) -> int:
    """Simulation time of control step ``step`` at period ``dt_s``, exactly in ns.

    The period is rounded to whole nanoseconds once, so ``step_to_ns(k+1) -
    step_to_ns(k)`` is the same integer for every ``k``.
    """
    if step < 0:
        raise ParameterError(f"step must be >= 0, got {step}")
    return step * seconds_to_ns(dt_s)


def split_ns(t_ns: int) -> tuple[int, int]:
    """Split nanoseconds into the ``(sec, nanosec)`` pair of ``builtin_interfaces/Time``."""
    if t_ns < 0:
        raise ParameterError(f"time must be >= 0 ns, got {t_ns}")
    return t_ns // NS_PER_S, t_ns % NS_PER_S


def join_ns(sec: int, nanosec: int) -> int:
    """Inverse of :func:`split_ns`."""
    return sec * NS_PER_S + nanosec


def stamp_seconds(sec: int, nanosec: int) -> float:
    """A ROS ``builtin_interfaces/Time`` as float seconds: ``sec + nanosec * 1e-9``.

    Within one ulp of ``ns_to_seconds(join_ns(sec, nanosec))``, and the form every node and tool uses, so
    that a stamp means the same float everywhere. Not to be "improved" in isolation: the controller
    evaluates its slip reference at this time, and a slip-stick run beyond the damping limit amplifies a
    one-ulp change of it (``fig6_5_modal_state`` on curve III: 48.2 against 21.2 kN*m of envelope).
    """
    return sec + nanosec * 1e-9
