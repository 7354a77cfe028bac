"""``traction watch --vehicle``: every axle of a locomotive on one screen, and the vehicle's totals (rich).

:class:`VehicleWatchModel` keeps, per axle, the controller's state and last cause, its vibration envelope
(``controller/status``: the front end's T̃67 envelope, Fig. 6.1) against the passive readhesion's tolerance
band A_max, the indirect wheel's slip (``plant/state``: the simulated drive's; a real drive publishes none,
shown ``-``), and from ``vehicle/traction`` the axle's load and tractive force and the vehicle's tractive
effort demanded, applied and available. :func:`render_vehicle` draws it (pure, tested headless into a
recording console); :func:`run_vehicle_watch` subscribes - once ``vehicle/traction`` has said how many axles
there are, every axle's topics under ``/axle<i>/`` - and redraws at ``rate_hz``, as :mod:`traction_watch
<traction_bringup.watch>` does for one axle: best-effort shallow readers drained once per frame, the
statuses reliable and latched so that every state change is seen.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from rich.console import Group
from rich.table import Table
from rich.text import Text

from traction_bringup.watch import STALE_AFTER_S, STATE_STYLE, drain_subscriptions, frames, status_reader_qos
from traction_contract.errors import ParameterError

#: ControllerStatus.STATE_* by value
STATE_NAMES = {0: "GO", 1: "CAUTION", 2: "STOP", 3: "FAULT"}


@dataclass
class AxleView:
    """What the vehicle view shows of one axle."""

    state: int | None = None
    cause: str = ""
    vibration_envelope_nm: float = math.nan
    tolerance_band_nm: float = math.nan
    slip_m_s: float = math.nan
    load_n: float = math.nan
    tractive_force_n: float = math.nan


@dataclass
class VehicleWatchModel:
    """The latest values of a vehicle (filled by the ``on_*`` methods; ``clock`` dates arrivals)."""

    axles: list[AxleView] = field(default_factory=list)
    step: int = -1
    demanded_n: float = math.nan
    applied_n: float = math.nan
    available_n: float = math.nan
    clock: Callable[[], float] = time.monotonic
    last_arrival_s: float = math.nan

    def _axle(self, axle: int) -> AxleView:
        while len(self.axles) < axle:
            self.axles.append(AxleView())
        return self.axles[axle - 1]

    def on_traction(self, m: Any) -> None:
        """``vehicle/traction``: the totals, and each axle's load and force (the axle count with them)."""
        self.last_arrival_s = self.clock()
        self.step = int(m.step)
        self.demanded_n = m.tractive_effort_demanded_n
        self.applied_n = m.tractive_effort_applied_n
        self.available_n = m.tractive_effort_available_n
        for i, (load, force) in enumerate(zip(m.axle_loads_n, m.axle_tractive_forces_n, strict=True), start=1):
            row = self._axle(i)
            row.load_n, row.tractive_force_n = float(load), float(force)

    def on_status(self, axle: int, m: Any) -> None:
        """Axle ``axle``'s ``controller/status``."""
        self.last_arrival_s = self.clock()
        row = self._axle(axle)
        row.state, row.cause = int(m.state), str(m.transition_cause)
        row.vibration_envelope_nm, row.tolerance_band_nm = m.vibration_envelope_nm, m.tolerance_band_nm

    def on_state(self, axle: int, m: Any) -> None:
        """Axle ``axle``'s ``plant/state`` (the simulator's ground truth: its slip)."""
        self.last_arrival_s = self.clock()
        self._axle(axle).slip_m_s = m.indirect_wheel_slip_m_s

    def stale(self) -> bool:
        """Nothing arrived for :data:`~traction_bringup.watch.STALE_AFTER_S` (or ever)."""
        return not (self.clock() - self.last_arrival_s <= STALE_AFTER_S)


def _kilo(value: float, digits: int = 1) -> str:
    return "-" if not math.isfinite(value) else f"{value / 1e3:.{digits}f}"


def render_vehicle(model: VehicleWatchModel, title: str = "traction watch --vehicle") -> Group:
    """The vehicle's screen: a banner (LIVE / STALE), one row per axle, the tractive effort (pure)."""
    if model.stale():
        banner = Text(" STALE: no data (replay ended or graph stopped) ", style="bold white on magenta")
    else:
        banner = Text(" LIVE ", style="bold black on green")
    table = Table(title=f"{title}  step {model.step}", expand=True)
    for name in ("axle", "state", "T̃67 envelope kN·m", "band kN·m", "slip m/s", "load kN", "force kN", "last cause"):
        table.add_column(name, no_wrap=name != "last cause")
    for i, row in enumerate(model.axles, start=1):
        state = STATE_NAMES.get(row.state, "-") if row.state is not None else "-"
        envelope = _kilo(row.vibration_envelope_nm)
        over = math.isfinite(row.vibration_envelope_nm) and row.vibration_envelope_nm > row.tolerance_band_nm
        table.add_row(
            str(i),
            Text(state, style=STATE_STYLE.get(row.state, "") if row.state is not None else ""),
            Text(envelope, style="bold red" if over else ""),
            _kilo(row.tolerance_band_nm),
            "-" if not math.isfinite(row.slip_m_s) else f"{row.slip_m_s:.2f}",
            _kilo(row.load_n),
            _kilo(row.tractive_force_n),
            row.cause,
        )
    share = model.applied_n / model.available_n if model.available_n > 0 else math.nan
    totals = Text(
        f"tractive effort: {_kilo(model.applied_n, 0)} kN applied of {_kilo(model.available_n, 0)} kN available"
        + (f" ({share:.0%})" if math.isfinite(share) else "")
        + f", {_kilo(model.demanded_n, 0)} kN demanded"
    )
    return Group(banner, table, totals)


def run_vehicle_watch(rate_hz: float = 5.0, duration_s: float = 0.0, live: bool = True) -> VehicleWatchModel:
    """Subscribe and redraw until Ctrl-C (or ``duration_s``); returns the final model."""
    import rclpy
    from rclpy.context import Context
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from traction_msgs.msg import ControllerStatus, DriveTrainState, VehicleTraction

    from traction_bringup import CLI_ARGS
    from traction_contract import CONTROLLER_STATUS, PLANT_STATE, VEHICLE_TRACTION
    from traction_plant.vehicle_drive import axle_namespace

    if not (math.isfinite(rate_hz) and rate_hz >= 5.0):
        raise ParameterError(f"rate_hz must be >= 5, got {rate_hz!r}")
    model = VehicleWatchModel()
    ctx = Context()
    rclpy.init(args=CLI_ARGS, context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("traction_watch_vehicle", context=ctx)
    newest = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)
    status_qos = status_reader_qos()
    subs = [node.create_subscription(VehicleTraction, VEHICLE_TRACTION.resolve(""), model.on_traction, newest)]
    followed = 0

    def axle_callback(axle: int, on: Callable[[int, Any], None]) -> Callable[[Any], None]:
        return lambda m: on(axle, m)

    def follow_axles() -> None:  # once vehicle/traction has named the axles: theirs too
        nonlocal followed
        for axle in range(followed + 1, len(model.axles) + 1):
            ns = axle_namespace(axle)
            status = axle_callback(axle, model.on_status)
            state = axle_callback(axle, model.on_state)
            subs.append(node.create_subscription(ControllerStatus, CONTROLLER_STATUS.resolve(ns), status, status_qos))
            subs.append(node.create_subscription(DriveTrainState, PLANT_STATE.resolve(ns), state, newest))
        followed = len(model.axles)

    def take() -> None:
        drain_subscriptions(subs)
        follow_axles()

    try:
        frames(take, lambda: render_vehicle(model), rate_hz, duration_s, live)
    finally:
        for sub in subs:
            node.destroy_subscription(sub)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return model
