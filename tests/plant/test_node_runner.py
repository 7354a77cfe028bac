"""The executor choice of every traction node (``$TRACTION_EXECUTOR``): both spin a real node, others are refused."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import pytest
import rclpy
from rclpy.context import Context
from std_msgs.msg import String

from traction_contract.errors import TractionError
from traction_runtime.executor import EXECUTOR_ENV, make_executor


@contextmanager
def _probe(name: str, domain_id: int, monkeypatch: pytest.MonkeyPatch) -> Iterator[tuple[Any, Any, list[str]]]:
    """A node on executor ``name`` (``$TRACTION_EXECUTOR``) in a context of its own: (executor, publisher of
    ``probe``, what its subscription received)."""
    monkeypatch.setenv(EXECUTOR_ENV, name)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    try:
        node = rclpy.create_node("executor_probe", context=ctx)
        got: list[str] = []
        node.create_subscription(String, "probe", lambda m: got.append(str(m.data)), 100)  # type: ignore[attr-defined]
        pub = node.create_publisher(String, "probe", 100)
        executor = make_executor(context=ctx)
        executor.add_node(node)
        yield executor, pub, got
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.mark.parametrize("name", ["single", "events"])
def test_both_executors_deliver_a_message(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    with _probe(name, 101, monkeypatch) as (executor, pub, got):
        for _ in range(200):
            if got:
                break
            pub.publish(String(data=name))
            executor.spin_once(timeout_sec=0.02)
        assert got and got[0] == name


@pytest.mark.parametrize("name", ["single", "events"])
def test_spin_for_runs_every_callback_due_in_its_time(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """``spin_for`` turns the executor for its whole timeout (``spin_once`` returns after one callback: a caller
    that checked its conditions after each once did so ten times a control step)."""
    from traction_runtime.spin import spin_for

    with _probe(name, 102, monkeypatch) as (executor, pub, got):
        for _ in range(200):  # until the subscription is matched and a first message came through
            pub.publish(String(data="warm-up"))
            executor.spin_once(timeout_sec=0.02)
            if got:
                break
        assert got, "the probe's subscription never matched"
        got.clear()
        for k in range(20):
            pub.publish(String(data=str(k)))
        spin_for(executor, 0.5)  # one call: all twenty messages, in order
        assert got[-20:] == [str(k) for k in range(20)]


def test_an_unknown_executor_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(EXECUTOR_ENV, "multi")
    with pytest.raises(TractionError, match=r"TRACTION_EXECUTOR = 'multi' is unknown; choose one of single, events"):
        make_executor()
