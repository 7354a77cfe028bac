# Seed Fig. 6.9: curves (I) -> (II) -> (III) at 0.75 m/s with modal state control coupled with
# passive readhesion. On our branched drive the active scheme alone damps all three (its limit is
# -0.13 s/m); the state machine reports ATTENTION on the falling branch.
name: fig6_9_active_passive
figure: Fig. 6.9
description: curves I, II, III at 0.75 m/s slip, modal state control with passive readhesion
drivetrain: branched
adhesion:
  conditions: [I, II, III]
  starts: [0.0, 3.0, 6.0]
driver:
  slip_reference: [[0.0, 0.0], [0.4, 0.75]]
controller:
  scheme: modal_state
duration_s: 9.0
seed: 0
