schema_version: 1
name: unbranched_rubber
description: 'Unbranched seven-inertia cardan hollow-shaft drive with rubber joints (seed Fig. 4.1a):
  braking forces act directly on the wheel discs.'
derivation: Derived from the branched drive by removing the brake shaft (inertias 8-10 and shafts 3-8,
  8-9, 9-10); all other values are the branched drive's. The seed gives no frequencies for this drive.
motor: 1
direct_wheel: 6
indirect_wheel: 7
brakes:
- 6
- 7
wheel_radius_new_m: 0.575
wheel_disc_inertia_fraction: 0.997399
hollow_shaft: 4-5
wheelset_shaft: 6-7
inertias:
- number: 1
  name: motor rotor
  j_kgm2: 13.4108
- number: 2
  name: pinion
  j_kgm2: 1.33071
- number: 3
  name: gear wheel
  j_kgm2: 137.918
- number: 4
  name: hollow shaft (gear side)
  j_kgm2: 33.4338
- number: 5
  name: hollow shaft (wheel side)
  j_kgm2: 16.372
- number: 6
  name: direct-driven wheel
  j_kgm2: 194.159
- number: 7
  name: indirect-driven wheel
  j_kgm2: 175.691
shafts:
- name: 1-2
  c_nm_per_rad: 16615600.0
  d_nms_per_rad: 118.4
  ratio: 1.0
  backlash_rad: 0.0
  rubber: false
- name: 2-3
  c_nm_per_rad: 634123000.0
  d_nms_per_rad: 1029.0
  ratio: 0.25
  backlash_rad: 0.0
  rubber: false
- name: 3-4
  c_nm_per_rad: 27041100.0
  d_nms_per_rad: 4976.0
  ratio: 1.0
  backlash_rad: 0.0
  rubber: true
- name: 4-5
  c_nm_per_rad: 11123900.0
  d_nms_per_rad: 95.17
  ratio: 1.0
  backlash_rad: 0.0
  rubber: false
- name: 5-6
  c_nm_per_rad: 9711590.0
  d_nms_per_rad: 10690.0
  ratio: 1.0
  backlash_rad: 0.0
  rubber: true
- name: 6-7
  c_nm_per_rad: 14676000.0
  d_nms_per_rad: 393.2
  ratio: 1.0
  backlash_rad: 0.0
  rubber: false
reference:
  model_frequencies_hz:
  - 23.134
  - 65.347
  - 138.393
  - 204.632
  - 245.689
  - 1078.779
