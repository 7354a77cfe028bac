"""The executor choice of every traction node (``$TRACTION_EXECUTOR``): both spin a real node, others are refused."""

from __future__ import annotations

import pytest
import rclpy
from rclpy.context import Context
from std_msgs.msg import String

from traction_plant.errors import TractionError
from traction_plant.node_runner import EXECUTOR_ENV, make_executor


@pytest.mark.parametrize("name", ["single", "events"])
def test_both_executors_deliver_a_message(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(EXECUTOR_ENV, name)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=101)
    try:
        node = rclpy.create_node("executor_probe", context=ctx)
        got: list[str] = []
        node.create_subscription(String, "probe", lambda m: got.append(str(m.data)), 10)  # type: ignore[attr-defined]
        pub = node.create_publisher(String, "probe", 10)
        executor = make_executor(context=ctx)
        executor.add_node(node)
        for _ in range(200):
            if got:
                break
            pub.publish(String(data=name))
            executor.spin_once(timeout_sec=0.02)
        assert got and got[0] == name
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_an_unknown_executor_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(EXECUTOR_ENV, "multi")
    with pytest.raises(TractionError, match=r"TRACTION_EXECUTOR = 'multi' is unknown; choose one of single, events"):
        make_executor()
