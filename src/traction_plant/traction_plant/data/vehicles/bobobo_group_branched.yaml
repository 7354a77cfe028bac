schema_version: 1
name: bobobo_group_branched
description: >-
  The counter-example of seed Sec. 2.1.1's claim: the Bo'Bo'Bo' of bobobo_japanese (group axle control, the
  same pairs, loads and geometry) with branched cardan hollow-shaft drives instead of axle-hung ones. Not a
  locomotive of the seed: the vehicle on which the claim says group control would not keep the torsional
  vibrations damped.
reference: >-
  As bobobo_japanese (Tab. 2.1, Toshiba/Mitsubishi; the geometry and the machines are assumptions); the
  drive is the branched drive of the European locomotive (Fig. 2.6, its fitted parameter file).
n_axles: 6
axle_load_t: 16.8
starting_tractive_effort_kn: 400.0
drivetrains: branched
control: group
groups: [[1, 3], [2, 5], [4, 6]]
axles_per_bogie: 2
coupler_height_m: 0.88
pivot_height_m: 0.6
pivot_spacing_m: 6.4
bogie_wheelbase_m: 2.5
# the machines' torque-slip slope shares each group's torque (assumptions: the seed gives neither)
machine_slip_frequency_hz: 1.5
machine_pole_pairs: 2
