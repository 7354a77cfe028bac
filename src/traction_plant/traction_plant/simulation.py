"""Fixed-step plant simulation: drive-train + actuator + adhesion + train + sensor.

Integrator (one control period ``dt`` = ``substeps`` x ``h``)
--------------------------------------------------------------
The plant is split into a linear part, discretised **exactly**, and a few
nonlinear inputs:

.. math:: \\dot z = A z + b_r T^*(t - t_d) + B_n u_n(z)

with the augmented state ``z = [omega (n), theta (m), phi_1, T_e, dT_e/dt, v_t]``
(drive-train Eq. 2.3-2.10, motor angle for the encoder, actuator Eq. 2.2 as a
second-order lag, train speed Eq. 2.16) and the nonlinear inputs
``u_n = [-z_d, -z_i, backlash corrections..., dv_t/dt]``: the adhesion torques
(Eq. 2.14, 2.15, 2.17), the dead-band correction ``c (db(theta) - theta)`` of
each backlash shaft (Eq. 2.8-2.9) and the train acceleration (Eq. 2.16).

Per substep the reference torque is constant (zero-order hold, the dead time
is a whole number of substeps) and the nonlinear inputs are interpolated
linearly (first-order hold). With ``Phi = e^{A h}``, ``Gamma_0 = int_0^h e^{A s}
ds B`` and ``Gamma_1 = int_0^h e^{A (h - s)} B s/h ds`` (one ``expm`` of a block
matrix) the step is a predictor-corrector (Heun) on the nonlinear part only::

    base = Phi z + gamma_r T*
    z_p  = base + Gamma_0 u_n(z)                  # predictor, u_n held
    z'   = z_p + Gamma_1 (u_n(z_p) - u_n(z))      # corrector, u_n ramped

The linear dynamics (up to the 1.1 kHz gear modes) are exact for any ``h``;
the error comes from the nonlinear inputs only and is second order in ``h``.

One model, two steppers: :class:`PlantModel` holds the augmented linear model, its
discretisation and the Heun operators; :class:`AdhesionState` the profile's
active curves and the fluctuation. :class:`BatchSimulator` advances ``N``
independent scenarios of the same drive-train as ``(N, n_z)`` arrays
(campaigns); :class:`Simulator` is the single-scenario form with a scalar fast
path and the sensors (:class:`Encoder`, the torque estimate), checked against
the batch one. :class:`ReferenceSimulator` integrates the same equations with
``solve_ivp`` (the independent second integrator).

The adhesion law is :meth:`traction_plant.adhesion.AdhesionCurve.mu`; the
steppers evaluate it in two forms, scalar (:func:`mu_scalar`) and in place on
arrays (``BatchSimulator._forces``), both tested against it.

Modules: ``_plant`` (configuration, outputs, model, adhesion state),
``_batch``, ``_single``, ``_reference``; this module is their public face.
"""

from __future__ import annotations

from traction_plant.batch_stepper import BatchSimulator
from traction_plant.plant_model import (
    AdhesionState,
    FloatArray,
    PlantConfig,
    PlantModel,
    PlantOutputs,
    deadband,
    mu_scalar,
)
from traction_plant.reference_integrator import ReferenceSimulator
from traction_plant.single_stepper import Encoder, Simulator

__all__ = [
    "AdhesionState",
    "BatchSimulator",
    "Encoder",
    "FloatArray",
    "PlantConfig",
    "PlantModel",
    "PlantOutputs",
    "ReferenceSimulator",
    "Simulator",
    "deadband",
    "mu_scalar",
]
