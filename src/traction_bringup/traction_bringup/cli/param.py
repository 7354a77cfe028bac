"""``traction param NODE get NAME`` / ``set NAME VALUE`` / ``list``: a running node's parameters over its
``rcl_interfaces`` services (what ``ros2 param get / set / list`` do)."""

from __future__ import annotations

import argparse
from typing import Any

import yaml

from traction_contract.errors import ParameterError
from traction_runtime.strict_json import dumps as json_dumps

HELP = "get, set or list a running node's parameters (a refused set says why)"


def build(p: argparse.ArgumentParser) -> None:
    p.add_argument("node", help="fully-qualified node name, e.g. /axle1/controller")
    p.add_argument("action", choices=("get", "set", "list"))
    p.add_argument("name", nargs="?", default="", help="parameter name (get, set)")
    p.add_argument("value", nargs="?", default=None, help="set: the value, as YAML (modal_state, 1500.0, [0, 1])")
    p.add_argument("--timeout-s", type=float, default=10.0, help="bound on the wait for the node and its answer, s")
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def _value(text: str) -> Any:
    """A parameter value from YAML text, as ``ros2 param set`` reads it."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ParameterError(f"value {text!r} is not YAML: {exc}") from None


def run(args: argparse.Namespace) -> int:
    """Print the parameter(s); exit 1 if the node refused a set (its reason printed)."""
    from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
    from rclpy.parameter import Parameter, parameter_value_to_python

    from traction_bringup.cli._remote import call, cli_node, node_name
    from traction_runtime.validation import require_positive

    require_positive("--timeout-s", args.timeout_s)
    name, timeout_s = node_name(args.node), args.timeout_s
    if args.action in ("get", "set") and not args.name:
        raise ParameterError(f"traction param {args.action}: name the parameter")
    if args.action == "set" and args.value is None:
        raise ParameterError("traction param set: give the value")
    with cli_node() as node:
        if args.action == "list":
            listed = call(node, ListParameters, f"{name}/list_parameters", ListParameters.Request(), timeout_s)
            names = sorted(listed.result.names)
            print(json_dumps({"node": name, "parameters": names}) if args.json else "\n".join(names))
            return 0
        if args.action == "get":
            request = GetParameters.Request(names=[args.name])
            res = call(node, GetParameters, f"{name}/get_parameters", request, timeout_s)
            value = parameter_value_to_python(res.values[0]) if res.values else None
            if not res.values or res.values[0].type == 0:  # PARAMETER_NOT_SET
                raise ParameterError(f"{name} has no parameter {args.name!r} (traction param {name} list)")
            print(json_dumps({"node": name, "name": args.name, "value": value}) if args.json else f"{value}")
            return 0
        msg = Parameter(args.name, value=_value(args.value)).to_parameter_msg()
        result = call(node, SetParameters, f"{name}/set_parameters", SetParameters.Request(parameters=[msg]), timeout_s)
        ok, reason = bool(result.results[0].successful), str(result.results[0].reason)
    out = {"node": name, "name": args.name, "value": _value(args.value), "success": ok, "reason": reason}
    print(json_dumps(out) if args.json else (f"set {args.name}" if ok else f"refused: {reason}"))
    return 0 if ok else 1
