# Seed Sec. 4.4 / 4.5 / 8.1-8.2: natural identification and parameter estimation at new, half-worn and
# fully worn wheels (r_w' = 1, 0.949, 0.898; Eq. 4.37), one run each, the fig8_1 set-up (Kp lowered to
# 700 N*m*s/rad, curve I with a fluctuating contact). `traction run wear_sweep` prints, per run, the
# plant's omega2, omega3 beside the identified ones and the estimated wheel radius ratio.
name: wear_sweep
figure: Fig. 4.15 / Sec. 8.1
description: natural identification + wear estimate at new, half-worn and worn wheels (branched)
drivetrain: branched
sweep:
  wheel_radius_ratio: [1.0, 0.949, 0.898]
adhesion:
  conditions: [I]
  starts: [0.0]
  fluctuation_std: 0.1
  fluctuation_time_constant_s: 0.002
driver:
  slip_reference: [[0.0, 0.0], [0.4, 0.75]]
controller:
  scheme: standard_pi
  kp_nms_per_rad: 700.0
estimator:
  identification_interval_s: 16.0
  identification_window_s: 15.0
  vibration_threshold_nm: 20000.0
duration_s: 16.5
seed: 0
