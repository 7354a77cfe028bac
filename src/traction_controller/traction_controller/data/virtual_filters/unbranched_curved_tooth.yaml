# Virtual filters of the unbranched_curved_tooth drive-train, written by tools/tune_virtual_filters.py.
# Yellow: linearised damping limit -0.1327 s/m, encoder-noise T_e RMS 399 N*m (limit 400); with every pole decaying at >= 2 1/s down to -0.1305 s/m.
# Green: mode-2 decay rate 94.5 1/s at dmu/dDv = 0 (standard PI 21.0 1/s).
schema_version: 1
drivetrain: unbranched_curved_tooth
yellow:
  gain_nms_per_rad: 1565.5742134986826
  phase_rad: -0.30291989576112566
  frequency_rad_s: 413.71321200808944
  damping_ratio: 0.10005683914891896
green:
  gain_nms_per_rad: 4761.329767495626
  phase_rad: 0.42373247156596316
  frequency_rad_s: 306.84145766586977
  damping_ratio: 1.2435200610546495
blend_s: 0.05
linear_limit_s_per_m: -0.13265625
noise_torque_rms_nm: 399.23974725922113
noise_limit_nm: 400.0
green_decay_1_s: 94.47301506101594
standard_green_decay_1_s: 21.000828420965888
margin_1_s: 2.0
margin_limit_s_per_m: -0.13046875
