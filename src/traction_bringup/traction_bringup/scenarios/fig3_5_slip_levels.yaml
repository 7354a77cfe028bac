# Seed Fig. 3.5: start-up on adhesion curve (III) to the wheel slips 0.6, 0.75 and 0.9 m/s
# with the standard PI speed controller. Slip-stick vibrations arise in the 2nd mode
# (the wheelset shaft, T67), and their saturated amplitude grows with the slip.
name: fig3_5_slip_levels
figure: Fig. 3.5
description: start-up on curve (III) to slips 0.6, 0.75, 0.9 m/s, standard PI
drivetrain: branched
wheel_radius_ratio: 1.0
rubber_stiffness_ratio: 1.0
adhesion:
  conditions: [III]
  starts: [0.0]
driver:
  slip_reference: [[0.0, 0.0], [0.4, 0.6], [3.0, 0.6], [3.2, 0.75], [6.0, 0.75], [6.2, 0.9]]
controller:
  scheme: standard_pi
duration_s: 9.0
seed: 0
