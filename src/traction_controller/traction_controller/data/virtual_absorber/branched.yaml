# Virtual absorber (on the observer's indirect-driven wheel) of the branched drive-train,
# written by tools/tune_virtual_absorber.py. Linearised damping limit -0.1266 s/m;
# every pole decays at >= 2 1/s down to -0.1212 s/m; encoder-noise
# T_e RMS 396 N*m (limit 397).
schema_version: 1
drivetrain: branched
mass_ratio: 0.04258292645277821
frequency_ratio: 1.630554490116531
modal_gain_scale: 0.5655476149254695
observer_zeta: 0.013522936532749032
observer_frequency_scale: 1.0184429294675144
observer_rigid_pole_rad_s: 18.591446835575816
linear_limit_s_per_m: -0.12656250000000002
margin_1_s: 2.0
margin_limit_s_per_m: -0.12125
noise_torque_rms_nm: 396.1056407859105
noise_limit_nm: 396.5282818966114
