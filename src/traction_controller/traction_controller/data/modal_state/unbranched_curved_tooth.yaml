# Modal state controller tuning of the unbranched_curved_tooth drive-train, written by tools/tune_controllers.py.
# Linearised damping limit -0.1438 s/m, encoder-noise T_e RMS 447 N*m (limit 450).
schema_version: 1
drivetrain: unbranched_curved_tooth
decay2_1_s: 0.859684988137217
decay3_1_s: 1.5143720507291565
frequency_scale2: 1.0707287367844225
frequency_scale3: 1.0247014902014069
rigid_pole_rad_s: 44.31669897876101
observer_zeta: 0.019973681574393626
observer_frequency_scale: 0.969655706324521
observer_rigid_pole_rad_s: 191.6337370114418
tau_s: 0.0043055778055919635
linear_limit_s_per_m: -0.14375000000000002
noise_torque_rms_nm: 446.73363247025264
noise_limit_nm: 450.0
