"""The executor every traction node spins (``make_executor``, ``$TRACTION_EXECUTOR``).

Every node's ``main()`` is :func:`traction_runtime.spin.spin_managed`.
"""

from __future__ import annotations

import os

from rclpy.context import Context
from rclpy.executors import Executor, SingleThreadedExecutor

from traction_contract.errors import TractionError

#: Environment variable choosing the executor of every node, in the single-process graph and in the node
#: processes: ``events`` (rclpy's C++ ``EventsExecutor``, experimental in Jazzy; the default: single process
#: 2.8x faster, the lockstep topics bit-identical) or ``single`` (rclpy's ``SingleThreadedExecutor``).
#: Every node spins it in ``spin_once(timeout_sec=0.1)`` steps: the ``EventsExecutor``'s own ``spin()``
#: busy-loops in a process of its own (four passive nodes at 50 % CPU each, the plant starved) and never
#: returns to Python, so SIGINT/SIGTERM went unanswered; between steps Python's signal handlers run.
EXECUTOR_ENV = "TRACTION_EXECUTOR"
EXECUTORS = ("single", "events")


def make_executor(context: Context | None = None, default: str = "events") -> Executor:
    """The executor named by ``$TRACTION_EXECUTOR`` (else ``default``); an unknown name is refused."""
    name = os.environ.get(EXECUTOR_ENV, "") or default
    if name == "single":
        return SingleThreadedExecutor(context=context)
    if name == "events":
        from rclpy.experimental.events_executor import EventsExecutor

        return EventsExecutor(context=context)
    raise TractionError(f"{EXECUTOR_ENV} = {name!r} is unknown; choose one of {', '.join(EXECUTORS)}")
