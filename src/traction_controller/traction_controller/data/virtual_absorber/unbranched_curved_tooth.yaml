# Virtual absorber (on the observer's indirect-driven wheel) of the unbranched_curved_tooth drive-train,
# written by tools/tune_virtual_absorber.py. Linearised damping limit -0.1306 s/m;
# every pole decays at >= 2 1/s down to -0.1212 s/m; encoder-noise
# T_e RMS 432 N*m (limit 433).
schema_version: 1
drivetrain: unbranched_curved_tooth
mass_ratio: 0.035032347588456414
frequency_ratio: 1.1054566015563807
modal_gain_scale: 1.5353637398544833
observer_zeta: 0.031165200734809557
observer_frequency_scale: 0.9662746053175155
observer_rigid_pole_rad_s: 112.81943627746101
linear_limit_s_per_m: -0.130625
margin_1_s: 2.0
margin_limit_s_per_m: -0.12125
noise_torque_rms_nm: 431.62222707883586
noise_limit_nm: 432.7900896719107
