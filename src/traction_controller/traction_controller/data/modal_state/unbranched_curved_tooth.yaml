# Modal state controller tuning of the unbranched_curved_tooth drive-train, written by tools/tune_controllers.py.
# Linearised damping limit -0.1153 s/m, encoder-noise T_e RMS 448 N*m (limit 450).
schema_version: 1
drivetrain: unbranched_curved_tooth
decay2_1_s: 0.6544281706138573
decay3_1_s: 1.8153821044658172
frequency_scale2: 1.3317080209531302
frequency_scale3: 1.0090307981262638
rigid_pole_rad_s: 33.55515806172504
observer_zeta: 0.05823977325732899
observer_frequency_scale: 1.048793564802731
observer_rigid_pole_rad_s: 224.6581766893763
tau_s: 0.011608309391323367
linear_limit_s_per_m: -0.11531249999999998
noise_torque_rms_nm: 447.9737863094769
noise_limit_nm: 450.0
