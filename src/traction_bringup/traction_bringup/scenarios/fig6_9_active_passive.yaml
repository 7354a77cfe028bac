# Seed Fig. 6.9: curves (I) -> (II) -> (III) at 0.75 m/s with modal state control coupled with passive
# readhesion: the active scheme damps (I) and (II); (III) lies beyond its limit, the passive readhesion
# intervenes there, and active damping resumes. Our modal state control damps the branched drive to
# -0.133 s/m, curve III (-0.12 s/m) included, so the third segment is a falling branch beyond our limit,
# -0.15 s/m, followed by curve II again. The passive readhesion's tolerance band is 18 kN*m.
name: fig6_9_active_passive
figure: Fig. 6.9
description: curves I, II, -0.15 s/m, II at 0.75 m/s slip, modal state control with passive readhesion
drivetrain: branched
adhesion:
  conditions: [I, II, "gradient:-0.15", II]
  starts: [0.0, 3.0, 6.0, 10.0]
driver:
  slip_reference: [[0.0, 0.0], [0.4, 0.75]]
controller:
  scheme: modal_state
  max_amplitude_nm: 18000.0
duration_s: 13.0
seed: 0
