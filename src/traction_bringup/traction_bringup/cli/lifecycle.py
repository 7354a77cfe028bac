"""``traction lifecycle NODE [TRANSITION]``: a managed node's state, or one transition of it, over its
``lifecycle_msgs`` services (what ``ros2 lifecycle get / set`` do)."""

from __future__ import annotations

import argparse

from traction_runtime.strict_json import dumps as json_dumps

HELP = "a managed node's lifecycle state, or one transition (configure, activate, deactivate, cleanup, shutdown)"
TRANSITIONS = ("configure", "activate", "deactivate", "cleanup", "shutdown")


def build(p: argparse.ArgumentParser) -> None:
    p.add_argument("node", help="fully-qualified node name, e.g. /axle1/controller")
    p.add_argument("transition", nargs="?", choices=("get", *TRANSITIONS), default="get", help="default: get")
    p.add_argument("--timeout-s", type=float, default=10.0, help="bound on the wait for the node and its answer, s")
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    """Print the node's state (after the transition, if one was asked); exit 1 if the node refused it."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState

    from traction_bringup.cli._remote import call, cli_node, node_name
    from traction_runtime.validation import require_positive

    require_positive("--timeout-s", args.timeout_s)
    name, timeout_s = node_name(args.node), args.timeout_s
    with cli_node() as node:
        ok, message = True, ""
        if args.transition != "get":
            request = ChangeState.Request(transition=Transition(label=args.transition))
            ok = bool(call(node, ChangeState, f"{name}/change_state", request, timeout_s).success)
        state = str(call(node, GetState, f"{name}/get_state", GetState.Request(), timeout_s).current_state.label)
        if not ok:
            message = f"{args.transition} refused in state {state} (the node's log says why)"
    result = {"node": name, "transition": args.transition, "success": ok, "state": state, "message": message}
    print(json_dumps(result) if args.json else (f"{name}: {state}" + (f" ({message})" if message else "")))
    return 0 if ok else 1
