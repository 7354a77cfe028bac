"""``traction watch``: a live terminal view of one axle for operators (rich).

:class:`WatchModel` keeps the latest state from the topics (pure Python, no
ROS); :func:`render` turns it into a rich renderable (a pure function, tested
headless by rendering into a recording console of the operator's 160x50
terminal); :func:`run_watch` subscribes on a graph - a live ``traction run``
or a ``traction replay`` - and redraws at ``rate_hz`` (>= 5 Hz).

Shown: the data's age (LIVE, or STALE once nothing arrived for
:data:`STALE_AFTER_S` - a replay that ended, a graph that stopped), the
simulation time (the feedback's stamp), the state machine's state and its last
transition cause, the scheme, motor speed ω1 and T_e, the virtual T̃67 with a
sparkline of its last second, the **vibration envelope** - the controller's
own (``controller/status``: the front end's ``|x|`` of the band-passed T̃67,
low-passed and scaled by π/2, Fig. 6.1) - against the passive readhesion's
**tolerance band** ``A_max`` (Tab. 6.1: T_p* > 0 above it), the
adhesion-gradient estimate and recommendation, an alarm history (every state
change with its cause, every diagnostic that rose to WARN or ERROR, with the
simulation time), the monitor's latest histograms side by side, and the
diagnostics of the watched axle's nodes.

A viewer must not disturb the control loop, and must not take a core. It is
a sampling view, not a recorder (the recorder is the lossless
reader): the control-rate topics are read best-effort (a writer is never held
back) into shallow queues - ``drive/feedback`` keeps its newest sample
(:data:`FEEDBACK_DEPTH`), ``estimator/virtual_sensors`` its newest 10 ms
(:data:`VIRTUAL_SENSORS_DEPTH`: the samples behind the T̃67 sparkline, the
maximum of ``|T̃67|`` per column over the last :data:`T67_KEPT` samples taken) -
drained once per frame without the executor (no wait set rebuilt per message),
and the screen is redrawn by the frame loop only (no refresh thread). The
latched and slow topics are read whole: every state change reaches the alarm
history. ``benchmarks/watch.py`` measures its CPU against a per-message
executor and the DDS floor.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from typing import Any

from rich.console import Console, ConsoleOptions, Group, RenderResult
from rich.panel import Panel
from rich.segment import Segment
from rich.table import Table
from rich.text import Text

from traction_bringup import CLI_ARGS
from traction_contract.errors import ParameterError
from traction_controller import schemes
from traction_runtime.timebase import stamp_seconds

STATES = {0: "GO", 1: "PROCEED WITH CAUTION", 2: "STOP", 3: "FAULT"}
STATE_STYLE = {0: "bold green", 1: "bold yellow", 2: "bold red", 3: "bold white on red"}
RECOMMENDATIONS = {0: "no action", 1: "attention", 2: "T_p evaluation", 3: "T_r reduction"}
LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
LEVEL_STYLE = {0: "green", 1: "yellow", 2: "bold red", 3: "magenta"}
SPARK = "▁▂▃▄▅▆▇█"
#: no message for this long (wall time) and the screen says STALE
STALE_AFTER_S = 1.0
#: a node's diagnostics (published every second) not renewed for this long are shown STALE, s
DIAGNOSTICS_STALE_AFTER_S = 3.0
#: alarm history entries kept (the newest shown first)
ALARMS_KEPT = 8
#: ``drive/feedback`` samples queued between two frames: the newest is shown
FEEDBACK_DEPTH = 1
#: ``estimator/virtual_sensors`` samples queued between two frames (the newest 10 ms at 1 kHz)
VIRTUAL_SENSORS_DEPTH = 10
#: T̃67 samples kept for the sparkline (10 s at the 5 Hz redraw)
T67_KEPT = 500


@dataclass(frozen=True)
class Alarm:
    """One line of the alarm history: what changed, why, and when (simulation time, s)."""

    sim_time_s: float
    level: int
    what: str
    cause: str


@dataclass
class WatchModel:
    """Latest values of one axle (filled by the ``on_*`` methods).

    ``clock`` is the wall clock that dates arrivals (``time.monotonic``; tests inject one).
    """

    step: int = -1
    sim_time_s: float = math.nan
    motor_speed_rad_s: float = math.nan
    electromagnetic_torque_nm: float = math.nan
    t67_nm: deque[float] = field(default_factory=lambda: deque(maxlen=T67_KEPT))
    state: int | None = None
    cause: str = ""
    scheme: int | None = None
    gradient_s_m: float = math.nan
    sigma_1_s: float = math.nan
    tp_nm: float = math.nan
    recommendation: int | None = None
    kappa: float = math.nan
    vibration_envelope_nm: float = math.nan
    tolerance_band_nm: float = math.nan
    histograms: dict[str, tuple[list[float], list[float], str]] = field(default_factory=dict)
    #: each histogram's (underflow, overflow): what lies outside its bins
    outside: dict[str, tuple[float, float]] = field(default_factory=dict)
    diagnostics: dict[str, tuple[int, str]] = field(default_factory=dict)
    alarms: deque[Alarm] = field(default_factory=lambda: deque(maxlen=ALARMS_KEPT))
    messages: int = 0
    #: the axle watched: only its nodes' diagnostics are shown (names ``<fqn>: <finding>``; '' = every node)
    namespace: str = ""
    clock: Callable[[], float] = time.monotonic
    #: wall time of the last message (``clock``); NaN before the first
    last_arrival_s: float = math.nan
    #: wall time of the last ``controller/status`` (a controller that stops is stale on its own)
    last_status_s: float = math.nan
    #: wall time each node's diagnostic was last renewed, by name
    diagnostics_seen_s: dict[str, float] = field(default_factory=dict)
    #: the slow panels as drawn, by content and width (see ``_Frozen``)
    drawn: dict[Any, list[list[Segment]]] = field(default_factory=dict, repr=False)

    @property
    def prefix(self) -> str:
        """What the watched axle's node names start with (``/axle1/``; '' when every node is watched)."""
        return f"{self.namespace.rstrip('/')}/" if self.namespace.strip("/") else ""

    def _arrived(self) -> None:
        self.messages += 1
        self.last_arrival_s = self.clock()

    @staticmethod
    def _stamp_s(m: Any) -> float:
        s = m.header.stamp
        return stamp_seconds(s.sec, s.nanosec)

    def on_feedback(self, m: Any) -> None:
        """``drive/feedback``: the step, its simulation time (the stamp), ω1 and T_e."""
        self.step = int(m.step)
        self.sim_time_s = self._stamp_s(m)
        self.motor_speed_rad_s = float(m.motor_speed_rad_s)
        self.electromagnetic_torque_nm = float(m.electromagnetic_torque_nm)
        self._arrived()

    def on_virtual(self, m: Any) -> None:
        """``estimator/virtual_sensors``."""
        self.t67_nm.append(float(m.wheelset_shaft_torque_nm))
        self._arrived()

    def on_status(self, m: Any) -> None:
        """``controller/status``; a state change goes to the alarm history with its cause."""
        state = int(m.state)
        if state != self.state and (self.state is not None or state != 0):
            self.alarms.appendleft(
                Alarm(
                    self._stamp_s(m),
                    0 if state == 0 else 1 if state == 1 else 2,
                    STATES.get(state, str(state)),
                    str(m.transition_cause),
                )
            )
        self.state, self.cause, self.scheme = state, str(m.transition_cause), int(m.scheme)
        self.gradient_s_m = float(m.adhesion_gradient_estimate_s_m)
        self.sigma_1_s = float(m.closed_loop_damping_1_s)
        self.tp_nm = float(m.passive_torque_reduction_nm)
        self.recommendation = int(m.recommendation)
        self.kappa = float(m.sliding_factor)
        self.vibration_envelope_nm = float(m.vibration_envelope_nm)
        self.tolerance_band_nm = float(m.tolerance_band_nm)
        self._arrived()
        self.last_status_s = self.last_arrival_s

    def on_histogram(self, topic: str, m: Any) -> None:
        """``monitor/*`` histograms (1-D view: summed over y for 2-D)."""
        edges = list(m.bin_edges)
        counts = list(m.counts)
        nx = max(len(edges) - 1, 0)
        if nx and len(counts) > nx:
            ny = len(counts) // nx
            counts = [sum(counts[i * ny : (i + 1) * ny]) for i in range(nx)]
        name = topic.rsplit("/", 1)[-1]
        self.histograms[name] = (edges, counts, str(m.unit))
        self.outside[name] = (float(m.underflow), float(m.overflow))
        self._arrived()

    def on_diagnostics(self, m: Any) -> None:
        """``/diagnostics`` of the watched namespace's nodes; one that rises to WARN or ERROR is an alarm."""
        prefix = self.prefix
        for st in m.status:
            name = str(st.name)
            if prefix and not name.startswith(prefix):
                continue  # another axle's
            level = st.level if isinstance(st.level, int) else int.from_bytes(bytes(st.level), "little")
            before = self.diagnostics.get(name, (0, ""))[0]
            if level in (1, 2) and level > before:
                self.alarms.appendleft(Alarm(self.sim_time_s, level, name, str(st.message)))
            self.diagnostics[name] = (level, str(st.message))
            self.diagnostics_seen_s[name] = self.clock()
        self._arrived()

    def status_age_s(self) -> float:
        """Wall time since the last ``controller/status`` (``inf`` before the first)."""
        return math.inf if math.isnan(self.last_status_s) else self.clock() - self.last_status_s

    def status_stale(self) -> bool:
        """The controller's status stopped coming (the controller stopped, the rest may go on)."""
        return self.state is not None and self.status_age_s() > STALE_AFTER_S

    def shown_diagnostics(self) -> dict[str, tuple[int, str]]:
        """The diagnostics as shown: one not renewed for :data:`DIAGNOSTICS_STALE_AFTER_S` is STALE (level 3)
        with its age, whatever it last said."""
        now = self.clock()
        out = {}
        for name, (level, msg) in self.diagnostics.items():
            age = now - self.diagnostics_seen_s.get(name, now)
            out[name] = (
                (3, f"no diagnostics for {age:.0f} s (last: {msg})")
                if age > DIAGNOSTICS_STALE_AFTER_S
                else (level, msg)
            )
        return out

    def age_s(self) -> float:
        """Wall time since the last message (``inf`` before the first)."""
        return math.inf if math.isnan(self.last_arrival_s) else self.clock() - self.last_arrival_s

    def stale(self) -> bool:
        """Nothing arrived for :data:`STALE_AFTER_S`: the screen no longer shows a live graph."""
        return self.age_s() > STALE_AFTER_S


def _fmt(v: float, unit: str, scale: float = 1.0, digits: int = 1) -> str:
    return "-" if not math.isfinite(v) else f"{v / scale:.{digits}f} {unit}".rstrip()


def _spark(values: list[float], width: int = 50) -> str:
    if len(values) < 2:
        return ""
    step = max(1, len(values) // width)
    pts = [max(abs(x) for x in values[i : i + step]) for i in range(0, len(values), step)][-width:]
    top = max(pts) or 1.0
    return "".join(SPARK[min(len(SPARK) - 1, int(p / top * (len(SPARK) - 1)))] for p in pts)


def _gauge(value: float, band: float, width: int = 30) -> Text:
    """The envelope against the tolerance band: the band is the gauge's middle, beyond it red."""
    if not (math.isfinite(value) and math.isfinite(band) and band > 0):
        return Text("")
    filled = min(width, round(value / (2.0 * band) * width))
    half = width // 2
    text = Text("[")
    text.append("█" * min(filled, half), style="green")
    text.append("█" * max(0, filled - half), style="bold red")
    text.append("·" * (width - filled))
    text.append("]")
    return text


def _bars(
    edges: list[float],
    counts: list[float],
    unit: str,
    width: int = 20,
    rows: int = 8,
    outside: tuple[float, float] = (0.0, 0.0),
) -> Text:
    """A histogram as bars (bins grouped to ``rows``), and what lies ``outside`` (below, above) its edges."""
    text = Text(no_wrap=True, overflow="ellipsis")
    if not counts:
        return Text("(empty)")
    unit = "" if unit.strip() in ("", "1") else unit  # dimensionless: no unit printed
    nb = len(counts)
    group = max(1, math.ceil(nb / rows))
    sums = [sum(counts[i : i + group]) for i in range(0, nb, group)]
    top = max(sums) or 1.0
    for j, c in enumerate(sums):
        lo = edges[j * group]
        text.append(f"{lo:>9.3g} {unit:4s} ")
        text.append("█" * round(c / top * width), style="cyan")
        text.append(f" {c:g}\n")
    below, above = outside
    if below or above:
        text.append(f"outside: {below:g} below {edges[0]:g}, {above:g} above {edges[-1]:g} {unit}", style="yellow")
    return text


def _status_panel(model: WatchModel, title: str) -> Panel:
    """The fast-changing values, one ``label  value`` line each (a Text: a table costs twice per frame)."""
    body = Text(no_wrap=True, overflow="ellipsis")

    def row(label: str, value: str | Text) -> None:
        body.append(f"{label:>14s}  ", style="bold")
        body.append_text(value) if isinstance(value, Text) else body.append(value)
        body.append("\n")

    state = "-" if model.state is None else STATES.get(model.state, str(model.state))
    if model.status_stale():
        row("state", Text(f"{state} (stale: no controller/status for {model.status_age_s():.1f} s)", style="magenta"))
    else:
        row("state", Text(state, style=STATE_STYLE.get(model.state or 0, "")))
    row("cause", model.cause or "-")
    entry = None if model.scheme is None else schemes.by_status_code(model.scheme)
    row("scheme", "-" if model.scheme is None else str(model.scheme) if entry is None else entry.title)
    row("sim time", f"{_fmt(model.sim_time_s, 's', 1.0, 3)}   step {model.step if model.step >= 0 else '-'}")
    row(
        "ω1 / T_e",
        f"{_fmt(model.motor_speed_rad_s, 'rad/s')}   {_fmt(model.electromagnetic_torque_nm, 'kN·m', 1e3, 2)}",
    )
    last = model.t67_nm[-1] if model.t67_nm else math.nan
    row("T̃67", f"{_fmt(last, 'kN·m', 1e3)}   {_spark(list(model.t67_nm), 40)}")
    env = Text(f"{_fmt(model.vibration_envelope_nm, 'kN·m', 1e3)} ")
    env.append_text(_gauge(model.vibration_envelope_nm, model.tolerance_band_nm))
    env.append(f" tolerance band {_fmt(model.tolerance_band_nm, 'kN·m', 1e3)}")
    row("envelope", env)
    row("dμ/dΔv", f"{_fmt(model.gradient_s_m, 's/m', 1.0, 3)}   σ_cl {_fmt(model.sigma_1_s, '1/s')}")
    rec = "-" if model.recommendation is None else RECOMMENDATIONS.get(model.recommendation, "?")
    row("recommendation", f"{rec}   T_p* {_fmt(model.tp_nm, 'kN·m', 1e3, 2)}   κ {_fmt(model.kappa, '', 1.0, 2)}")
    body.rstrip()
    return Panel(body, title=title)


def _alarm_panel(model: WatchModel) -> Panel:
    """Each alarm: its time and what on one line, its cause in full below (wrapped, never cut)."""
    table = Table(box=None, padding=(0, 1), expand=True, show_header=False)
    table.add_column("sim time", width=9, no_wrap=True, justify="right")
    table.add_column("alarm", ratio=1, overflow="fold")
    for a in model.alarms:
        text = Text(a.what, style=LEVEL_STYLE.get(a.level, ""))
        text.append(f"\n{a.cause}", style="")
        table.add_row(_fmt(a.sim_time_s, "s", 1.0, 2), text)
    return Panel(table, title=f"alarm history (newest first, {ALARMS_KEPT} kept)")


class _Frozen:
    """A renderable drawn once per (content, width) and replayed from its lines: the slow panels (alarms,
    histograms, diagnostics) change about once a second, the screen is redrawn at 5 Hz or more."""

    def __init__(self, store: dict[Any, list[list[Segment]]], key: Hashable, build: Callable[[], Any]) -> None:
        self.store, self.key, self.build = store, key, build

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        key = (self.key, options.max_width)
        lines = self.store.get(key)
        if lines is None:
            if len(self.store) > 16:
                self.store.clear()
            lines = self.store[key] = console.render_lines(self.build(), options, pad=False)
        for line in lines:
            yield from line
            yield Segment.line()


def _slow_key(model: WatchModel) -> Hashable:
    hists = tuple((n, tuple(e), tuple(c), u, model.outside.get(n)) for n, (e, c, u) in sorted(model.histograms.items()))
    return hists, tuple(sorted(model.shown_diagnostics().items())), model.namespace


def _slow_panels(model: WatchModel) -> Group:
    panels: list[Any] = []
    if model.histograms:
        hist = Table.grid(expand=True)
        items = sorted(model.histograms.items())
        for _ in items:
            hist.add_column(ratio=1)
        hist.add_row(
            *(
                Panel(_bars(e, c, u, outside=model.outside.get(name, (0.0, 0.0))), title=name)
                for name, (e, c, u) in items
            )
        )
        panels.append(hist)
    diag = Table(box=None, padding=(0, 1), expand=True)
    diag.add_column("level", width=5, no_wrap=True)
    diag.add_column("name", ratio=2, no_wrap=True, overflow="ellipsis")
    diag.add_column("message", ratio=5, no_wrap=True, overflow="ellipsis")
    prefix = model.prefix
    for name, (level, msg) in sorted(model.shown_diagnostics().items()):
        shown = name[len(prefix) :] if prefix else name
        diag.add_row(Text(LEVELS.get(level, str(level)), style=LEVEL_STYLE.get(level, "")), shown, msg)
    panels.append(Panel(diag, title=f"diagnostics {model.namespace or '(every node)'}"))
    return Group(*panels)


def render(model: WatchModel, title: str = "traction watch") -> Group:
    """The screen for ``model`` (pure but for the model's clock); fits the operator's 160x50 terminal with
    a dozen diagnostics: status beside the alarm history, the histograms side by side, the diagnostics below."""
    age = model.age_s()
    if model.stale():
        since = "no data yet" if math.isinf(age) else f"no data for {age:.1f} s (replay ended or graph stopped)"
        banner = Text(f" STALE: {since} ", style="bold white on magenta")
    else:
        banner = Text(" LIVE ", style="bold black on green")
    head = Table.grid(expand=True)
    head.add_column(ratio=3)
    head.add_column(ratio=2)
    head.add_row(_status_panel(model, title), _Frozen(model.drawn, tuple(model.alarms), lambda: _alarm_panel(model)))
    slow = _Frozen(model.drawn, _slow_key(model), lambda: _slow_panels(model))
    return Group(banner, head, slow)


def drain_subscriptions(subscriptions: list[Any]) -> None:
    """Take every queued message of each subscription and hand it to its callback (no executor)."""
    for sub in subscriptions:
        with sub.handle:
            while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                sub.callback(taken[0])


def status_reader_qos() -> Any:
    """A viewer's reader of ``controller/status``: reliable, transient local, depth 50, so that every state
    change between two frames reaches the alarm history (and the latched last one at join)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        depth=50,
        history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


def frames(take: Callable[[], None], draw: Callable[[], Any], rate_hz: float, duration_s: float, live: bool) -> None:
    """The viewers' frame loop until ``duration_s`` (0: until Ctrl-C): every ``1 / rate_hz`` ``take()`` what
    arrived and redraw ``draw()`` on the alternate screen (``live``: this loop alone redraws it; rich's Live
    re-renders 3x the cost per frame), or, not ``live``, print the last frame once at the end."""
    console = Console()
    period = 1.0 / rate_hz
    t_end = time.monotonic() + duration_s if duration_s > 0 else math.inf
    try:
        if live:
            with console.screen(hide_cursor=True) as screen:
                screen.update(draw())
                while time.monotonic() < t_end:
                    time.sleep(max(0.0, min(period, t_end - time.monotonic())))
                    take()
                    screen.update(draw())
        else:
            while time.monotonic() < t_end:
                time.sleep(max(0.0, min(period, t_end - time.monotonic())))
                take()
            console.print(draw())
    except KeyboardInterrupt:
        pass


def run_watch(namespace: str = "", rate_hz: float = 5.0, duration_s: float = 0.0, live: bool = True) -> WatchModel:
    """Subscribe and redraw until Ctrl-C (or ``duration_s``); returns the final model."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from traction_msgs.msg import ControllerStatus, DriveFeedback, Histogram, VirtualSensors

    from traction_contract import (
        CONTROLLER_STATUS,
        DIAGNOSTICS,
        DRIVE_FEEDBACK,
        GRADIENT_SPECTRUM,
        LATCHED_QOS,
        LOAD_CYCLES,
        LOAD_SPECTRUM,
        VIRTUAL_SENSORS,
    )

    if not (math.isfinite(rate_hz) and rate_hz >= 5.0):
        raise ParameterError(f"rate_hz must be >= 5, got {rate_hz!r}")
    ns = namespace.rstrip("/")
    model = WatchModel(namespace=ns)
    ctx = Context()
    rclpy.init(args=CLI_ARGS, context=ctx, signal_handler_options=SignalHandlerOptions.NO)  # SIGINT / SIGTERM: cli.main
    node = rclpy.create_node("traction_watch", context=ctx)
    # a viewer never holds a writer back: best effort, shallow (volatile)
    fb_qos, vs_qos = (
        QoSProfile(depth=d, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)
        for d in (FEEDBACK_DEPTH, VIRTUAL_SENSORS_DEPTH)
    )
    diag_qos = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
    status_qos = status_reader_qos()
    subs = [
        node.create_subscription(DriveFeedback, DRIVE_FEEDBACK.resolve(ns), model.on_feedback, fb_qos),
        node.create_subscription(VirtualSensors, VIRTUAL_SENSORS.resolve(ns), model.on_virtual, vs_qos),
        node.create_subscription(ControllerStatus, CONTROLLER_STATUS.resolve(ns), model.on_status, status_qos),
        node.create_subscription(DiagnosticArray, DIAGNOSTICS.name, model.on_diagnostics, diag_qos),
    ]
    for h in (LOAD_SPECTRUM, GRADIENT_SPECTRUM, LOAD_CYCLES):
        topic = h.resolve(ns)
        subs.append(node.create_subscription(Histogram, topic, _histogram_callback(model, topic), LATCHED_QOS))
    title = f"traction watch {ns or '/'}"
    try:
        frames(lambda: drain_subscriptions(subs), lambda: render(model, title), rate_hz, duration_s, live)
    finally:
        for sub in subs:
            node.destroy_subscription(sub)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return model


def _histogram_callback(model: WatchModel, topic: str) -> Callable[[Any], None]:
    return lambda m: model.on_histogram(topic, m)
