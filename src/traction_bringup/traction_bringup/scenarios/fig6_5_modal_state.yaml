# Seed Fig. 6.5: modal state control (Sec. 6.2) alone, no passive readhesion: the event at -0.06 s/m
# (curve I) is damped, the one at -0.12 s/m (curve III) grows. The seed's limit is -0.10 s/m; ours is
# -0.133 s/m (nonlinear, started by a small burst; Tab. 6.5 in the controller README), so -0.12 s/m is
# close to it: the large transient of the switch to curve III at 3 s starts an event that grows into a
# limit cycle of 40-50 kN*m. (A later switch, as in fig6_19 at 4 s, starts a smaller one that stays damped.)
name: fig6_5_modal_state
figure: Fig. 6.5
description: modal state control alone on curve I (-0.06 s/m) then III (-0.12 s/m) at 0.75 m/s (branched)
drivetrain: branched
adhesion:
  conditions: [I, III]
  starts: [0.0, 3.0]
driver:
  slip_reference: [[0.0, 0.0], [0.4, 0.75]]
controller:
  scheme: modal_state
  passive_coupling: false
duration_s: 7.0
seed: 0
