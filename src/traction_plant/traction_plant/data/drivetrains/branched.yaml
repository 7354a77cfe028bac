schema_version: 1
name: branched
description: Branched ten-inertia cardan hollow-shaft drive with separate brake shaft (seed Fig. 2.11/2.12,
  4.1b; Tab. 3.1).
derivation: 'Fitted by tools/fit_drivetrains.py: least squares over log-parameters on the seed''s eigenfrequencies
  of the free undamped drive-train, with weak priors from the class 1016/1116 plausibility frame (docs/design.md). Damping d = 2 zeta c / omega at the mode where the shaft is most stressed (zeta 0.0055 steel,
  0.08 rubber, calibrated to a 2nd-mode stability limit of about -0.048 s/m). Inertias and stiffnesses
  are on their own shafts (gear ratios in the shaft entries). Targets: Tab. 3.1 frequencies and most-stressed
  stiffnesses; worn and aged (c_r'' = 2.25, r_w'' = 0.898) 30.9 and 81.6 Hz (Sec. 4.3.4); the wheel-disc
  inertia fraction of the wear law is fitted too.'
motor: 1
direct_wheel: 6
indirect_wheel: 7
brakes:
- 9
- 10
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
- number: 8
  name: brake-shaft gear
  j_kgm2: 4.83145
- number: 9
  name: brake shaft
  j_kgm2: 1.92311
- number: 10
  name: brake disc
  j_kgm2: 4.01561
shafts:
- name: 1-2
  c_nm_per_rad: 16615600.0
  d_nms_per_rad: 120.6
  ratio: 1.0
  backlash_rad: 0.0
  rubber: false
- name: 2-3
  c_nm_per_rad: 634123000.0
  d_nms_per_rad: 1062.0
  ratio: 0.25
  backlash_rad: 0.0
  rubber: false
- name: 3-4
  c_nm_per_rad: 27041100.0
  d_nms_per_rad: 4975.0
  ratio: 1.0
  backlash_rad: 0.0
  rubber: true
- name: 4-5
  c_nm_per_rad: 11123900.0
  d_nms_per_rad: 95.23
  ratio: 1.0
  backlash_rad: 0.0
  rubber: false
- name: 5-6
  c_nm_per_rad: 9711590.0
  d_nms_per_rad: 10860.0
  ratio: 1.0
  backlash_rad: 0.0
  rubber: true
- name: 6-7
  c_nm_per_rad: 14676000.0
  d_nms_per_rad: 393.3
  ratio: 1.0
  backlash_rad: 0.0
  rubber: false
- name: 3-8
  c_nm_per_rad: 206241000.0
  d_nms_per_rad: 319.5
  ratio: 1.6
  backlash_rad: 0.0
  rubber: false
- name: 8-9
  c_nm_per_rad: 4707590.0
  d_nms_per_rad: 70.14
  ratio: 1.0
  backlash_rad: 0.0
  rubber: false
- name: 9-10
  c_nm_per_rad: 5408050.0
  d_nms_per_rad: 24.18
  ratio: 1.0
  backlash_rad: 0.0
  rubber: false
reference:
  seed_frequencies_hz:
  - 22.78
  - 65.31
  - 117.5
  - 138.4
  - 204.5
  - 241.3
  - 391.6
  - 1045.0
  - 1130.0
  model_frequencies_hz:
  - 22.771
  - 65.326
  - 117.498
  - 138.402
  - 204.498
  - 241.299
  - 391.599
  - 1044.873
  - 1130.194
  max_abs_error_percent: 0.0401
  worn_aged_frequencies_hz:
  - 30.913
  - 81.577
  seed_worn_aged_frequencies_hz:
  - 30.9
  - 81.6
  most_stressed_tab_3_1:
  - 5-6
  - 6-7
  - 8-9
  - 3-4
  - 4-5
  - 1-2
  - 9-10
  - 2-3
  - 3-8
