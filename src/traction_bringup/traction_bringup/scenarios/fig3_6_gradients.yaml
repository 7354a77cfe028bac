# Seed Fig. 3.6: curve (I) then curve (III) at a wheel slip of 0.75 m/s, standard PI.
# The vibrations rise faster and saturate higher on (III) than on (I).
name: fig3_6_gradients
figure: Fig. 3.6
description: curve (I) then (III) at 0.75 m/s slip, standard PI
drivetrain: branched
adhesion:
  conditions: [I, III]
  starts: [0.0, 4.0]
driver:
  slip_reference: [[0.0, 0.0], [0.4, 0.75]]
controller:
  scheme: standard_pi
duration_s: 8.0
seed: 0
