schema_version: 1
name: unbranched_curved_tooth
description: Unbranched seven-inertia drive with highly stiff curved-tooth couplings (seed Fig. 4.1c,
  A.3, A.4; Sec. 4.4.4).
derivation: 'Fitted by tools/fit_drivetrains.py: least squares over log-parameters on the seed''s eigenfrequencies
  of the free undamped drive-train, with weak priors from the class 1016/1116 plausibility frame (docs/design.md). Damping d = 2 zeta c / omega at the mode where the shaft is most stressed (zeta 0.0055 steel,
  0.08 rubber, calibrated to a 2nd-mode stability limit of about -0.048 s/m). Inertias and stiffnesses
  are on their own shafts (gear ratios in the shaft entries). Targets: Fig. A.4 frequencies with J7 =
  110.7 kg*m^2 held fixed. Damping of the curved-tooth couplings: motor side (2-3) zeta 0.05 (with steel
  damping the 194 Hz mode it carries is driven unstable by the standard PI''s phase lag), wheel side (5-6)
  zeta 0.0151, calibrated (bisection on the linearised full plant with the standard PI) to a standard-scheme
  damping limit of -0.04 s/m (Tab. 6.5 / 8.1).'
motor: 1
direct_wheel: 6
indirect_wheel: 7
brakes:
- 6
- 7
wheel_radius_new_m: 0.575
wheel_disc_inertia_fraction: 0.8
hollow_shaft: 4-5
wheelset_shaft: 6-7
inertias:
- number: 1
  name: motor rotor
  j_kgm2: 9.52906
- number: 2
  name: motor-side coupling
  j_kgm2: 3.53007
- number: 3
  name: pinion
  j_kgm2: 2.20857
- number: 4
  name: gear wheel
  j_kgm2: 138.307
- number: 5
  name: hollow shaft
  j_kgm2: 5.80209
- number: 6
  name: direct-driven wheel
  j_kgm2: 137.957
- number: 7
  name: indirect-driven wheel
  j_kgm2: 110.7
shafts:
- name: 1-2
  c_nm_per_rad: 26486200.0
  d_nms_per_rad: 80.2
  ratio: 1.0
  backlash_rad: 0.0
  rubber: false
- name: 2-3
  c_nm_per_rad: 12358200.0
  d_nms_per_rad: 1016.0
  ratio: 1.0
  backlash_rad: 0.0
  rubber: false
- name: 3-4
  c_nm_per_rad: 1101930000.0
  d_nms_per_rad: 1821.0
  ratio: 0.25
  backlash_rad: 0.0
  rubber: false
- name: 4-5
  c_nm_per_rad: 64058600.0
  d_nms_per_rad: 200.0
  ratio: 1.0
  backlash_rad: 0.0
  rubber: false
- name: 5-6
  c_nm_per_rad: 8071180.0
  d_nms_per_rad: 1237.0
  ratio: 1.0
  backlash_rad: 0.0
  rubber: false
- name: 6-7
  c_nm_per_rad: 9414120.0
  d_nms_per_rad: 241.6
  ratio: 1.0
  backlash_rad: 0.0
  rubber: false
reference:
  seed_frequencies_hz:
  - 31.39
  - 68.22
  - 193.61
  - 560.84
  - 577.97
  - 1059.61
  model_frequencies_hz:
  - 31.39
  - 68.22
  - 193.605
  - 560.648
  - 578.171
  - 1059.638
  max_abs_error_percent: 0.0348
  j7_kgm2: 110.7
  motor_side_coupling_damping_ratio: 0.05
  wheel_side_coupling_damping_ratio: 0.01512
