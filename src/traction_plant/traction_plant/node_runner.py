"""The shared ``main()`` of the passive nodes: init, spin until Ctrl-C/SIGTERM, report, shut down.

Domain errors at construction (a bad parameter, an unwritable bag) end the
process with exit code 2 and a one-line message naming the problem; a clean
stop prints the node's JSON summary (if it has one) as the last stdout line.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from traction_plant.errors import TractionError

N = TypeVar("N", bound=Node)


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
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except TractionError as exc:
        print(f"{label}: error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            summary = on_exit(node) if on_exit is not None else None
            if summary is not None:
                print(json.dumps(summary), flush=True)
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
