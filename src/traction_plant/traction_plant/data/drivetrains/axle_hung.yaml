schema_version: 1
name: axle_hung
description: Axle-hung five-inertia drive without rubber elements (seed Fig. 2.13).
derivation: 'Plausibility values, not fitted: the seed gives no frequencies for this drive. Motor, pinion
  and wheel inertias as the branched drive''s priors; steel stiffnesses; the gear wheel sits on the axle
  next to the direct-driven wheel (shaft 3-4), the wheelset shaft is 4-5.'
motor: 1
direct_wheel: 4
indirect_wheel: 5
brakes:
- 4
- 5
wheel_radius_new_m: 0.575
wheel_disc_inertia_fraction: 0.997399
hollow_shaft: 3-4
wheelset_shaft: 4-5
inertias:
- number: 1
  name: motor rotor
  j_kgm2: 20.0
- number: 2
  name: pinion
  j_kgm2: 0.6
- number: 3
  name: gear wheel
  j_kgm2: 60.0
- number: 4
  name: direct-driven wheel
  j_kgm2: 160.0
- number: 5
  name: indirect-driven wheel
  j_kgm2: 110.0
shafts:
- name: 1-2
  c_nm_per_rad: 20000000.0
  d_nms_per_rad: 89.27
  ratio: 1.0
  backlash_rad: 0.0
  rubber: false
- name: 2-3
  c_nm_per_rad: 4000000000.0
  d_nms_per_rad: 1944.0
  ratio: 0.25
  backlash_rad: 0.0
  rubber: false
- name: 3-4
  c_nm_per_rad: 60000000.0
  d_nms_per_rad: 913.2
  ratio: 1.0
  backlash_rad: 0.0
  rubber: false
- name: 4-5
  c_nm_per_rad: 11000000.0
  d_nms_per_rad: 372.3
  ratio: 1.0
  backlash_rad: 0.0
  rubber: false
reference:
  model_frequencies_hz:
  - 51.731
  - 115.03
  - 392.215
  - 3603.056
