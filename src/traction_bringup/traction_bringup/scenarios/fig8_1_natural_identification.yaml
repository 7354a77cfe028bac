# Seed Sec. 4.5 / 8.1: natural identification. The speed controller's Kp is lowered (700 instead of
# 2000 N*m*s/rad) so that the closed-loop poles move back to the open-loop ones; slip-stick of the 2nd
# mode arises on curve (I) and the fluctuating contact excites the 1st. The estimator identifies
# omega2, omega3 automatically once 15 s of vibrating motor speed are buffered and estimates the wear.
name: fig8_1_natural_identification
figure: Fig. 4.17 / Sec. 8.1
description: natural identification with Kp lowered on curve I with a fluctuating contact (branched, new)
drivetrain: branched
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
