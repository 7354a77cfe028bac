# Seed Fig. 6.21: the Fig. 3.6 cycle with the virtual absorber (Sec. 6.4, case I of Eq. 6.31) on the
# standard PI, coupled with passive readhesion. Our finding (traction_controller README): Eq. 6.31 leaves
# the motor-clamped wheelset mode as it is, so on our drives the absorber damps no further than the PI
# (-0.052 s/m branched) and the passive readhesion (tolerance band 18 kN*m, as in fig6_9) has to act.
name: fig6_21_virtual_absorber
figure: Fig. 6.21
description: Fig. 3.6 cycle (I then III), virtual absorber with passive readhesion (branched)
drivetrain: branched
adhesion:
  conditions: [I, III]
  starts: [0.0, 4.0]
driver:
  slip_reference: [[0.0, 0.0], [0.4, 0.75]]
controller:
  scheme: virtual_absorber
  max_amplitude_nm: 18000.0
duration_s: 8.0
seed: 0
