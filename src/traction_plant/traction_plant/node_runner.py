"""The shared ``main()`` of the passive nodes: init, spin until Ctrl-C/SIGTERM, report, shut down.

Domain errors at construction (a bad parameter, an unwritable bag) end the
process with exit code 2 and a one-line message naming the problem; a clean
stop prints the node's JSON summary (if it has one) as the last stdout line.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from traction_plant.errors import TractionError
from traction_plant.jsonout import dumps as json_dumps

N = TypeVar("N", bound=Node)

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


def spin_node(
    factory: Callable[[], N],
    label: str,
    args: Sequence[str] | None = None,
    on_exit: Callable[[N], dict[str, Any] | None] | None = None,
) -> int:
    """Run one node until it is interrupted; returns the process exit code."""
    rclpy.init(args=list(args) if args is not None else None)
    node: N | None = None
    try:
        node = factory()
        executor = make_executor()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except TractionError as exc:
        print(f"{label}: error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            summary = on_exit(node) if on_exit is not None else None
            if summary is not None:
                print(json_dumps(summary), flush=True)
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
