"""A short-lived rclpy node for the commands that talk to a running node (``lifecycle``, ``param``,
``trigger``): the installed equivalents of ``ros2 lifecycle``, ``ros2 param`` and ``ros2 service call``, whose
``ros2cli`` this environment does not have."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from traction_bringup.lifecycle_manager import LifecycleError

#: how long a command waits for the node's service to appear, and for its answer, s
SERVICE_TIMEOUT_S = 10.0


@contextmanager
def cli_node() -> Iterator[Any]:
    """An rclpy node named ``traction_cli_<pid>`` on the caller's ``ROS_DOMAIN_ID``, shut down on exit."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from traction_bringup import CLI_ARGS

    rclpy.init(args=CLI_ARGS, signal_handler_options=SignalHandlerOptions.NO)  # SIGINT / SIGTERM: cli.main
    node = rclpy.create_node(f"traction_cli_{os.getpid()}")
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def call(node: Any, kind: Any, service: str, request: Any, timeout_s: float = SERVICE_TIMEOUT_S) -> Any:
    """Call ``service`` (of type ``kind``) once; a service that does not appear or answer within
    ``timeout_s`` is a :class:`LifecycleError` naming it."""
    import rclpy

    client = node.create_client(kind, service)
    try:
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise LifecycleError(
                f"{service}: no such service within {timeout_s:g} s (is the node running, on this ROS_DOMAIN_ID "
                f"{os.environ.get('ROS_DOMAIN_ID', '0')}, under that name?)"
            )
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=timeout_s)
        if not future.done():
            raise LifecycleError(f"{service}: no answer within {timeout_s:g} s")
        return future.result()
    finally:
        node.destroy_client(client)


def node_name(text: str) -> str:
    """A fully-qualified node name (``/axle1/controller``; a leading ``/`` is added)."""
    name = text if text.startswith("/") else f"/{text}"
    if name.endswith("/") or "//" in name or len(name) < 2:
        raise LifecycleError(f"node {text!r} is no node name (e.g. /axle1/controller)")
    return name
