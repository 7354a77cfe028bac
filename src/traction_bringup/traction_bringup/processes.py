"""Start node modules as separate OS processes and wait for them on the graph.

This is the production shape of the graph (one process per node, DDS in
between) and the way the integration tests start nodes. A process that dies,
or does not show the expected publishers/subscribers within the timeout,
raises :class:`GraphTimeoutError` with the tail of its output, so a test or a
run never hangs on a node that failed to come up.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from traction_contract.errors import ParameterError, TractionError
from traction_runtime.supervision import child_environment


class GraphTimeoutError(TractionError, TimeoutError):
    """A node process did not come up (or died) within the timeout."""


#: the domains a graph may use, and why (the README states it in these words)
DOMAIN_ID_RULE = (
    "ROS_DOMAIN_ID must be in 0..101 for localhost graphs: above 101 the DDS ports of a domain fall into "
    "Linux's ephemeral port range (32768-60999), where the system hands them to other sockets"
)

#: the graph's Fast DDS profile: every writer heartbeats every 50 ms (the file says why)
FASTDDS_PROFILE = Path(__file__).resolve().parent / "data" / "fastdds_profile.xml"


def ros_isolation_env(domain_id: int | None = None) -> dict[str, str]:
    """Environment for an isolated local ROS graph (docs/design.md, *Conventions*), with the graph's Fast DDS
    profile (:data:`FASTDDS_PROFILE`) unless ``FASTRTPS_DEFAULT_PROFILES_FILE`` names one already.

    Parameters
    ----------
    domain_id
        ``ROS_DOMAIN_ID`` to use; default: the caller's, else derived from the PID
        (1..100, the range whose ports never collide on one host).
    """
    env = dict(os.environ)
    if domain_id is None:
        domain_id = int(env.get("ROS_DOMAIN_ID", 1 + os.getpid() % 100))
    if not 0 <= domain_id <= 101:
        raise ParameterError(f"{DOMAIN_ID_RULE}, got {domain_id}")
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy, conflicts with the range
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(FASTDDS_PROFILE))
    return env


@dataclass
class NodeProcess:
    """One node module running in its own interpreter.

    Parameters
    ----------
    module
        Importable module with a ``main()``, run as ``python -m module``.
    args
        Extra command-line arguments (e.g. ``["--ros-args", "--params-file", f]``).
    env
        Environment; default :func:`ros_isolation_env`.
    name
        Label used in error messages; default the module name.
    """

    module: str
    args: Sequence[str] = ()
    env: Mapping[str, str] | None = None
    name: str = ""
    popen: subprocess.Popen[bytes] | None = field(default=None, init=False, repr=False)
    _log: IO[bytes] | None = field(default=None, init=False, repr=False)

    def start(self) -> NodeProcess:
        """Start the process; its stdout and stderr go to a temporary log file."""
        if not self.name:
            self.name = self.module
        self._log = tempfile.TemporaryFile()  # noqa: SIM115 - closed in stop()
        self.popen = subprocess.Popen(
            [sys.executable, "-m", self.module, *self.args],
            # the parent's PID: the child arms PR_SET_PDEATHSIG (traction_runtime.supervision.die_with_parent)
            env=child_environment(self.env if self.env is not None else ros_isolation_env()),
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        return self

    @property
    def returncode(self) -> int | None:
        """Exit code, or ``None`` while running."""
        return None if self.popen is None else self.popen.poll()

    def output(self, tail_chars: int = 4000) -> str:
        """The process's combined output so far (the last ``tail_chars``)."""
        if self._log is None:
            return ""
        self._log.flush()
        pos = self._log.tell()
        self._log.seek(0)
        data = self._log.read()
        self._log.seek(pos)
        return data.decode(errors="replace")[-tail_chars:]

    def check_alive(self) -> None:
        """Raise :class:`GraphTimeoutError` if the process has exited."""
        code = self.returncode
        if code is not None:
            raise GraphTimeoutError(f"node process {self.name!r} exited with code {code}:\n{self.output()}")

    def wait_for_topics(
        self,
        node: Any,
        publishers: Mapping[str, int] | None = None,
        subscribers: Mapping[str, int] | None = None,
        timeout_s: float = 20.0,
    ) -> None:
        """Spin ``node`` until the graph shows the given publisher/subscriber counts.

        Parameters
        ----------
        node
            An ``rclpy.node.Node`` of the caller, used to look at the graph.
        publishers, subscribers
            ``{topic: minimum count}``; fully-qualified or relative to ``node``.
        timeout_s
            Bound on the wait; past it, :class:`GraphTimeoutError` names the
            topics still missing and shows the process output.
        """
        from rclpy.executors import SingleThreadedExecutor

        executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        pubs = dict(publishers or {})
        subs = dict(subscribers or {})
        deadline = time.monotonic() + timeout_s
        while True:
            self.check_alive()
            missing = [
                f"publisher on {t} ({node.count_publishers(t)}/{n})"
                for t, n in pubs.items()
                if node.count_publishers(t) < n
            ] + [
                f"subscriber on {t} ({node.count_subscribers(t)}/{n})"
                for t, n in subs.items()
                if node.count_subscribers(t) < n
            ]
            if not missing:
                executor.remove_node(node)
                executor.shutdown()
                return
            if time.monotonic() > deadline:
                executor.remove_node(node)
                executor.shutdown()
                raise GraphTimeoutError(
                    f"node process {self.name!r} not matched within {timeout_s:.0f} s; "
                    f"missing: {', '.join(missing)}\n--- its output ---\n{self.output()}"
                )
            executor.spin_once(timeout_sec=0.05)

    def wait(self, timeout_s: float) -> int | None:
        """Wait (bounded) for the process to exit by itself; its exit code, or ``None`` if still running."""
        if self.popen is None:
            return None
        try:
            return self.popen.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, timeout_s: float = 15.0) -> int | None:
        """Stop the process: SIGINT, then SIGTERM, then SIGKILL (each after ``timeout_s``). Returns the exit code.

        The grace period is generous: a node writes its summary (and a monitor its last analysis) after
        SIGINT, which can take seconds on a loaded machine; SIGTERM in the middle of that ends it with 1.
        """
        p = self.popen
        if p is not None and p.poll() is None:
            for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
                try:
                    os.killpg(p.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    p.wait(timeout=timeout_s)
                    break
                except subprocess.TimeoutExpired:
                    continue
        code = None if p is None else p.poll()
        return code

    def close(self) -> None:
        """Stop the process and release its log."""
        self.stop()
        if self._log is not None:
            self._log.close()
            self._log = None

    def __enter__(self) -> NodeProcess:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()


def spin_until(
    node: Any,
    predicate: Callable[[], bool],
    timeout_s: float,
    what: str,
    procs: Sequence[NodeProcess] = (),
) -> None:
    """Spin ``node`` on its own context until ``predicate()`` is true.

    Raises :class:`GraphTimeoutError` naming ``what`` after ``timeout_s``, or as
    soon as one of ``procs`` has died (with its output).
    """
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    deadline = time.monotonic() + timeout_s
    try:
        while not predicate():
            for proc in procs:
                proc.check_alive()
            if time.monotonic() > deadline:
                raise GraphTimeoutError(f"timed out after {timeout_s:.0f} s waiting for {what}")
            executor.spin_once(timeout_sec=0.02)
    finally:
        executor.remove_node(node)
        executor.shutdown()


def repo_root() -> Path:
    """The repository root (for config and bag paths in a source checkout)."""
    return Path(__file__).resolve().parents[3]
