"""A drive written from the README's "Connecting a real drive", with rclpy's default QoS wherever the section
allows it, connects to the estimator, controller and monitor (the compatible-reader rule).

``create_publisher(DriveFeedback, "drive/feedback", 10)`` offers reliable, volatile, depth 10. The estimator's
reader asked for transient local (it wants the samples a late discovery would miss from the simulated drive);
before :class:`traction_runtime.follow.Follower` it was never matched and the estimator received nothing,
silently apart from a DDS warning. Every node's reader follows what the publishers offer; the estimator's
feedback reader waits for the offer and matches it at once (``wait_for_offer``: no warning, no re-subscription).
"""

from __future__ import annotations

import time
from typing import Any

import pytest

pytestmark = pytest.mark.ros


class MinimalDrive:
    """Only what the section asks: drive/feedback and vehicle/speed (rclpy defaults), drive/info latched,
    drive/torque_command taken with rclpy defaults."""

    def __init__(self, node: Any) -> None:
        from traction_msgs.msg import DriveFeedback, DriveTrainInfo, TorqueCommand, VehicleSpeed

        from traction_contract import LATCHED_QOS

        self.commands: dict[int, float] = {}
        self.feedback = node.create_publisher(DriveFeedback, "/axle1/drive/feedback", 10)
        self.speed = node.create_publisher(VehicleSpeed, "/axle1/vehicle/speed", 10)
        self.info = node.create_publisher(DriveTrainInfo, "/axle1/drive/info", LATCHED_QOS)  # the section: latched
        self.command = node.create_subscription(
            TorqueCommand, "/axle1/drive/torque_command", lambda m: self.commands.__setitem__(m.step, m), 10
        )
        self.node = node
        self.info.publish(DriveTrainInfo(drivetrain="branched", gear_ratio=4.0, wheel_radius_m=0.575))
        self.cls = (DriveFeedback, VehicleSpeed)

    def connect(self, procs: list[Any], readers: int = 1, settle_s: float = 1.0) -> None:
        """Wait until ``readers`` readers of feedback, speed and drive/info and a command writer are matched, then
        ``settle_s`` more: matched is not delivered, and a step's feedback or speed (volatile) or its command sent
        before then is lost (step 0 once went unanswered for 10 s, the speed reader unmatched)."""
        from traction_bringup.processes import spin_until

        writers: tuple[tuple[str, Any], ...] = (("feedback", self.feedback), ("speed", self.speed), ("info", self.info))
        for what, writer in writers:

            def matched(w: Any = writer) -> bool:
                return int(w.get_subscription_count()) >= readers

            spin_until(self.node, matched, 60, f"{what} readers", procs)
        spin_until(self.node, lambda: self.command.get_publisher_count() >= 1, 60, "the command writer", procs)
        settle = time.monotonic() + settle_s
        spin_until(self.node, lambda: time.monotonic() > settle, settle_s + 10, "the matches to settle", procs)

    def step(self, k: int) -> None:
        fb_cls, speed_cls = self.cls
        fb = fb_cls(step=k, motor_speed_rad_s=80.0, electromagnetic_torque_nm=2000.0)
        fb.header.stamp.sec, fb.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
        sp = speed_cls(step=k, speed_m_s=11.0, header=fb.header)
        self.speed.publish(sp)
        self.feedback.publish(fb)


def test_a_minimal_default_qos_drive_connects_to_the_estimator_controller_and_monitor(
    ros_node: Any, ros_env: dict[str, str]
) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from traction_msgs.msg import VirtualSensors

    from traction_bringup.processes import NodeProcess, spin_until
    from traction_contract import STATUS_QOS

    estimates: dict[int, int] = {}
    diags: dict[str, Any] = {}
    ros_node.create_subscription(
        VirtualSensors, "/axle1/estimator/virtual_sensors", lambda m: estimates.__setitem__(m.step, m.status), 10
    )
    said: list[str] = []

    def on_diagnostics(m: Any) -> None:
        diags.update({s.name: s for s in m.status})
        said.extend(s.message for s in m.status if s.name == "/axle1/controller: controller")

    ros_node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, STATUS_QOS)
    drive = MinimalDrive(ros_node)
    ns = ["--ros-args", "-r", "__ns:=/axle1"]
    est = NodeProcess("traction_estimator.node", ns, env=ros_env, name="estimator")
    ctrl = NodeProcess("traction_controller.node", ns, env=ros_env, name="controller")
    mon = NodeProcess(
        "traction_monitor.node", [*ns, "-p", "source:=virtual", "-p", "publish_period_s:=0.2"], env=ros_env
    )
    procs = [est, ctrl, mon]
    with est, ctrl, mon:
        # feedback: estimator + controller; speed: controller + monitor. Matched is not delivered: on a loaded
        # machine the latched drive/info can reach the controller after the first feedback (then it rightly
        # reports answering without it); a drive starts once it is settled
        drive.connect(procs, readers=2)
        for k in range(200):
            drive.step(k)

            def answered(k: int = k) -> bool:
                return k in drive.commands and k in estimates

            spin_until(ros_node, answered, 10, f"step {k} answered", procs)
        assert sorted(estimates) == sorted(drive.commands) == list(range(200))

        def monitored() -> bool:
            st = diags.get("/axle1/monitor: monitor")
            return st is not None and {kv.key: kv.value for kv in st.values}.get("samples") == "200"

        spin_until(ros_node, monitored, 20, "the monitor's 200 virtual samples", procs)
        # it reads what its source needs: a real drive never publishes plant/state (it was subscribed)
        readers = {
            (i.node_namespace, i.node_name) for i in ros_node.get_subscriptions_info_by_topic("/axle1/plant/state")
        }
        assert ("/axle1", "monitor") not in readers, readers
        inputs = ros_node.get_subscriptions_info_by_topic("/axle1/estimator/virtual_sensors")
        assert ("/axle1", "monitor") in {(i.node_namespace, i.node_name) for i in inputs}  # its readers are known

        # the drive has gone silent: the controller's feedback timeout (0.5 s) latches FAULT, said on /diagnostics
        def faulted() -> bool:
            st = diags.get("/axle1/controller: controller")
            return st is not None and st.message.startswith("feedback timeout: no drive/feedback for")

        spin_until(ros_node, faulted, 20, "the controller's lost-feedback FAULT", procs)
        assert diags["/axle1/controller: controller"].level == b"\x02"  # ERROR
        # drive/info and vehicle/speed came: never the WARN of a silent default
        assert not [m for m in said if "no drive/info" in m or "no vehicle/speed" in m], said
        # the estimator's feedback reader waited for the drive's offer and matched it at once: no incompatible
        # reader ever existed (before, it re-subscribed and lost its first second to the DDS warning)
        out = est.output()
        assert "re-subscribed" not in out and "incompatible" not in out.lower(), out[-2000:]


@pytest.mark.ros
def test_a_followers_readers_carry_no_qos_event_handlers_through_a_resubscription(ros_node: Any) -> None:
    """``Follower`` re-creates its reader from a timer callback when a volatile publisher appears; the old
    reader's incompatible-QoS event fires at that moment. With the default event handlers both could be
    ready in one executor turn and the executor took the destroyed reader's event (an estimator died of
    ``InvalidHandle``). Its readers, before and after the re-subscription, have none to take."""
    from traction_msgs.msg import DriveFeedback

    from traction_bringup.processes import spin_until
    from traction_contract import DRIVE_FEEDBACK
    from traction_runtime.follow import Follower

    got: list[Any] = []
    follower = Follower(ros_node, DRIVE_FEEDBACK, got.append, 10, history=True)
    first = follower.sub
    assert first.event_handlers == [] and follower.profile.transient_local
    pub = ros_node.create_publisher(DriveFeedback, "drive/feedback", 10)  # rclpy's defaults: volatile
    notes: list[str] = []

    def resubscribed() -> bool:
        if (note := follower.poll()) is not None:
            notes.append(note)
        return follower.sub is not first

    spin_until(ros_node, resubscribed, 30, "the follower's re-subscription")
    assert "a volatile publisher; re-subscribed" in notes[0] and not follower.profile.transient_local
    assert follower.sub.event_handlers == [] and first not in ros_node.subscriptions
    spin_until(ros_node, lambda: follower.publisher_count >= 1, 30, "the new reader matched")
    pub.publish(DriveFeedback(step=7))
    spin_until(ros_node, lambda: bool(got), 30, "a message through the new reader")
    assert got[0].step == 7


@pytest.mark.ros
def test_a_follower_that_waits_for_the_offer_subscribes_once_as_offered(ros_node: Any) -> None:
    """``wait_for_offer``: no reader while no publisher is known, then one reader matching the offer (volatile
    here) created once, with nothing to say: a default-QoS drive meets no incompatible reader."""
    from rclpy.qos import DurabilityPolicy
    from traction_msgs.msg import DriveFeedback

    from traction_bringup.processes import spin_until
    from traction_contract import DRIVE_FEEDBACK
    from traction_runtime.follow import Follower

    got: list[Any] = []
    follower = Follower(ros_node, DRIVE_FEEDBACK, got.append, 10, history=True, wait_for_offer=True)
    assert follower.sub is None and follower.poll() is None and follower.publisher_count == 0
    pub = ros_node.create_publisher(DriveFeedback, "drive/feedback", 10)  # rclpy's defaults: volatile
    notes: list[str | None] = []

    def subscribed() -> bool:
        notes.append(follower.poll())
        return follower.sub is not None

    spin_until(ros_node, subscribed, 30, "the follower's reader")
    assert notes == [None] * len(notes) and not follower.profile.transient_local
    assert follower.sub is not None and follower.sub.qos_profile.durability == DurabilityPolicy.VOLATILE
    spin_until(ros_node, lambda: follower.publisher_count >= 1, 30, "the reader matched")
    first = follower.sub
    pub.publish(DriveFeedback(step=3))
    spin_until(ros_node, lambda: bool(got), 30, "a message")
    assert got[0].step == 3 and follower.poll() is None and follower.sub is first  # never re-subscribed


def test_a_drive_info_with_another_period_mid_run_is_a_controller_fault_naming_both(
    ros_node: Any, ros_env: dict[str, str]
) -> None:
    """A republished drive/info with control_period_s 0.002 against the controller's dt_s 0.001 was accepted
    silently. Now the controller latches FAULT naming both values: /diagnostics ERROR, controller/status FAULT."""
    from diagnostic_msgs.msg import DiagnosticArray
    from traction_msgs.msg import ControllerStatus, DriveTrainInfo

    from traction_bringup.processes import NodeProcess, spin_until
    from traction_contract import LATCHED_QOS, STATUS_QOS

    diags: dict[str, Any] = {}
    ros_node.create_subscription(
        DiagnosticArray, "/diagnostics", lambda m: diags.update({s.name: s for s in m.status}), STATUS_QOS
    )
    states: list[int] = []
    ros_node.create_subscription(
        ControllerStatus, "/axle1/controller/status", lambda m: states.append(m.state), LATCHED_QOS
    )
    drive = MinimalDrive(ros_node)
    ns = ["--ros-args", "-r", "__ns:=/axle1", "-p", "feedback_timeout_s:=0.0"]
    with NodeProcess("traction_controller.node", ns, env=ros_env, name="controller") as ctrl:
        drive.connect([ctrl])
        for k in range(50):
            drive.step(k)

            def answered(k: int = k) -> bool:
                return k in drive.commands

            spin_until(ros_node, answered, 10, f"step {k} answered", [ctrl])
        drive.info.publish(
            DriveTrainInfo(drivetrain="branched", gear_ratio=4.0, wheel_radius_m=0.575, control_period_s=0.002)
        )
        want = "drive/info: control_period_s 0.002 s, but the controller's dt_s is 0.001 s"

        def faulted() -> bool:
            st = diags.get("/axle1/controller: controller")
            return st is not None and st.level == b"\x02" and want in st.message

        spin_until(ros_node, faulted, 20, "the controller's FAULT naming both periods", [ctrl])
        fault = ControllerStatus.STATE_FAULT
        spin_until(ros_node, lambda: bool(states) and states[-1] == fault, 10, "controller/status FAULT", [ctrl])
        ctrl.stop()
        assert f"FAULT: {want}" in ctrl.output()


def test_a_stale_feedback_goes_unanswered_over_dds_and_the_next_fresh_one_is_answered(
    ros_node: Any, ros_env: dict[str, str]
) -> None:
    """A drive that stamps its wall clock; the controller with ``max_feedback_age_s`` 1 s (generous: a loaded
    machine must not make a fresh step stale): fresh steps are answered, one stamped 10 s ago is not (its answer
    would command a state the drive has left), the next fresh one is, and the log and the exit summary count it."""
    import time

    from traction_bringup.processes import NodeProcess, spin_until

    drive = MinimalDrive(ros_node)

    def step(k: int, age_s: float = 0.0) -> None:
        fb_cls, speed_cls = drive.cls
        fb = fb_cls(step=k, motor_speed_rad_s=80.0, electromagnetic_torque_nm=2000.0)
        fb.header.stamp.sec, fb.header.stamp.nanosec = divmod(time.time_ns() - int(age_s * 1e9), 1_000_000_000)
        drive.speed.publish(speed_cls(step=k, speed_m_s=11.0, header=fb.header))
        drive.feedback.publish(fb)

    ns = ["--ros-args", "-r", "__ns:=/axle1", "-p", "feedback_timeout_s:=0.0", "-p", "max_feedback_age_s:=1.0"]
    with NodeProcess("traction_controller.node", ns, env=ros_env, name="controller") as ctrl:
        drive.connect([ctrl])
        for k, age_s in enumerate([0.0] * 10 + [10.0, 0.0]):
            step(k, age_s)
            if age_s:
                continue

            def answered(k: int = k) -> bool:
                return k in drive.commands

            spin_until(ros_node, answered, 10, f"step {k} answered", [ctrl])
        ctrl.stop()
        out = ctrl.output()
    assert sorted(drive.commands) == [*range(10), 11]  # step 10, 10 s old, unanswered
    assert "answering again after 1 drive/feedback sample(s) older than max_feedback_age_s 1 s" in out, out[-3000:]
    assert '"stale_feedback_skipped": 1' in out
