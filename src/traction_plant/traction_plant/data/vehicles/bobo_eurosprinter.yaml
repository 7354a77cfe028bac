schema_version: 1
name: bobo_eurosprinter
description: >-
  Bo'Bo' European high-performance locomotive of the Eurosprinter family (seed Sec. 2.1, Fig. 2.3, 2.5,
  2.6): four cardan hollow-shaft drives, individual axle control (one PWM inverter per drive).
reference: >-
  Tab. 2.1 (Siemens): axle load 20-22.5 t, starting tractive effort 280-420 kN, 4-6 powered axles; the
  values below lie inside those ranges (86 t, the class 1016 mass the drive-train files assume). The
  geometry is an assumption typical of the family, not from the seed: pivot spacing 9.9 m, bogie
  wheelbase 3.0 m, draw gear at the UIC buffer height 1.06 m, tractive force passed to the body by a
  low traction link at 0.45 m.
n_axles: 4
axle_load_t: 21.5
starting_tractive_effort_kn: 300.0
drivetrains: branched
control: individual
groups: [[1], [2], [3], [4]]
axles_per_bogie: 2
coupler_height_m: 1.06
pivot_height_m: 0.45
pivot_spacing_m: 9.9
bogie_wheelbase_m: 3.0
# the machines' torque-slip slope (used only when an inverter drives two of them: not under individual control)
machine_slip_frequency_hz: 1.5
machine_pole_pairs: 2
