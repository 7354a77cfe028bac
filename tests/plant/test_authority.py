"""Command authority (traction_runtime.authority) and process supervision (traction_runtime.supervision), no ROS."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from traction_runtime.authority import CommandAuthority, Endpoint, conflicting_command, describe
from traction_runtime.supervision import PARENT_PID_ENV, StopSignals, child_environment, exit_code_for

CTRL = Endpoint("/axle1/controller", "aa01")
INTRUDER = Endpoint("/intruder", "bb02")


def test_the_first_single_publisher_is_authorised_and_a_second_one_is_a_fault() -> None:
    auth = CommandAuthority("/axle1/drive/torque_command")
    assert auth.check([]) is None and auth.authorised is None
    assert auth.check([CTRL]) is None and auth.authorised == CTRL
    assert auth.check([CTRL]) is None
    problem = auth.check([CTRL, INTRUDER])
    assert problem is not None
    # the topic, how many, every publisher by name, and who was authorised
    assert "/axle1/drive/torque_command has 2 publishers" in problem
    assert "/axle1/controller, /intruder" in problem and "authorised: /axle1/controller" in problem


def test_a_replaced_publisher_is_a_fault_even_alone() -> None:
    auth = CommandAuthority("drive/torque_command")
    assert auth.check([CTRL]) is None
    problem = auth.check([INTRUDER])
    assert problem == "drive/torque_command: publisher /intruder replaced the authorised /axle1/controller"
    # a new endpoint of the same node (a restarted controller) is another publisher too
    assert auth.check([Endpoint("/axle1/controller", "cc03")]) is not None


def test_two_publishers_before_any_authorisation_name_both() -> None:
    problem = CommandAuthority("t").check([INTRUDER, CTRL])
    assert problem is not None and "(/axle1/controller, /intruder)" in problem and "authorised: none yet" in problem


def test_conflicting_commands_for_one_step() -> None:
    assert conflicting_command(7, 1500.0, 1500.0) is None
    text = conflicting_command(7, 1500.0, -20.0)
    assert text == "two different drive/torque_command for step 7: 1500.0 N*m applied, then -20.0 N*m"
    assert conflicting_command(7, 1500.0, float("nan")) is not None


def test_endpoint_is_validated_and_described() -> None:
    with pytest.raises(ValueError, match=r"Endpoint\.node"):
        Endpoint("", "00")
    assert describe([]) == "none"
    assert describe([INTRUDER, CTRL]) == "/axle1/controller, /intruder"


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_stop_signals_record_the_signal_and_give_the_shell_exit_code(sig: signal.Signals, code: int) -> None:
    before = signal.getsignal(sig)
    with StopSignals() as stop:
        assert not stop.requested and stop.exit_code == 0
        os.kill(os.getpid(), sig)
        deadline = time.monotonic() + 5.0
        while not stop.requested and time.monotonic() < deadline:
            time.sleep(0.01)
        assert stop.requested and stop.signum == sig and stop.name == sig.name
        assert stop.exit_code == code == exit_code_for(sig)
    assert signal.getsignal(sig) == before  # restored


def test_stop_signals_raise_first_turns_sigterm_into_keyboard_interrupt() -> None:
    with pytest.raises(KeyboardInterrupt, match="SIGTERM"), StopSignals(raise_first=True):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5.0)


def test_sigint_is_heard_even_when_inherited_ignored() -> None:
    """A background job of a script inherits SIGINT ignored; StopSignals installs its handler anyway."""
    code = textwrap.dedent(
        """
        import os, signal, sys, time
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        from traction_runtime.supervision import StopSignals
        with StopSignals() as stop:
            os.kill(os.getpid(), signal.SIGINT)
            t = time.monotonic() + 5
            while not stop.requested and time.monotonic() < t:
                time.sleep(0.01)
        sys.exit(stop.exit_code)
        """
    )
    res = subprocess.run(
        [sys.executable, "-c", code],
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),  # test only
        check=False,
        timeout=60,
    )
    assert res.returncode == 130


def test_a_child_dies_with_its_parent_even_on_sigkill(tmp_path: object) -> None:
    """die_with_parent: the kernel sends SIGTERM to the child when its parent is killed with SIGKILL."""
    child = textwrap.dedent(
        """
        import os, signal, sys, time
        from traction_runtime.supervision import die_with_parent
        assert die_with_parent()
        print(os.getpid(), flush=True)
        time.sleep(120)
        """
    )
    parent = textwrap.dedent(
        f"""
        import subprocess, sys, time
        from traction_runtime.supervision import child_environment
        import os
        p = subprocess.Popen([sys.executable, "-c", {child!r}], env=child_environment(os.environ),
                             stdout=sys.stdout)
        time.sleep(120)
        """
    )
    par = subprocess.Popen([sys.executable, "-c", parent], stdout=subprocess.PIPE, text=True)
    assert par.stdout is not None
    child_pid = int(par.stdout.readline())
    os.kill(child_pid, 0)  # alive
    par.kill()
    par.wait(timeout=30)
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        try:
            os.kill(child_pid, 0)
        except ProcessLookupError:
            break
        # reaped by init (or a subreaper); a zombie still answers kill(0) until then
        try:
            with open(f"/proc/{child_pid}/stat") as f:
                if f.read().split()[2] == "Z":
                    break
        except FileNotFoundError:
            break
        time.sleep(0.05)
    else:
        os.kill(child_pid, signal.SIGKILL)
        raise AssertionError("the child outlived its SIGKILLed parent")


def test_child_environment_carries_the_parent_pid() -> None:
    env = child_environment({"A": "1"})
    assert env == {"A": "1", PARENT_PID_ENV: str(os.getpid())}
