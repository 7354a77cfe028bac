"""Process supervision without ROS: stop signals, exit codes and parent-death for child processes.

Onboard behaviour (docs/design.md) needs three things from the OS:

* **Stop signals are always heard.** A process started in the background of a
  non-interactive shell inherits ``SIGINT`` as *ignored*, and Python then never
  raises ``KeyboardInterrupt``: ``traction run ... &`` followed by
  ``kill -INT`` ran the scenario to its end. :class:`StopSignals` installs
  handlers for ``SIGINT`` and ``SIGTERM`` whatever was inherited and records
  which one came, so a loop can stop at its next iteration and the process can
  exit with the shell's convention, 128 + signal number (130, 143).
* **No child outlives its parent.** :func:`die_with_parent` asks the kernel
  (``prctl(PR_SET_PDEATHSIG)``) to send the calling process ``SIGTERM`` when its
  parent dies, even by ``SIGKILL``; a node's ``SIGTERM`` handler then shuts it
  down cleanly (a recorder finishes its bag). :func:`child_environment` marks a
  child's environment with the parent's PID so the child can arm it at start-up
  and detect a parent that died before (the fork-to-``prctl`` race).
* **A clean exit code.** :func:`exit_code_for` maps the signal to 130 / 143.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
from collections.abc import Mapping
from types import FrameType, TracebackType
from typing import Any

#: Environment variable carrying the supervising parent's PID into a child process.
PARENT_PID_ENV = "TRACTION_PARENT_PID"
#: ``prctl`` option number of ``PR_SET_PDEATHSIG`` (``linux/prctl.h``).
PR_SET_PDEATHSIG = 1
#: The signals that stop a run, in the order a supervisor escalates.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def exit_code_for(signum: int) -> int:
    """Shell convention for a process ended by signal ``signum``: 128 + number (SIGINT 130, SIGTERM 143)."""
    return 128 + int(signum)


class StopSignals:
    """Record SIGINT / SIGTERM instead of dying, whatever disposition was inherited.

    Use as a context manager around a supervising loop; the previous handlers
    come back on exit. ``signum`` is the first stop signal received (``None``
    while none came); a third signal raises ``KeyboardInterrupt`` so that a
    stuck teardown can still be broken by repeated Ctrl-C. With ``raise_first``
    the first signal raises ``KeyboardInterrupt`` at once (a command whose
    ``finally`` blocks do the teardown), SIGTERM included.

    Examples
    --------
    >>> with StopSignals() as stop:
    ...     while not stop.requested:
    ...         break
    """

    def __init__(self, signals: tuple[signal.Signals, ...] = STOP_SIGNALS, raise_first: bool = False) -> None:
        self.signals = signals
        self.raise_first = raise_first
        self.signum: int | None = None
        self.count = 0
        self._previous: dict[int, Any] = {}

    @property
    def requested(self) -> bool:
        """True once a stop signal arrived."""
        return self.signum is not None

    @property
    def exit_code(self) -> int:
        """130 / 143 for the signal received; 0 if none came."""
        return 0 if self.signum is None else exit_code_for(self.signum)

    @property
    def name(self) -> str:
        """``SIGINT`` / ``SIGTERM`` (empty if none came)."""
        return "" if self.signum is None else signal.Signals(self.signum).name

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.count += 1
        if self.signum is None:
            self.signum = signum
            if self.raise_first:
                raise KeyboardInterrupt(signal.Signals(signum).name)
        elif self.count > 2:
            raise KeyboardInterrupt(f"{signal.Signals(signum).name} received again during the teardown")

    def __enter__(self) -> StopSignals:
        for sig in self.signals:
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        for sig, previous in self._previous.items():
            signal.signal(sig, previous if previous is not None else signal.SIG_DFL)
        self._previous.clear()


def child_environment(env: Mapping[str, str]) -> dict[str, str]:
    """``env`` plus this process's PID as the supervising parent (read by :func:`die_with_parent`)."""
    out = dict(env)
    out[PARENT_PID_ENV] = str(os.getpid())
    return out


def arm_parent_death(parent_pid: int, sig: int = signal.SIGTERM) -> bool:
    """``prctl(PR_SET_PDEATHSIG, sig)`` in this process; exit at once if ``parent_pid`` is no longer the parent.

    Usable as a process-pool ``initializer`` (the campaign's workers): a pool worker then never
    outlives the command that started it, even one killed with SIGKILL.
    """
    if not sys.platform.startswith("linux"):
        return False
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) != 0:
        return False
    if os.getppid() != int(parent_pid):
        # the supervisor died before the signal was armed: the kernel will not tell us any more
        os._exit(1)
    return True


def die_with_parent(sig: int = signal.SIGTERM) -> bool:
    """Have the kernel send ``sig`` to this process when its supervising parent dies.

    Armed only in a process started by :class:`traction_bringup.processes.NodeProcess`
    (``$TRACTION_PARENT_PID`` set). If that parent is already gone (it died between
    the fork and this call), the process exits at once with status 1.

    Returns
    -------
    bool
        Whether the parent-death signal was armed (False outside Linux or without a supervisor).
    """
    expected = os.environ.get(PARENT_PID_ENV)
    if not expected:
        return False
    return arm_parent_death(int(expected), sig)
