# Virtual absorber (on the observer's indirect-driven wheel) of the unbranched_curved_tooth drive-train,
# written by tools/tune_virtual_absorber.py. Linearised damping limit -0.1341 s/m;
# every pole decays at >= 2 1/s down to -0.1256 s/m; encoder-noise
# T_e RMS 433 N*m (limit 433).
schema_version: 1
drivetrain: unbranched_curved_tooth
mass_ratio: 0.030311581139935824
frequency_ratio: 1.087234478708368
modal_gain_scale: 1.9426356656049522
observer_zeta: 0.03191854939274072
observer_frequency_scale: 0.9713987773212218
observer_rigid_pole_rad_s: 52.14618406184589
linear_limit_s_per_m: -0.13406250000000003
margin_1_s: 2.0
margin_limit_s_per_m: -0.125625
noise_torque_rms_nm: 433.2050471029406
noise_limit_nm: 433.331623496145
