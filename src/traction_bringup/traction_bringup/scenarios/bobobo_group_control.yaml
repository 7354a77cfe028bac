# Seed Sec. 2.1.1 on group axle control: the Bo'Bo'Bo' (bobobo_japanese: six axle-hung drives, three PWM
# inverters each driving two machines, pairs 1+3, 2+5, 4+6) on wet rail, curve III under the leading axle and
# each following axle's rail cleaner by 0.02 s/m. One standard PI per inverter on the mean of its two
# machines' speeds and torques holds 0.75 m/s slip; the machines share its torque by their torque-slip slope
# (2034 N*m*s/rad). The seed says the axle-hung drive's ruggedness keeps its torsional vibrations damped
# under group control. As parameterised (traction group-control: the group limit -0.021 s/m, set by the PI on
# the 117 Hz wheelset mode; the cardan drive's -0.066 s/m at 65 Hz) the claim does not hold: the leading
# group's axles go into slip-stick at the sum mode's 117 Hz, as bobobo_group_control_cardan's do at 65 Hz.
name: bobobo_group_control
figure: Fig. 2.8 (Bo'Bo'Bo', group axle control, Sec. 2.1.1)
description: Bo'Bo'Bo' axle-hung under group control on wet rail (curve III leading, cleaner behind), PI per inverter
vehicle:
  name: bobobo_japanese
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
