# Virtual filters of the branched drive-train, written by tools/tune_virtual_filters.py.
# Yellow: linearised damping limit -0.1460 s/m, encoder-noise T_e RMS 400 N*m (limit 400); with every pole decaying at >= 0 1/s down to -0.1460 s/m.
# Green: mode-2 decay rate 84.9 1/s at dmu/dDv = 0 (standard PI 27.2 1/s).
schema_version: 1
drivetrain: branched
yellow:
  gain_nms_per_rad: 1569.794273906888
  phase_rad: -0.525062225046153
  frequency_rad_s: 387.4266110568484
  damping_ratio: 0.051574254697443804
green:
  gain_nms_per_rad: 2419.3022257866232
  phase_rad: 0.6388817548625186
  frequency_rad_s: 260.74741265065563
  damping_ratio: 1.0198005117565325
blend_s: 0.05
linear_limit_s_per_m: -0.146015625
noise_torque_rms_nm: 399.59137733541377
noise_limit_nm: 400.0
green_decay_1_s: 84.85001783554165
standard_green_decay_1_s: 27.151743154267443
margin_1_s: 0.0
margin_limit_s_per_m: -0.146015625
