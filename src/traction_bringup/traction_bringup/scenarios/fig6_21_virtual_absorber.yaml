# Seed Fig. 6.21: the Fig. 3.6 cycle with the virtual absorber (Sec. 6.4) on the standard PI, coupled with
# passive readhesion (Fig. 6.15). The absorber is mounted on the observer's indirect-driven wheel
# (traction_controller/observer_absorber.py; the exact Eq. 6.31 solution cannot damp the wheelset mode, see
# the controller README): it damps both events actively, the passive readhesion (tolerance band 18 kN*m, as
# in fig6_9) stands by.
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
