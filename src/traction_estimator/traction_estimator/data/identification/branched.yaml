# Identification bias of the branched drive under its natural identification run, written by
# tools/identification_study.py --calibrate (do not edit). Per wear state: the mean relative error
# (identified / full model - 1) of identifications that average the spectra of `records` records.
schema_version: 1
name: branched
run:
  kp_nms_per_rad: 250.0
  tn_s: 0.05
  slip_m_s: 0.75
  adhesion_condition: I
  fluctuation_std: 0.1
  fluctuation_time_constant_s: 0.002
  record_s: 16.0
  records: 8
points:
- wheel_radius_ratio: 1.0
  rubber_stiffness_ratio: 1.0
  omega2_bias: -0.003615513120147925
  omega3_bias: 0.0009892077027395252
  identifications: 12
  omega2_bias_standard_error: 0.0005916794683421117
- wheel_radius_ratio: 0.966
  rubber_stiffness_ratio: 1.416667
  omega2_bias: 0.00019566134763219592
  omega3_bias: 0.0014077893044759
  identifications: 12
  omega2_bias_standard_error: 0.0005485982096098555
- wheel_radius_ratio: 0.932
  rubber_stiffness_ratio: 1.833333
  omega2_bias: 0.002253557726696026
  omega3_bias: 0.0014831705818208103
  identifications: 12
  omega2_bias_standard_error: 0.0003849634718940842
- wheel_radius_ratio: 0.898
  rubber_stiffness_ratio: 2.25
  omega2_bias: 0.0034037461099208723
  omega3_bias: 0.0014564316045883412
  identifications: 12
  omega2_bias_standard_error: 0.00047417580434607815
