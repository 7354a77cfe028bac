"""``traction watch``: a live terminal view of one axle for operators (rich).

:class:`WatchModel` keeps the latest state from the topics (pure Python, no
ROS); :func:`render` turns it into a rich renderable (a pure function, so it is
tested headless by rendering into a recording console); :func:`run_watch`
subscribes on a graph - a live ``traction run`` or a ``traction replay`` - and
refreshes the screen at ``rate_hz`` (>= 5 Hz).

Shown: the state machine's state and its last transition cause, the scheme,
motor speed ω1 and T_e, the virtual T67 with its envelope (and a sparkline of
the last second), the adhesion-gradient estimate and recommendation, the
monitor's latest histograms as bars, and the maintenance diagnostics.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from rich.console import Group
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

STATES = {0: "GO", 1: "PROCEED WITH CAUTION", 2: "STOP", 3: "FAULT"}
STATE_STYLE = {0: "bold green", 1: "bold yellow", 2: "bold red", 3: "bold white on red"}
RECOMMENDATIONS = {0: "no action", 1: "attention", 2: "T_p evaluation", 3: "T_r reduction"}
SCHEMES = {0: "standard PI", 1: "modal state", 2: "virtual absorber", 3: "virtual filters", 4: "passive"}
LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
SPARK = "▁▂▃▄▅▆▇█"


@dataclass
class WatchModel:
    """Latest values of one axle (filled by the ``on_*`` methods)."""

    window: int = 1000
    step: int = -1
    motor_speed_rad_s: float = math.nan
    electromagnetic_torque_nm: float = math.nan
    t67_nm: deque[float] = field(default_factory=lambda: deque(maxlen=1000))
    state: int | None = None
    cause: str = ""
    scheme: int | None = None
    gradient_s_m: float = math.nan
    sigma_1_s: float = math.nan
    tp_nm: float = math.nan
    recommendation: int | None = None
    kappa: float = math.nan
    histograms: dict[str, tuple[list[float], list[float], str]] = field(default_factory=dict)
    diagnostics: dict[str, tuple[int, str]] = field(default_factory=dict)
    messages: int = 0
    #: the axle watched: only its nodes' diagnostics are shown (names ``<fqn>: <finding>``; '' = every node)
    namespace: str = ""

    def on_feedback(self, m: Any) -> None:
        """``drive/feedback``."""
        self.step = int(m.step)
        self.motor_speed_rad_s = float(m.motor_speed_rad_s)
        self.electromagnetic_torque_nm = float(m.electromagnetic_torque_nm)
        self.messages += 1

    def on_virtual(self, m: Any) -> None:
        """``estimator/virtual_sensors``."""
        self.t67_nm.append(float(m.wheelset_shaft_torque_nm))
        self.messages += 1

    def on_status(self, m: Any) -> None:
        """``controller/status``."""
        self.state, self.cause, self.scheme = int(m.state), str(m.transition_cause), int(m.scheme)
        self.gradient_s_m = float(m.adhesion_gradient_estimate_s_m)
        self.sigma_1_s = float(m.closed_loop_damping_1_s)
        self.tp_nm = float(m.passive_torque_reduction_nm)
        self.recommendation = int(m.recommendation)
        self.kappa = float(m.sliding_factor)
        self.messages += 1

    def on_histogram(self, topic: str, m: Any) -> None:
        """``monitor/*`` histograms (1-D view: summed over y for 2-D)."""
        edges = list(m.bin_edges)
        counts = list(m.counts)
        nx = max(len(edges) - 1, 0)
        if nx and len(counts) > nx:
            ny = len(counts) // nx
            counts = [sum(counts[i * ny : (i + 1) * ny]) for i in range(nx)]
        self.histograms[topic.rsplit("/", 1)[-1]] = (edges, counts, str(m.unit))
        self.messages += 1

    def on_diagnostics(self, m: Any) -> None:
        """``/diagnostics`` of the watched namespace's nodes."""
        prefix = f"{self.namespace.rstrip('/')}/" if self.namespace.strip("/") else ""
        for st in m.status:
            if prefix and not str(st.name).startswith(prefix):
                continue  # another axle's
            level = st.level if isinstance(st.level, int) else int.from_bytes(bytes(st.level), "little")
            self.diagnostics[str(st.name)] = (level, str(st.message))
        self.messages += 1

    def envelope_nm(self) -> float:
        """Half the peak-to-peak of the buffered T~67 around its mean (the last ``window`` samples)."""
        if len(self.t67_nm) < 2:
            return math.nan
        return 0.5 * (max(self.t67_nm) - min(self.t67_nm))


def _fmt(v: float, unit: str, scale: float = 1.0, digits: int = 1) -> str:
    return "-" if not math.isfinite(v) else f"{v / scale:.{digits}f} {unit}"


def _spark(values: list[float], width: int = 50) -> str:
    if len(values) < 2:
        return ""
    step = max(1, len(values) // width)
    pts = [max(abs(x) for x in values[i : i + step]) for i in range(0, len(values), step)][-width:]
    top = max(pts) or 1.0
    return "".join(SPARK[min(len(SPARK) - 1, int(p / top * (len(SPARK) - 1)))] for p in pts)


def _bars(edges: list[float], counts: list[float], unit: str, width: int = 30, rows: int = 8) -> Text:
    text = Text()
    if not counts:
        return Text("(empty)")
    nb = len(counts)
    group = max(1, math.ceil(nb / rows))
    sums = [sum(counts[i : i + group]) for i in range(0, nb, group)]
    top = max(sums) or 1.0
    for j, c in enumerate(sums):
        lo = edges[j * group]
        text.append(f"{lo:>10.3g} {unit:4s} ")
        text.append("█" * round(c / top * width), style="cyan")
        text.append(f" {c:g}\n")
    return text


def render(model: WatchModel, title: str = "traction watch") -> Group:
    """The screen for ``model`` (pure)."""
    top = Table.grid(padding=(0, 2))
    top.add_column(justify="right", style="bold")
    top.add_column()
    state = "-" if model.state is None else STATES.get(model.state, str(model.state))
    top.add_row("state", Text(state, style=STATE_STYLE.get(model.state or 0, "")))
    top.add_row("cause", model.cause or "-")
    top.add_row("scheme", "-" if model.scheme is None else SCHEMES.get(model.scheme, str(model.scheme)))
    top.add_row("step", str(model.step) if model.step >= 0 else "-")
    top.add_row("ω1", _fmt(model.motor_speed_rad_s, "rad/s"))
    top.add_row("T_e", _fmt(model.electromagnetic_torque_nm, "kN·m", 1e3, 2))
    last = model.t67_nm[-1] if model.t67_nm else math.nan
    top.add_row("T̃67", f"{_fmt(last, 'kN·m', 1e3)}   envelope {_fmt(model.envelope_nm(), 'kN·m', 1e3)}")
    top.add_row("", _spark(list(model.t67_nm)))
    top.add_row("dμ/dΔv", f"{_fmt(model.gradient_s_m, 's/m', 1.0, 3)}   σ_cl {_fmt(model.sigma_1_s, '1/s')}")
    rec = "-" if model.recommendation is None else RECOMMENDATIONS.get(model.recommendation, "?")
    top.add_row(
        "recommendation", f"{rec}   T_p* {_fmt(model.tp_nm, 'kN·m', 1e3, 2)}   κ {_fmt(model.kappa, '', 1.0, 2)}"
    )
    panels: list[Any] = [Panel(top, title=title)]
    for name, (edges, counts, unit) in sorted(model.histograms.items()):
        panels.append(Panel(_bars(edges, counts, unit), title=name))
    diag = Table("level", "name", "message", box=None)
    for name, (level, msg) in sorted(model.diagnostics.items()):
        diag.add_row(LEVELS.get(level, str(level)), name, msg)
    panels.append(Panel(diag, title="diagnostics"))
    return Group(*panels)


def _histogram_callback(model: WatchModel, topic: str) -> Any:
    return lambda m: model.on_histogram(topic, m)


def run_watch(namespace: str = "", rate_hz: float = 5.0, duration_s: float = 0.0, live: bool = True) -> WatchModel:
    """Subscribe and redraw until Ctrl-C (or ``duration_s``); returns the final model."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rich.console import Console
    from rich.live import Live
    from traction_msgs.msg import ControllerStatus, DriveFeedback, Histogram, VirtualSensors

    from traction_contract import (
        CONTROLLER_STATUS,
        DIAGNOSTICS,
        DRIVE_FEEDBACK,
        GRADIENT_SPECTRUM,
        LATCHED_QOS,
        LOAD_CYCLES,
        LOAD_SPECTRUM,
        STATUS_QOS,
        VIRTUAL_SENSORS,
    )

    if not (math.isfinite(rate_hz) and rate_hz >= 5.0):
        raise ValueError(f"rate_hz must be >= 5, got {rate_hz!r}")
    ns = namespace.rstrip("/")
    model = WatchModel(namespace=ns)
    ctx = Context()
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)  # SIGINT / SIGTERM: cli.main
    node = rclpy.create_node("traction_watch", context=ctx)
    feed_qos = STATUS_QOS  # volatile, reliable, shallow: a live view, not a recorder
    node.create_subscription(DriveFeedback, DRIVE_FEEDBACK.resolve(ns), model.on_feedback, feed_qos)
    node.create_subscription(VirtualSensors, VIRTUAL_SENSORS.resolve(ns), model.on_virtual, feed_qos)
    node.create_subscription(ControllerStatus, CONTROLLER_STATUS.resolve(ns), model.on_status, LATCHED_QOS)
    for h in (LOAD_SPECTRUM, GRADIENT_SPECTRUM, LOAD_CYCLES):
        topic = h.resolve(ns)
        node.create_subscription(Histogram, topic, _histogram_callback(model, topic), LATCHED_QOS)
    node.create_subscription(DiagnosticArray, DIAGNOSTICS.name, model.on_diagnostics, feed_qos)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    console = Console()
    period = 1.0 / rate_hz
    t_end = time.monotonic() + duration_s if duration_s > 0 else math.inf
    title = f"traction watch {ns or '/'}"
    try:
        if live:
            with Live(render(model, title), console=console, refresh_per_second=rate_hz) as screen:
                while time.monotonic() < t_end:
                    t_next = time.monotonic() + period
                    while time.monotonic() < t_next:
                        executor.spin_once(timeout_sec=max(0.0, t_next - time.monotonic()))
                    screen.update(render(model, title))
        else:
            while time.monotonic() < t_end:
                executor.spin_once(timeout_sec=period)
            console.print(render(model, title))
    except KeyboardInterrupt:
        pass
    finally:
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return model
