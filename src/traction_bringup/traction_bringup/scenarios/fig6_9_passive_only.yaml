# The Fig. 6.9 cycle with the standard PI and passive readhesion only (the state of the art to
# compare fig6_9_active_passive with, same cycle and tolerance band): slip-stick is stopped by taking
# torque off.
name: fig6_9_passive_only
figure: Fig. 6.9 (baseline)
description: curves I, II, -0.15 s/m, II at 0.75 m/s slip, standard PI with passive readhesion
drivetrain: branched
adhesion:
  conditions: [I, II, "gradient:-0.15", II]
  starts: [0.0, 3.0, 6.0, 10.0]
driver:
  slip_reference: [[0.0, 0.0], [0.4, 0.75]]
controller:
  scheme: passive
  max_amplitude_nm: 18000.0
duration_s: 13.0
seed: 0
