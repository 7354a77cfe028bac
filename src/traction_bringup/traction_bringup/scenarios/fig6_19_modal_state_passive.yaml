# Seed Fig. 6.19: the Fig. 3.6 cycle (curve I, then III at 0.75 m/s) with modal state control coupled with
# passive readhesion. Compare with fig3_6_gradients (standard PI, same cycle and seed).
name: fig6_19_modal_state_passive
figure: Fig. 6.19
description: Fig. 3.6 cycle (I then III), modal state control with passive readhesion (branched)
drivetrain: branched
adhesion:
  conditions: [I, III]
  starts: [0.0, 4.0]
driver:
  slip_reference: [[0.0, 0.0], [0.4, 0.75]]
controller:
  scheme: modal_state
  max_amplitude_nm: 18000.0
duration_s: 8.0
seed: 0
