# Seed Fig. 6.16-6.18: the Fig. 3.6 cycle (I then III) with the virtual filters and their looping state
# machine, coupled with passive readhesion: GO runs the green filter (virtual protection of the hollow-shaft
# mode), PROCEED WITH CAUTION the yellow pair (the virtual absorber on the observer's indirect-driven wheel),
# STOP adds the red one (the passive T_r reduction; tolerance band 18 kN*m, as in fig6_9 and fig6_21).
# Every transition is logged with its cause and published on controller/status.
name: fig6_17_virtual_filters
figure: Fig. 6.17
description: Fig. 3.6 cycle (I then III), virtual filters and the looping state machine with passive readhesion
drivetrain: branched
adhesion:
  conditions: [I, III]
  starts: [0.0, 4.0]
driver:
  slip_reference: [[0.0, 0.0], [0.4, 0.75]]
controller:
  scheme: virtual_filters
  max_amplitude_nm: 18000.0
duration_s: 8.0
seed: 0
