"""Estimator node: the rclpy adapter of :class:`traction_estimator.session.EstimatorSession`.

Subscribes ``drive/feedback``; publishes ``estimator/virtual_sensors`` for every accepted or rejected sample (the
status field says which), ``estimator/reduced_model`` (latched) at activation from the design stage and after
every successful identification, and ``/diagnostics``. Natural identification (Sec. 4.5, Fig. 4.16) runs on
request through the ``estimator/identify`` service (``std_srvs/srv/Trigger``) and, if
``identification.interval_s`` > 0, automatically while the virtual ``T67`` vibrates; a failed identification
keeps the old model and answers why. Parameters: ``PARAMETERS`` in the session module.
Run: ``python -m traction_estimator.node --ros-args --params-file estimator.yaml``.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import Any, ClassVar

from std_srvs.srv import Trigger
from traction_msgs.msg import DriveFeedback, VirtualSensors

import traction_contract as tc
from traction_contract import convert
from traction_estimator.core import EstimateStatus
from traction_estimator.session import PARAMETERS, RANGES, EstimatorSession
from traction_runtime.follow import Decode
from traction_runtime.lifecycle import ManagedNode
from traction_runtime.spin import spin_managed


class EstimatorNode(ManagedNode[EstimatorSession]):
    """Virtual sensors of one axle (a managed node: *configure* builds the session from the design stage,
    *activate* publishes the start-up model and starts estimating)."""

    UNCONFIGURED_SUMMARY: ClassVar[Mapping[str, object]] = {"samples_published": 0}

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("estimator", **kwargs)
        self.declare_table(PARAMETERS, RANGES)

    def configure_node(self) -> None:
        self.session = EstimatorSession(self.values_of(PARAMETERS))
        for notice in self.configured_session.notices:
            self.get_logger().warning(notice)
        self.pub_vs, self.pub_model = self.publisher(tc.VIRTUAL_SENSORS), self.publisher(tc.REDUCED_MODEL)
        self.create_diagnostics()
        # a real drive may offer volatile (rclpy's default): the reader waits for the offer and matches it
        self.follow(tc.DRIVE_FEEDBACK, self._on_feedback, tc.INPUT_QOS.depth, decode=Decode.CDR, wait_for_offer=True)
        self.create_service(Trigger, "estimator/identify", self._on_identify)
        self.timer(self.configured_session.diagnostics_period_s, self._diagnose, active_only=False)
        self._msg = VirtualSensors()  # reused: no allocation per sample

    def activate_node(self) -> None:
        self._publish_model()

    def deactivate_node(self) -> None:
        self._diagnose()  # the final count, "inactive"

    def _on_feedback(self, m: DriveFeedback) -> None:
        s = self.configured_session
        status, due = s.on_feedback(int(m.step), float(m.motor_speed_rad_s), float(m.electromagnetic_torque_nm))
        convert.fill_virtual_sensors(self._msg, m.header, m.step, status, s.core.record.revision, s.core.reading)
        self.pub_vs.publish(self._msg)
        if status is EstimateStatus.INPUT_REJECTED:
            self.get_logger().warning(
                f"feedback step {m.step} rejected (speed {m.motor_speed_rad_s!r}, torque "
                f"{m.electromagnetic_torque_nm!r}); {s.core.counters.as_dict()}",
                throttle_duration_sec=1.0,
            )
        if due:
            self._identify("automatic")

    def _identify(self, cause: str) -> tuple[bool, str]:
        outcome = self.configured_session.identify(cause)
        if outcome.ok:
            self._publish_model()
            self.get_logger().info(outcome.message)
        else:
            self.get_logger().warning(outcome.message)
        return outcome.ok, outcome.message

    def _on_identify(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if not self.active:
            response.success, response.message = False, f"estimator is {self.lifecycle_label}, not active"
        else:
            response.success, response.message = self._identify("requested")
        return response

    def _publish_model(self) -> None:
        # stamped like its input (the last feedback: simulation time in lockstep runs), as the controller and
        # monitor stamp theirs; zero for the start-up model, before any feedback
        self.pub_model.publish(
            convert.reduced_model(
                self.configured_session.core.record, self.configured_session.core.stage.phi33, self._msg.header.stamp
            )
        )

    def _diagnose(self) -> None:
        self.publish_health(self._msg.header.stamp)  # the last feedback's, like the reduced model


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m traction_estimator.node`` / ``estimator_node``."""
    return spin_managed(EstimatorNode, "estimator", args)


if __name__ == "__main__":
    sys.exit(main())
