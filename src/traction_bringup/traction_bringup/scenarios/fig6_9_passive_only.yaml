# The Fig. 6.9 cycle with the standard PI and passive readhesion only (the state of the art to
# compare fig6_9_active_passive with): slip-stick on (II) and (III) is stopped by taking torque off.
name: fig6_9_passive_only
figure: Fig. 6.9 (baseline)
description: curves I, II, III at 0.75 m/s slip, standard PI with passive readhesion
drivetrain: branched
adhesion:
  conditions: [I, II, III]
  starts: [0.0, 3.0, 6.0]
driver:
  slip_reference: [[0.0, 0.0], [0.4, 0.75]]
controller:
  scheme: passive
duration_s: 9.0
seed: 0
