# Seed Fig. 6.7 / 6.8: starting the active controller from the standard one by the sliding factor kappa.
# On curve (II) the standard PI lets the slip-stick event grow; at 3 s kappa switches hard (ramp 0) to
# modal state control, whose integrator has tracked the PI (joint windup prevention), and the event dies.
# A soft start: set kappa_ramp_s (e.g. 0.3 s); Fig. 6.8's comparison is in the controller README.
name: fig6_8_kappa_switching
figure: Fig. 6.8
description: standard PI on curve II, hard kappa switch to modal state control at 3 s (branched)
drivetrain: branched
adhesion:
  conditions: [II]
  starts: [0.0]
driver:
  slip_reference: [[0.0, 0.0], [0.4, 0.75]]
controller:
  scheme: modal_state
  kappa_start_s: 3.0
  kappa_ramp_s: 0.0
  passive_coupling: false
duration_s: 6.0
seed: 0
