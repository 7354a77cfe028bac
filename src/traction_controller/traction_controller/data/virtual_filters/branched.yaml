# Virtual filters of the branched drive-train, written by tools/tune_virtual_filters.py.
# Yellow: linearised damping limit -0.1334 s/m, encoder-noise T_e RMS 348 N*m (limit 400); with every pole decaying at >= 0 1/s down to -0.1334 s/m.
# Green: mode-2 decay rate 90.7 1/s at dmu/dDv = 0 (standard PI 27.2 1/s).
schema_version: 1
drivetrain: branched
yellow:
  gain_nms_per_rad: 1097.6316681374508
  phase_rad: -0.5221522219247632
  frequency_rad_s: 396.1811389275243
  damping_ratio: 0.04019159860733213
green:
  gain_nms_per_rad: 4380.060615682979
  phase_rad: 0.40854491272942023
  frequency_rad_s: 199.86096744745686
  damping_ratio: 1.4514191604202589
blend_s: 0.05
linear_limit_s_per_m: -0.1334375
noise_torque_rms_nm: 347.6379490572453
noise_limit_nm: 400.0
green_decay_1_s: 90.74984724134136
standard_green_decay_1_s: 27.151743154267443
margin_1_s: 0.0
margin_limit_s_per_m: -0.1334375
