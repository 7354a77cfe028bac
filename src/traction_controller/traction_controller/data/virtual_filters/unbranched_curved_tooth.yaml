# Virtual filters of the unbranched_curved_tooth drive-train, written by tools/tune_virtual_filters.py.
# Yellow: linearised damping limit -0.1312 s/m, encoder-noise T_e RMS 400 N*m (limit 400); with every pole decaying at >= 2 1/s down to -0.1290 s/m.
# Green: mode-2 decay rate 88.0 1/s at dmu/dDv = 0 (standard PI 21.0 1/s).
schema_version: 1
drivetrain: unbranched_curved_tooth
yellow:
  gain_nms_per_rad: 1520.443568783292
  phase_rad: -0.20518388345344787
  frequency_rad_s: 417.0568108986704
  damping_ratio: 0.10182270165618916
green:
  gain_nms_per_rad: 4259.364541577878
  phase_rad: 0.4013021384473591
  frequency_rad_s: 253.70168589526622
  damping_ratio: 1.1864079999894788
blend_s: 0.05
linear_limit_s_per_m: -0.131171875
noise_torque_rms_nm: 399.8857415226774
noise_limit_nm: 400.0
green_decay_1_s: 87.95208681491373
standard_green_decay_1_s: 21.000828420965888
margin_1_s: 2.0
margin_limit_s_per_m: -0.128984375
