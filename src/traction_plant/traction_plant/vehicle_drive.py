"""The run policy of a locomotive's drives without ROS: every axle of one :class:`VehicleSimulator` in lockstep.

A vehicle is one plant node for all its axles (seed Sec. 2.1: one train, Eq. 2.16 with all axles), each axle
speaking the per-axle contract under ``/axle<i>/`` to its own control unit. :class:`VehicleDriveSession`
decides what :class:`~traction_plant.drive.DriveSession` decides for one drive - the start (readers matched,
delays, timeout, one owner of ``/clock``), what a command means, the command authority, the ramp to zero on a
fault or a deactivation, the end - with one lockstep rule more: **step k advances only when every axle's
command of step k has arrived** (one ``/clock`` for the vehicle; an axle whose control unit is late holds the
whole train, as a lockstep run must). A command of an axle that has already answered step k is a duplicate if
it repeats the torque and a conflict (a second commander) if it does not.

Under group axle control (Sec. 2.1.1, Fig. 2.8) the commands are the inverters': each group ``g`` speaks the
contract under ``/group<g>/`` (its feedback the mean of its machines', :class:`InverterGroups`), its one
torque reference shared by the machines' torque-slip slope; the lockstep waits for every group. Individual
control is the case of one axle per group, under ``/axle<i>/``.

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
from traction_plant.inverter_groups import InverterGroups
from traction_plant.lockstep import Decision, Lockstep, ramp_toward_zero
from traction_plant.simulation import PlantConfig
from traction_plant.vehicle import AxleControl, RailConditions, VehicleParameters, VehicleSimulator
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


def group_namespace(group: int) -> str:
    """The namespace of inverter group ``group`` (1-based) under group axle control: ``/group1``, ..."""
    return f"/group{group}"


def command_namespaces(vehicle: VehicleParameters) -> list[str]:
    """Where the vehicle's commands come from: each axle's namespace under individual control, each inverter
    group's under group control (the control units' namespaces)."""
    if vehicle.control is AxleControl.GROUP:
        return [group_namespace(g) for g in range(1, len(vehicle.groups) + 1)]
    return [axle_namespace(axle) for (axle,) in vehicle.groups]  # the file's order of its one-axle groups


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
        self.inverters = InverterGroups(vehicle.groups, vehicle.machine_slope_nms_per_rad(self.cfg.drivetrain))
        #: the control units' namespaces, one per command channel (:func:`command_namespaces`)
        self.namespaces = command_namespaces(vehicle)
        n, c = vehicle.n_axles, len(self.namespaces)
        self.locksteps = [Lockstep() for _ in range(c)]
        self.authorities = [CommandAuthority(f"{ns}/drive/torque_command") for ns in self.namespaces]
        #: the torque reference of each channel (an axle, or an inverter group) in the current period, N*m
        self.applied_channels_nm = np.zeros(c)
        #: the torque each axle applies in the current period (the group's, shared by its machines), N*m
        self.applied_axles_nm = np.zeros(n)
        self._answered = np.zeros(c, dtype=bool)  # the channel's command of the current step has arrived
        self.held_steps = 0  # commands that waited for another channel's

    def _make_simulator(self, cfg: PlantConfig) -> Any:
        """The vehicle's simulator, built before the session (its ``step_index`` is the run's step; a
        ``Simulator`` of one axle is never built)."""
        return self.vehicle_sim

    @property
    def n_axles(self) -> int:
        """The vehicle's driven axles."""
        return self.vehicle.n_axles

    @property
    def n_channels(self) -> int:
        """The command channels: the axles under individual control, the inverter groups under group control."""
        return len(self.namespaces)

    def activate(self, now_s: float, command_topic: str = "") -> None:
        """The node was activated: the start timeout counts from here; every channel's command authority takes
        the next sole publisher of its ``<namespace>/drive/torque_command``."""
        super().activate(now_s, command_topic or f"{self.namespaces[0]}/drive/torque_command")
        self.authorities = [CommandAuthority(f"{ns}/drive/torque_command") for ns in self.namespaces]

    def commanders(self) -> str:
        """Every channel's command source, named for the logs (``/axle1: /axle1/controller, ...``)."""
        return ", ".join(
            f"{ns}: {describe([a.authorised] if a.authorised else [])}"
            for ns, a in zip(self.namespaces, self.authorities, strict=True)
        )

    # --- commands --------------------------------------------------------------------------------
    def command(self, command_step: int, torque_nm: float, now_s: float) -> tuple[Decision, str]:
        """A vehicle has no single command: :meth:`channel_command` takes each axle's or group's."""
        raise TypeError("VehicleDriveSession.command: use channel_command(channel, step, torque_nm, now_s)")

    def channel_command(self, channel: int, command_step: int, torque_nm: float, now_s: float) -> tuple[Decision, str]:
        """Channel ``channel``'s (1-based: an axle, or an inverter group) ``drive/torque_command``. ``APPLY``:
        every channel has answered the current step and the vehicle advanced one period (the caller publishes);
        ``IGNORED`` with an empty reason: this command is taken and waits for the others'; a fault decision is
        to be passed to :meth:`fail`."""
        if self.done or self.fault:
            return Decision.IGNORED, "no command is applied (run over, or a fault)"
        if not self.started:
            return Decision.IGNORED, "lockstep not started"
        i, step, where = channel - 1, self.step, self.namespaces[channel - 1]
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
        self.applied_channels_nm[i] = lock.applied_nm
        if not self._answered.all():
            self.held_steps += 1
            return Decision.IGNORED, ""
        self._answered[:] = False
        self._advance()
        return Decision.APPLY, ""

    def _advance(self) -> None:
        """One period with the channels' references, each group's shared by its machines' slope."""
        sim = self.vehicle_sim
        motors = sim.z[:, self.cfg.drivetrain.motor - 1]
        self.inverters.split(self.applied_channels_nm, motors, self.applied_axles_nm)
        self.applied_nm = float(self.applied_axles_nm.mean())
        sim.advance(self.applied_axles_nm)

    def on_channel_command(self, channel: int, command_step: int, torque_nm: float, now_s: float, io: DriveIO) -> None:
        """Act on :meth:`channel_command` as :meth:`DriveSession.on_command` does for one drive."""
        decision, reason = self.channel_command(channel, command_step, torque_nm, now_s)
        self.act_on(decision, reason, now_s, io)

    def ramp(self, publish: Callable[[], object]) -> int:
        """Advance with every channel's torque reference ramped to zero at ``watchdog.ramp_nm_per_s``, calling
        ``publish`` after each step; returns the number of steps (a fault, a deactivation during the run)."""
        rate, dt, steps = self.settings.watchdog_ramp_nm_per_s, self.cfg.dt_s, 0
        applied = self.applied_channels_nm
        while np.any(applied != 0.0):
            for i in range(self.n_channels):
                applied[i] = ramp_toward_zero(float(applied[i]), rate, dt)
            self._advance()
            publish()
            steps += 1
        self._answered[:] = False
        return steps

    def tick(self, now_s: float) -> bool:
        raise TypeError("VehicleDriveSession: a vehicle runs in lockstep only")

    # --- authority --------------------------------------------------------------------------------
    def check_authorities(self, commanders: Sequence[Sequence[Endpoint]], now_s: float) -> str | None:
        """:meth:`DriveSession.check_authority` for every channel's command topic (``commanders[i]``: the
        publishers of channel ``i + 1``'s); the fault message names the channel's namespace."""
        problems = []
        for i, pubs in enumerate(commanders):
            if (problem := self.authorities[i].check(pubs)) is not None:
                problems.append((self.namespaces[i], problem, pubs))
        if not problems and self.conflict is None:
            return None
        if self.authority_fault_since_s is None:
            self.authority_fault_since_s, self.fault = now_s, True
        waited = now_s - self.authority_fault_since_s >= NAME_WAIT_S
        if not problems:
            return f"command authority: {self.conflict}" if waited else None
        if not all(names_known(p) for _, _, p in problems) and not waited:
            return None
        text = "; ".join(f"{ns}: {problem}" for ns, problem, _ in problems)
        return f"command authority: {text}" + (f"; {self.conflict}" if self.conflict else "")

    # --- what the node reports -----------------------------------------------------------------------
    def findings(self) -> list[Finding]:
        """The drive's health (:meth:`DriveSession.findings`) with the vehicle's axles and the held commands."""
        out = super().findings()
        f = out[0]
        values = dict(f.values)
        values.update(
            axles=self.n_axles,
            control=self.vehicle.control.value,
            applied_torques_nm=" ".join(f"{t:.1f}" for t in self.applied_axles_nm),
            stale_commands=sum(lock.duplicates for lock in self.locksteps),
        )
        return [Finding(f.name, f.level, f.message, values, f.hardware_id)]

    def summary(self) -> dict[str, object]:
        """:meth:`DriveSession.summary` and the vehicle: its name and axles."""
        return {
            **super().summary(),
            "vehicle": self.vehicle.name,
            "axles": self.n_axles,
            "control": self.vehicle.control.value,
            "command_namespaces": list(self.namespaces),
        }

    def traction(self) -> tuple[float, float, float]:
        """The vehicle's tractive effort demanded (``sum T*_i i_g / r_w``), applied (``sum F_i``) and available
        (``sum mu_max,i N_i``) at the current step, N."""
        sim = self.vehicle_sim
        gear = sim.model.dt.gear_ratio()
        demanded = float(self.applied_axles_nm.sum()) * gear / sim.model.rw
        applied = float(sim.current_tractive_forces_n.sum())
        return demanded, applied, float(sim.available_forces_n().sum())
