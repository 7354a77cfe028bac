"""``traction trigger SERVICE``: call a ``std_srvs/srv/Trigger`` service once, e.g. the estimator's
``/axle1/estimator/identify`` (what ``ros2 service call SERVICE std_srvs/srv/Trigger`` does)."""

from __future__ import annotations

import argparse

from traction_runtime.strict_json import dumps as json_dumps

HELP = "call a std_srvs/Trigger service once (e.g. /axle1/estimator/identify)"


def build(p: argparse.ArgumentParser) -> None:
    p.add_argument("service", help="fully-qualified service name, e.g. /axle1/estimator/identify")
    p.add_argument("--timeout-s", type=float, default=30.0, help="bound on the wait and the answer, s")
    p.add_argument("--json", action="store_true", help="print the answer as JSON")


def run(args: argparse.Namespace) -> int:
    """Print the service's answer; exit 1 if it answered ``success: false``."""
    from std_srvs.srv import Trigger

    from traction_bringup.cli._remote import call, cli_node, node_name
    from traction_runtime.validation import require_positive

    require_positive("--timeout-s", args.timeout_s)
    service = node_name(args.service)
    with cli_node() as node:
        res = call(node, Trigger, service, Trigger.Request(), args.timeout_s)
    out = {"service": service, "success": bool(res.success), "message": str(res.message)}
    print(json_dumps(out) if args.json else f"{'ok' if res.success else 'failed'}: {res.message}")
    return 0 if res.success else 1
