"""One computation per test run, shared by every test that reads it, across the pytest-xdist workers.

Several tests read the same deterministic result: the README's damping-limit table and the schemes' own
limit tests run the same ``traction damping-limit`` command, and several checks read one scenario's bag. The
first test to ask makes the result in a directory of the run's shared directory (``$TRACTION_TEST_SHARED_DIR``,
made by ``tests/conftest.py`` in the pytest process that starts the workers, which inherit it, and removed at
its exit); the others wait on the result's lock and read it. A test that fails while making it leaves no
result behind (the next one makes it again). The result is read-only to its readers.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
from collections.abc import Callable
from pathlib import Path

SHARED_ENV = "TRACTION_TEST_SHARED_DIR"
_DONE = ".done"


def shared_dir() -> Path:
    """The run's shared directory (``tests/conftest.py`` sets ``$TRACTION_TEST_SHARED_DIR``)."""
    given = os.environ.get(SHARED_ENV)
    if not given:
        raise RuntimeError(f"${SHARED_ENV} is not set: tests/conftest.py makes it for every pytest run")
    return Path(given)


def once(key: str, make: Callable[[Path], None]) -> Path:
    """The directory holding ``key``'s result, made by ``make(directory)`` for the first test that asks.

    Parameters
    ----------
    key
        What the result is (the command line that makes it, say); hashed into the directory's name.
    make
        Writes the result into the (empty) directory it is given; an exception leaves nothing behind.

    Returns
    -------
    Path
        The directory, complete.
    """
    name = hashlib.sha256(key.encode()).hexdigest()[:16]
    root = shared_dir()
    root.mkdir(parents=True, exist_ok=True)
    target = root / name
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes, also if this process dies
        if not (target / _DONE).is_file():
            shutil.rmtree(target, ignore_errors=True)
            target.mkdir()
            try:
                make(target)
            except BaseException:
                shutil.rmtree(target, ignore_errors=True)
                raise
            (target / _DONE).write_text(key)
    return target
