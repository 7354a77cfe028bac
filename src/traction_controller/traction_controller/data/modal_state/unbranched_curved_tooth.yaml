# Modal state controller tuning of the unbranched_curved_tooth drive-train, written by tools/tune_controllers.py.
# Linearised damping limit -0.1478 s/m, encoder-noise T_e RMS 446 N*m (limit 450).
schema_version: 1
drivetrain: unbranched_curved_tooth
decay2_1_s: 0.8581146449785096
decay3_1_s: 1.5075174324376286
frequency_scale2: 1.068125753828276
frequency_scale3: 1.025376074794198
rigid_pole_rad_s: 43.4972550767938
observer_zeta: 0.01921237102162502
observer_frequency_scale: 0.969461417973275
observer_rigid_pole_rad_s: 190.18775545673196
tau_s: 0.004166899923279683
linear_limit_s_per_m: -0.1478125
noise_torque_rms_nm: 446.1753501772276
noise_limit_nm: 450.0
