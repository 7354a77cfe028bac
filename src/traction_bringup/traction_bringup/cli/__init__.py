"""The ``traction`` command: one entry point for every user-facing tool.

One module per subcommand (``traction_bringup.cli.<command>``), each with ``HELP``, ``build(parser)`` and
``run(args) -> int``; :data:`COMMANDS` lists them in the order ``traction --help`` shows. Domain errors end
the command with exit code 2 and a one-line message, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from types import ModuleType

from traction_bringup import __version__
from traction_bringup.cli import (
    bridge,
    campaign,
    damping_limit,
    diff,
    estimate,
    graphs,
    group_control,
    identify,
    inspect,
    interfaces,
    lifecycle,
    modes,
    param,
    record,
    replay,
    report,
    rerun,
    resim,
    run,
    scenarios,
    trigger,
    watch,
)
from traction_bringup.cli._common import Handler
from traction_contract.errors import TractionError
from traction_runtime.strict_json import dumps as json_dumps
from traction_runtime.supervision import StopSignals

#: subcommand name -> its module
COMMANDS: dict[str, ModuleType] = {
    "report": report,
    "run": run,
    "scenarios": scenarios,
    "graphs": graphs,
    "replay": replay,
    "resim": resim,
    "diff": diff,
    "rerun": rerun,
    "inspect": inspect,
    "record": record,
    "interfaces": interfaces,
    "modes": modes,
    "identify": identify,
    "watch": watch,
    "bridge": bridge,
    "damping-limit": damping_limit,
    "group-control": group_control,
    "estimate": estimate,
    "campaign": campaign,
    "lifecycle": lifecycle,
    "param": param,
    "trigger": trigger,
}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="traction", description="Traction control node graph for electric locomotives."
    )
    parser.add_argument("--version", action="version", version=f"traction {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module in COMMANDS.items():
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.build(p)
        p.set_defaults(handler=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``traction`` command; returns the process exit code."""
    args = build_parser().parse_args(argv)
    handler: Handler = args.handler
    # SIGINT and SIGTERM always stop a command, even one started in the background of a script (which
    # inherits SIGINT ignored): `traction run` and `traction record` stop in order and return 130 / 143
    # themselves; the others get KeyboardInterrupt, finish their files in `finally`, and exit 130 / 143
    with StopSignals(raise_first=True) as stop:
        try:
            code = handler(args)
            # a command that caught the interrupt itself (watch) still reports which signal ended it
            return stop.exit_code if stop.requested and code == 0 else code
        except TractionError as exc:
            print(f"traction {args.command}: error: {exc}", file=sys.stderr)
            if getattr(args, "json", False):  # a script reading --json gets the error as JSON too
                print(json_dumps({"status": "error", "command": args.command, "error": str(exc), "exit_code": 2}))
            return 2
        except KeyboardInterrupt:
            print(f"traction {args.command}: interrupted ({stop.name or 'SIGINT'})", file=sys.stderr)
            return stop.exit_code or 130
