# Virtual filters of the unbranched_curved_tooth drive-train, written by tools/tune_virtual_filters.py.
# Yellow: linearised damping limit -0.1409 s/m, encoder-noise T_e RMS 400 N*m (limit 400).
# Green: mode-2 decay rate 94.5 1/s at dmu/dDv = 0 (standard PI 21.0 1/s).
schema_version: 1
drivetrain: unbranched_curved_tooth
yellow:
  gain_nms_per_rad: 1415.7736973387334
  phase_rad: -0.2539541342967401
  frequency_rad_s: 417.29832883697225
  damping_ratio: 0.08918271465596482
green:
  gain_nms_per_rad: 4761.329767495626
  phase_rad: 0.42373247156596316
  frequency_rad_s: 306.84145766586977
  damping_ratio: 1.2435200610546495
blend_s: 0.05
linear_limit_s_per_m: -0.140859375
noise_torque_rms_nm: 399.76709704277835
noise_limit_nm: 400.0
green_decay_1_s: 94.473015060905
standard_green_decay_1_s: 21.000828420965888
