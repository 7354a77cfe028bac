"""Run a command with a short scheduler slice: ``python -m traction_bringup.sliced SLICE_US CMD [ARG ...]``.

The command (a drive of one's own, a skeleton in a benchmark) replaces this process (``exec``) after it has
asked for a scheduler slice of ``SLICE_US`` (100..100000 us, :func:`traction_bringup.host.set_own_slice`),
which it and every thread and process it starts keep. What a graph file's ``slice_us`` does for the
project's processes; ``chrt`` does it only from util-linux 2.41 on. Its nice value is its caller's: ``nice
-n N python -m traction_bringup.sliced ...``. A bad slice is refused by value (exit 2) and runs nothing.
"""

from __future__ import annotations

import os
import shutil
import sys

from traction_bringup.graph import GraphFileError
from traction_bringup.host import set_own_slice


def main(argv: list[str] | None = None) -> int:
    """Entry point: ask for the slice, then ``exec`` the command (returns only on an error)."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) < 2 or not args[0].isdigit():
        print("usage: python -m traction_bringup.sliced SLICE_US CMD [ARG ...]", file=sys.stderr)
        return 2
    program = shutil.which(args[1])
    if program is None:
        print(f"sliced: error: command {args[1]!r} not found", file=sys.stderr)
        return 2
    try:
        shown = set_own_slice(int(args[0]))
    except GraphFileError as exc:
        print(f"sliced: error: {exc}", file=sys.stderr)
        return 2
    if shown is not None and shown != int(args[0]) * 1000:
        print(f"sliced: warning: asked for {args[0]} us, the kernel shows {shown / 1000:g} us", file=sys.stderr)
    os.execv(program, args[1:])
    return 0  # not reached: the command has replaced this process


if __name__ == "__main__":
    sys.exit(main())
