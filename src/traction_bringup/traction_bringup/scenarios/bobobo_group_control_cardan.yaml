# The counter-example of bobobo_group_control: the same Bo'Bo'Bo', group control, rail and PI per inverter, with
# branched cardan drives (bobobo_group_branched) in place of the axle-hung ones. The seed's claim expects this
# one to vibrate and the axle-hung one not; both do, each at its own drive's wheelset mode (65 Hz here).
name: bobobo_group_control_cardan
figure: Fig. 2.8 with cardan drives (the counter-example of Sec. 2.1.1's claim)
description: Bo'Bo'Bo' branched cardan under group control on wet rail (curve III leading, cleaner behind), PI per inverter
vehicle:
  name: bobobo_group_branched
  gradient_improvement_s_m_per_axle: 0.02
  load_shift: true
adhesion:
  conditions: [III]
  starts: [0.0]
driver:
  slip_reference: [[0.0, 0.0], [0.4, 0.75]]
controller:
  scheme: standard_pi
duration_s: 2.5
seed: 0
