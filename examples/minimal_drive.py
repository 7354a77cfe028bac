"""A minimal external drive for the control unit, written from the README's *Connecting a real drive* and
docs/drive_interface.md only: plain rclpy and the ``traction_msgs`` messages, nothing of the project's plant.

It is what an integrator's own drive (an inverter's gateway, a drive simulator) does, as small as it can be:

* a rigid one-inertia drive-train (motor and wheelset referred to the motor, ``J`` below) on a heavy train,
  the adhesion force ``mu(slip) * N`` of a simple curve (its maximum at ``S0_M_S`` slip), the electromagnetic
  torque following the applied command with a first-order lag ``TAU_E_S``;
* every control period (a wall-clock timer, 1 kHz by default): ``vehicle/speed`` then ``drive/feedback`` of the
  same ``step``, stamped with the wall clock (the sample time), reliable and volatile with a 1000-sample
  history (1 s at 1 kHz: what the slowest reader, the niced recorder, may lag by);
* ``drive/info`` latched (reliable, transient local, depth 1) at the start and on change;
* ``drive/torque_command`` taken only from the one publisher seen first (the command-authority rule, checked
  with ``get_publishers_info_by_topic``: another publisher, or a replaced one, latches a fault), a stale
  step ignored, a non-finite torque a fault;
* the watchdog: a command older than ``--watchdog-timeout-s`` (10 ms), or a fault, ramps the torque to zero
  at ``--ramp-nm-per-s`` (50 kN*m/s); no torque before the first command.

At exit (``--duration``, Ctrl-C, or ``--until-controller-leaves`` once the commanding node has left and the
torque is zero) it prints one line ``MINIMAL_DRIVE {json}``: steps sent, the command latency measured here
(a step's publish -> the arrival of its command: p50, p99, max, the share within 2 ms) over the commanded
window, how long its own two ``publish`` calls took (p99, max, the steps where they took over 1 ms: time
inside the latency that no control unit can shorten), watchdog trips while commanded, authority faults and the
publishers it saw.

Fault injection for the README's walkthrough, times counted from the first command: ``--silence AT:FOR``
stops publishing (a lost link; the steps go on), ``--change-period AT:PERIOD`` republishes ``drive/info``
with another ``control_period_s``.

Run: ``python examples/minimal_drive.py --namespace /axle1 --duration 30`` (then the control unit:
``traction run SCENARIO --graph control_unit --namespace /axle1``).
"""

from __future__ import annotations

import argparse
import faulthandler
import json
import math
import signal
import sys
import time

import numpy as np
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from traction_msgs.msg import DriveFeedback, DriveTrainInfo, TorqueCommand, VehicleSpeed

GEAR_RATIO = 4.0
WHEEL_RADIUS_M = 0.575
J_KG_M2 = 40.0  # motor + wheelset referred to the motor
NORMAL_FORCE_N = 100e3
TRAIN_MASS_PER_AXLE_KG = 100e3
MU_MAX = 0.3
S0_M_S = 0.4  # slip of the adhesion maximum
TAU_E_S = 0.002
V0_M_S = 5.0
STALE_STEPS = 10
FEED_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
INFO_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
COMMAND_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)  # any reliable reader matches


def _at(text: str, name: str) -> tuple[float, float] | None:
    """``AT:VALUE`` of option ``name`` as two numbers (``None`` if not given)."""
    if not text:
        return None
    try:
        at, value = (float(x) for x in text.split(":"))
    except ValueError:
        raise SystemExit(f"minimal_drive: {name} must be AT:VALUE (two numbers), got {text!r}") from None
    return at, value


class MinimalDrive:
    """The drive (module docstring); :meth:`tick` is one control period."""

    def __init__(self, node: rclpy.node.Node, args: argparse.Namespace) -> None:
        self.node, self.args = node, args
        self.dt_s = float(args.period_s)
        n = int(args.duration / self.dt_s) + 10
        self.t_pub = np.full(n, np.nan)  # wall time each step was published
        self.latency_s = np.full(n, np.nan)  # its command's arrival - its publish
        self.publish_s = np.full(n, np.nan)  # how long its two publish calls took
        self.k = -1
        self.omega_rad_s = V0_M_S / WHEEL_RADIUS_M * GEAR_RATIO
        self.v_m_s, self.torque_nm, self.applied_nm = V0_M_S, 0.0, 0.0
        self.command_nm: float | None = None
        self.command_t = 0.0
        self.first_command_t: float | None = None
        self.trips, self.trips_recovered, self.late_steps, self.stale = 0, 0, 0, 0
        self.tripped = False
        self.fault = ""
        self.authorised: tuple[str, bytes] | None = None
        self.publishers_seen: set[str] = set()
        self.silence, self.change = _at(args.silence, "--silence"), _at(args.change_period, "--change-period")
        self.period_changed = False
        self.done = False
        self.fb = node.create_publisher(DriveFeedback, "drive/feedback", FEED_QOS)
        self.speed = node.create_publisher(VehicleSpeed, "vehicle/speed", FEED_QOS)
        self.info = node.create_publisher(DriveTrainInfo, "drive/info", INFO_QOS)
        self.cmd_topic = node.resolve_topic_name("drive/torque_command")
        node.create_subscription(TorqueCommand, "drive/torque_command", self.on_command, COMMAND_QOS)
        self.publish_info(self.dt_s)
        self._fb, self._sp = DriveFeedback(), VehicleSpeed()  # reused every period
        node.create_timer(self.dt_s, self.tick)
        node.create_timer(0.1, self.check_authority)
        self.t_start = time.monotonic()

    def publish_info(self, period_s: float) -> None:
        self.info.publish(
            DriveTrainInfo(
                drivetrain=self.args.drivetrain,
                gear_ratio=GEAR_RATIO,
                wheel_radius_m=WHEEL_RADIUS_M,
                control_period_s=period_s,
            )
        )

    def _since_first_command(self, now: float) -> float:
        return -1.0 if self.first_command_t is None else now - self.first_command_t

    def on_command(self, m: TorqueCommand) -> None:
        now = time.monotonic()
        step = int(m.step)
        if 0 <= step < self.t_pub.size and math.isnan(self.latency_s[step]):
            self.latency_s[step] = now - self.t_pub[step]  # arrived (NaN: a step this drive never sent)
        if step < self.k - STALE_STEPS:
            self.stale += 1  # too late to apply (a transient-local history replays old steps to a late reader)
            return
        if not math.isfinite(m.torque_reference_nm):
            self.fault = self.fault or f"non-finite torque_reference_nm {m.torque_reference_nm!r} at step {step}"
            return
        if self.first_command_t is None:
            self.first_command_t = now
        self.command_nm, self.command_t = float(m.torque_reference_nm), now
        if self.tripped:
            self.tripped, self.trips_recovered = False, self.trips_recovered + 1

    def check_authority(self) -> None:
        """The command-authority rule: the one publisher seen first; another or a replaced one is a fault."""
        infos = self.node.get_publishers_info_by_topic(self.cmd_topic)
        names = [f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos]
        # discovery can list an endpoint before its node: _NODE_NAME_UNKNOWN_ until the name arrives
        known = all("_UNKNOWN_" not in n for n in names)
        self.publishers_seen.update(n for n in names if "_UNKNOWN_" not in n)
        if len(infos) == 1 and self.authorised is None and known:
            self.authorised = (names[0], bytes(infos[0].endpoint_gid))
        elif self.authorised is not None and not self.fault and self._foreign(infos):
            self.fault = f"{self.cmd_topic}: publishers {sorted(names)}, authorised {self.authorised[0]} only"
            print(f"minimal_drive: FAULT: {self.fault}", file=sys.stderr, flush=True)
        if self.args.until_controller_leaves and self.authorised is not None and not infos and self.applied_nm == 0:
            self.done = True

    def _foreign(self, infos: list) -> bool:
        """Another publisher beside the authorised one, or the authorised one replaced."""
        assert self.authorised is not None
        return len(infos) > 1 or (len(infos) == 1 and bytes(infos[0].endpoint_gid) != self.authorised[1])

    def tick(self) -> None:
        now = time.monotonic()
        dt, a = self.dt_s, self.args
        self.k += 1
        if now - self.t_start > a.duration or self.k >= self.t_pub.size:
            self.done = True
            return
        # the watchdog: no torque before the first command; a late command or a fault ramps it to zero
        late = self.command_nm is None or now - self.command_t > a.watchdog_timeout_s
        if (late and self.command_nm is not None) or self.fault:
            if not self.tripped and not self.fault:
                self.tripped, self.trips = True, self.trips + 1
            self.late_steps += 1
            ramp = a.ramp_nm_per_s * dt
            self.applied_nm = math.copysign(max(0.0, abs(self.applied_nm) - ramp), self.applied_nm)
        elif self.command_nm is not None:
            self.applied_nm = self.command_nm
        # the drive-train: T_e lags the applied command; one inertia against the adhesion force
        self.torque_nm += (self.applied_nm - self.torque_nm) * dt / TAU_E_S
        slip = self.omega_rad_s / GEAR_RATIO * WHEEL_RADIUS_M - self.v_m_s
        x = slip / S0_M_S
        force = MU_MAX * 2.0 * x / (1.0 + x * x) * NORMAL_FORCE_N
        self.omega_rad_s += (self.torque_nm - force * WHEEL_RADIUS_M / GEAR_RATIO) / J_KG_M2 * dt
        self.v_m_s += force / TRAIN_MASS_PER_AXLE_KG * dt
        since = self._since_first_command(now)
        if self.change and not self.period_changed and since >= self.change[0]:
            self.period_changed = True
            self.publish_info(self.change[1])
        if self.silence and self.silence[0] <= since < self.silence[0] + self.silence[1]:
            return  # the link is down: the step goes unpublished
        stamp_ns = time.time_ns()
        fb, sp = self._fb, self._sp
        fb.header.stamp.sec, fb.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        fb.step, fb.motor_speed_rad_s, fb.electromagnetic_torque_nm = self.k, self.omega_rad_s, self.torque_nm
        sp.header, sp.step, sp.speed_m_s = fb.header, self.k, self.v_m_s
        self.t_pub[self.k] = t_pub = time.monotonic()
        self.speed.publish(sp)  # the speed first: the controller answers a feedback once its speed is there
        self.fb.publish(fb)
        self.publish_s[self.k] = time.monotonic() - t_pub

    def report(self, cpu_s: float) -> dict[str, object]:
        """The run's figures (module docstring), over the steps from the first to the last answered one."""
        answered = np.flatnonzero(~np.isnan(self.latency_s))
        sent = np.flatnonzero(~np.isnan(self.t_pub))
        out: dict[str, object] = {"steps_sent": int(sent.size), "steps_answered": int(answered.size)}
        if answered.size:
            window = sent[(sent >= answered[0]) & (sent <= answered[-1])]
            lat_ms = self.latency_s[window] * 1e3  # NaN: a step of the window never answered (inf in p99, max)
            within = float(np.mean(np.nan_to_num(lat_ms, nan=np.inf) <= 2.0) * 100.0)
            got = lat_ms[~np.isnan(lat_ms)]
            out.update(
                window_steps=int(window.size),
                unanswered_in_window=int(np.isnan(lat_ms).sum()),
                p50_ms=float(np.percentile(got, 50)),
                p99_ms=float(np.percentile(np.nan_to_num(lat_ms, nan=np.inf), 99, method="higher")),
                max_ms=float(np.max(np.nan_to_num(lat_ms, nan=np.inf))),
                within_2ms_percent=within,
            )
            pub_ms = self.publish_s[window] * 1e3
            pub_ms = pub_ms[~np.isnan(pub_ms)]
            if pub_ms.size:
                out.update(
                    publish_p99_ms=float(np.percentile(pub_ms, 99, method="higher")),
                    publish_max_ms=float(np.max(pub_ms)),
                    publish_over_1ms_steps=int(np.sum(pub_ms > 1.0)),
                )
        out.update(
            watchdog_trips_recovered=self.trips_recovered,  # trips while commanded: the controller came back
            watchdog_trips=self.trips,  # with the final one, when the control unit stopped
            late_steps=self.late_steps,
            stale_commands=self.stale,
            authority_fault=self.fault or None,
            command_publishers_seen=sorted(self.publishers_seen),
            cpu_s=cpu_s,
            cpu_ms_per_step=cpu_s * 1e3 / max(1, int(sent.size)),
        )
        return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--namespace", default="/axle1")
    p.add_argument("--duration", type=float, default=30.0, help="stop after this long, s")
    p.add_argument("--period-s", type=float, default=1e-3, help="control period, s")
    p.add_argument("--drivetrain", default="branched", help="drive/info's drivetrain (the controller's series)")
    p.add_argument("--watchdog-timeout-s", type=float, default=0.01)
    p.add_argument("--ramp-nm-per-s", type=float, default=50_000.0)
    p.add_argument("--silence", default="", metavar="AT:FOR", help="publish nothing from AT for FOR s")
    p.add_argument("--change-period", default="", metavar="AT:PERIOD", help="republish drive/info at AT")
    p.add_argument("--until-controller-leaves", action="store_true", help="exit once the commander has gone")
    p.add_argument("--latency-file", default="", help="write every step's latency, s (NaN: unanswered), as .npy")
    args = p.parse_args(argv)
    rclpy.init(args=["--ros-args", "-r", f"__ns:={args.namespace}"], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("drive")
    drive = MinimalDrive(node, args)
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    from rclpy.experimental import EventsExecutor

    executor = EventsExecutor()
    executor.add_node(node)
    cpu0 = time.process_time()
    while not (drive.done or stop):
        executor.spin_once(timeout_sec=0.1)
    report = drive.report(time.process_time() - cpu0)
    if args.latency_file:
        np.save(args.latency_file, drive.latency_s[: drive.k + 1])
    print("MINIMAL_DRIVE " + json.dumps(report), flush=True)
    # Fast DDS 2.14 can deadlock deleting its participant while a remote participant's endpoints are being
    # removed (a graph leaving as this drive does: a discovery listener thread waits for a mutex that the
    # deleting thread holds, spinning until that listener returns). So the drive waits until the graph has
    # been still for a second before it goes; a teardown that still hangs is ended after TEARDOWN_S with every
    # thread's stack on stderr and exit code 1 (a C watchdog: the hung call may hold the GIL).
    executor.remove_node(node)  # no tick, no callback after the report
    settle_discovery(node)
    faulthandler.dump_traceback_later(TEARDOWN_S, exit=True)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    faulthandler.cancel_dump_traceback_later()
    return 0


#: bound on the middleware's teardown, s (:func:`main`)
TEARDOWN_S = 10.0


def settle_discovery(node: rclpy.node.Node, quiet_s: float = 1.0, limit_s: float = 10.0) -> None:
    """Wait until the graph (its nodes and the command topic's endpoints) has not changed for ``quiet_s``, at
    most ``limit_s``: no remote endpoint is being removed while this participant is deleted."""

    def graph() -> tuple[object, ...]:
        names = tuple(sorted(node.get_node_names_and_namespaces()))
        return names, node.count_publishers("drive/torque_command"), node.count_subscribers("drive/feedback")

    end, last, still_since = time.monotonic() + limit_s, graph(), time.monotonic()
    while time.monotonic() < end and time.monotonic() - still_since < quiet_s:
        time.sleep(0.1)  # the graph is the middleware's: nothing to spin
        now = graph()
        if now != last:
            last, still_since = now, time.monotonic()


if __name__ == "__main__":
    sys.exit(main())
