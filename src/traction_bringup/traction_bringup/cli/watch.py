"""``traction watch``: live terminal view of one axle: state, torques, virtual T67, histograms, diagnostics."""

from __future__ import annotations

import argparse

HELP = "live terminal view of one axle: state, torques, virtual T67, histograms, diagnostics"


def build(p: argparse.ArgumentParser) -> None:
    p.add_argument("--namespace", default="", help="axle namespace, e.g. /axle1")
    p.add_argument("--vehicle", action="store_true", help="a locomotive: every axle on one screen, and its totals")
    p.add_argument("--rate-hz", type=float, default=5.0, help="screen refresh rate (>= 5 Hz)")
    p.add_argument("--duration-s", type=float, default=0.0, help="stop after this long (0 = until Ctrl-C)")
    p.add_argument("--plain", action="store_true", help="no live screen: print the final view once (logs, tests)")


def run(args: argparse.Namespace) -> int:
    """Live terminal view of the running graph (or of a replay)."""
    from traction_bringup.watch import run_watch

    if args.rate_hz < 5.0:
        from traction_contract.errors import ParameterError

        raise ParameterError(f"--rate-hz must be >= 5, got {args.rate_hz}")
    if args.vehicle:
        from traction_bringup.vehicle_watch import run_vehicle_watch

        if args.namespace:
            from traction_contract.errors import ParameterError

            raise ParameterError(
                f"--vehicle shows every axle (/axle1, /axle2, ...): no --namespace, got {args.namespace}"
            )
        run_vehicle_watch(args.rate_hz, args.duration_s, live=not args.plain)
        return 0
    run_watch(args.namespace, args.rate_hz, args.duration_s, live=not args.plain)
    return 0
