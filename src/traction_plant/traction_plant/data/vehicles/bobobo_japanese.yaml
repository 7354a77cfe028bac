schema_version: 1
name: bobobo_japanese
description: >-
  Bo'Bo'Bo' Japanese high-performance freight locomotive (seed Sec. 2.1.1, Fig. 2.8, 2.9): six axle-hung
  drives in three bogies, group axle control (three PWM inverters, each driving two motors).
reference: >-
  Tab. 2.1 (Toshiba/Mitsubishi): axle load 16.8 t, starting tractive effort 330-460 kN, 6-8 powered axles.
  The geometry is an assumption, not from the seed: pivot spacing 6.4 m, bogie wheelbase 2.5 m, the
  coupler at the Japanese standard height 0.88 m, the traction link at 0.6 m. The inverter groups pair
  drives "with equivalent adhesion conditions during occurring load shift" (Sec. 2.1.1): of the fifteen
  ways to pair six axles, the one whose worst pair differs least in load shift per unit tractive effort
  (traction_plant.vehicle.axle_load_shift_n): axles 1 and 3 (the leading axles of the front and middle
  bogie) and 4 and 6 (the trailing axles of the middle and rear bogie) share their bogies' transfer and
  differ by the body's; 2 and 5 are what is left, and differ (no pairing of three bogies' axles avoids one
  such pair under this load shift).
n_axles: 6
axle_load_t: 16.8
starting_tractive_effort_kn: 400.0
drivetrains: axle_hung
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
