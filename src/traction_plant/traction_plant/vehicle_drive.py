"""The run policy of a locomotive's drives without ROS: every axle of one :class:`VehicleSimulator` in lockstep.

A vehicle is one plant node for all its axles (seed Sec. 2.1: one train, Eq. 2.16 with all axles), each axle
speaking the per-axle contract under ``/axle<i>/`` to its own control unit. :class:`VehicleDriveSession`
decides what :class:`~traction_plant.drive.DriveSession` decides for one drive - the start (readers matched,
delays, timeout, one owner of ``/clock``), what a command means, the command authority, the ramp to zero on a
fault or a deactivation, the end - with one lockstep rule more: **step k advances only when every axle's
command of step k has arrived** (one ``/clock`` for the vehicle; an axle whose control unit is late holds the
whole train, as a lockstep run must). A command of an axle that has already answered step k is a duplicate if
it repeats the torque and a conflict (a second commander) if it does not.

Real time (each inverter on its own wall-clock watchdog) is not offered for a vehicle: the node refuses it at
configure with that reason.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from traction_contract.errors import ParameterError
from traction_plant.config import PlantMode, PlantNodeSettings
from traction_plant.drive import DriveIO, DriveSession
from traction_plant.lockstep import Decision, Lockstep, ramp_toward_zero
from traction_plant.simulation import PlantConfig
from traction_plant.vehicle import RailConditions, VehicleParameters, VehicleSimulator
from traction_runtime.authority import (
    NAME_WAIT_S,
    CommandAuthority,
    Endpoint,
    conflicting_command,
    describe,
    names_known,
)
from traction_runtime.findings import Finding


def axle_namespace(axle: int) -> str:
    """The namespace of axle ``axle`` (1-based): ``/axle1``, the leading axle, ... (the README's contract)."""
    return f"/axle{axle}"


class VehicleDriveSession(DriveSession):
    """One lockstep run of a vehicle's simulated drives (module docstring).

    Parameters
    ----------
    vehicle
        The locomotive (:func:`traction_plant.vehicle.load_vehicle`).
    cfg, settings
        The per-axle plant physics (the leading axle's adhesion profile) and the node settings; ``settings.mode``
        must be lockstep.
    rail, load_shift
        The rail along the train and whether the axle loads shift (:class:`VehicleSimulator`).
    now_s
        Monotonic time the node came up.

    Raises
    ------
    ParameterError
        A real-time ``mode``.
    """

    def __init__(
        self,
        vehicle: VehicleParameters,
        cfg: PlantConfig,
        settings: PlantNodeSettings,
        rail: RailConditions,
        load_shift: bool,
        now_s: float,
    ) -> None:
        if settings.mode is not PlantMode.LOCKSTEP:
            raise ParameterError(
                f"mode = {settings.mode.value!r}: a vehicle's drives run in lockstep only (each inverter on its "
                "own real-time watchdog is not built)"
            )
        self.vehicle_sim = VehicleSimulator(vehicle, cfg, rail, load_shift)
        super().__init__(self.vehicle_sim.cfg, settings, now_s)
        self.vehicle = vehicle
        n = vehicle.n_axles
        self.locksteps = [Lockstep() for _ in range(n)]
        self.authorities = [CommandAuthority(f"{axle_namespace(i + 1)}/drive/torque_command") for i in range(n)]
        #: the torque each axle applies in the current period, N*m
        self.applied_axles_nm = np.zeros(n)
        self._answered = np.zeros(n, dtype=bool)  # the axle's command of the current step has arrived
        self.held_steps = 0  # commands that waited for another axle's

    def _make_simulator(self, cfg: PlantConfig) -> Any:
        """The vehicle's simulator, built before the session (its ``step_index`` is the run's step; a
        ``Simulator`` of one axle is never built)."""
        return self.vehicle_sim

    @property
    def n_axles(self) -> int:
        """The vehicle's driven axles."""
        return self.vehicle.n_axles

    def activate(self, now_s: float, command_topic: str = "") -> None:
        """The node was activated: the start timeout counts from here; every axle's command authority takes
        the next sole publisher of its ``/axle<i>/drive/torque_command``."""
        super().activate(now_s, command_topic or f"{axle_namespace(1)}/drive/torque_command")
        self.authorities = [
            CommandAuthority(f"{axle_namespace(i + 1)}/drive/torque_command") for i in range(self.n_axles)
        ]

    def commanders(self) -> str:
        """Every axle's command source, named for the logs (``axle 1: /axle1/controller, ...``)."""
        return ", ".join(
            f"axle {i}: {describe([a.authorised] if a.authorised else [])}"
            for i, a in enumerate(self.authorities, start=1)
        )

    # --- commands --------------------------------------------------------------------------------
    def command(self, command_step: int, torque_nm: float, now_s: float) -> tuple[Decision, str]:
        """A vehicle has no single command: :meth:`axle_command` takes each axle's."""
        raise TypeError("VehicleDriveSession.command: use axle_command(axle, step, torque_nm, now_s)")

    def axle_command(self, axle: int, command_step: int, torque_nm: float, now_s: float) -> tuple[Decision, str]:
        """Axle ``axle``'s (1-based) ``drive/torque_command``. ``APPLY``: every axle has answered the current step
        and the vehicle advanced one period (the caller publishes); ``IGNORED`` with an empty reason: this axle's
        command is taken and waits for the others'; a fault decision is to be passed to :meth:`fail`."""
        if self.done or self.fault:
            return Decision.IGNORED, "no command is applied (run over, or a fault)"
        if not self.started:
            return Decision.IGNORED, "lockstep not started"
        i, step, where = axle - 1, self.step, f"axle {axle}"
        lock = self.locksteps[i]
        if self._answered[i] and command_step == step:
            conflict = conflicting_command(command_step, lock.applied_nm, torque_nm)
            if conflict is not None:
                return Decision.CONFLICT, f"{where}: {conflict}"
            lock.duplicates += 1
            return Decision.DUPLICATE, f"{where}: duplicate drive/torque_command for step {command_step} (at {step})"
        decision, reason = lock.decide(step, command_step, torque_nm)
        if decision is not Decision.APPLY:
            return decision, f"{where}: {reason}"
        self._answered[i] = True
        self.applied_axles_nm[i] = lock.applied_nm
        if not self._answered.all():
            self.held_steps += 1
            return Decision.IGNORED, ""
        self._answered[:] = False
        self.applied_nm = float(self.applied_axles_nm.mean())
        self.vehicle_sim.advance(self.applied_axles_nm)
        return Decision.APPLY, ""

    def on_axle_command(self, axle: int, command_step: int, torque_nm: float, now_s: float, io: DriveIO) -> None:
        """Act on :meth:`axle_command` as :meth:`DriveSession.on_command` does for one drive."""
        decision, reason = self.axle_command(axle, command_step, torque_nm, now_s)
        self.act_on(decision, reason, now_s, io)

    def ramp(self, publish: Callable[[], object]) -> int:
        """Advance with every axle's applied torque ramped to zero at ``watchdog.ramp_nm_per_s``, calling
        ``publish`` after each step; returns the number of steps (a fault, a deactivation during the run)."""
        rate, dt, steps = self.settings.watchdog_ramp_nm_per_s, self.cfg.dt_s, 0
        applied = self.applied_axles_nm
        while np.any(applied != 0.0):
            for i in range(self.n_axles):
                applied[i] = ramp_toward_zero(float(applied[i]), rate, dt)
            self.applied_nm = float(applied.mean())
            self.vehicle_sim.advance(applied)
            publish()
            steps += 1
        self._answered[:] = False
        return steps

    def tick(self, now_s: float) -> bool:
        raise TypeError("VehicleDriveSession: a vehicle runs in lockstep only")

    # --- authority --------------------------------------------------------------------------------
    def check_authorities(self, commanders: Sequence[Sequence[Endpoint]], now_s: float) -> str | None:
        """:meth:`DriveSession.check_authority` for every axle's command topic (``commanders[i]``: the publishers
        of axle ``i + 1``'s); the fault message names the axle."""
        problems = []
        for i, pubs in enumerate(commanders):
            if (problem := self.authorities[i].check(pubs)) is not None:
                problems.append((i + 1, problem, pubs))
        if not problems and self.conflict is None:
            return None
        if self.authority_fault_since_s is None:
            self.authority_fault_since_s, self.fault = now_s, True
        waited = now_s - self.authority_fault_since_s >= NAME_WAIT_S
        if not problems:
            return f"command authority: {self.conflict}" if waited else None
        if not all(names_known(p) for _, _, p in problems) and not waited:
            return None
        text = "; ".join(f"axle {axle}: {problem}" for axle, problem, _ in problems)
        return f"command authority: {text}" + (f"; {self.conflict}" if self.conflict else "")

    # --- what the node reports -----------------------------------------------------------------------
    def findings(self) -> list[Finding]:
        """The drive's health (:meth:`DriveSession.findings`) with the vehicle's axles and the held commands."""
        out = super().findings()
        f = out[0]
        values = dict(f.values)
        values.update(
            axles=self.n_axles,
            applied_torques_nm=" ".join(f"{t:.1f}" for t in self.applied_axles_nm),
            stale_commands=sum(lock.duplicates for lock in self.locksteps),
        )
        return [Finding(f.name, f.level, f.message, values, f.hardware_id)]

    def summary(self) -> dict[str, object]:
        """:meth:`DriveSession.summary` and the vehicle: its name and axles."""
        return {**super().summary(), "vehicle": self.vehicle.name, "axles": self.n_axles}

    def traction(self) -> tuple[float, float, float]:
        """The vehicle's tractive effort demanded (``sum T*_i i_g / r_w``), applied (``sum F_i``) and available
        (``sum mu_max,i N_i``) at the current step, N."""
        sim = self.vehicle_sim
        gear = sim.model.dt.gear_ratio()
        demanded = float(self.applied_axles_nm.sum()) * gear / sim.model.rw
        applied = float(sim.current_tractive_forces_n.sum())
        return demanded, applied, float(sim.available_forces_n().sum())
