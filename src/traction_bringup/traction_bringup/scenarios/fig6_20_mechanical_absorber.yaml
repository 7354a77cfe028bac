# Seed Fig. 6.20: the Fig. 3.6 cycle with a mechanical absorber on the indirect-driven wheel (Fig. 6.10,
# tuned to the wheelset mode; mass ratio 0.1) and the standard PI.
name: fig6_20_mechanical_absorber
figure: Fig. 6.20
description: Fig. 3.6 cycle (I then III), mechanical absorber on the wheelset, standard PI (branched)
drivetrain: branched
mechanical_absorber_ratio: 0.1
adhesion:
  conditions: [I, III]
  starts: [0.0, 4.0]
driver:
  slip_reference: [[0.0, 0.0], [0.4, 0.75]]
controller:
  scheme: standard_pi
duration_s: 8.0
seed: 0
