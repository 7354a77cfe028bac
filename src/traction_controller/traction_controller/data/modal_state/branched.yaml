# Modal state controller tuning of the branched drive-train, written by tools/tune_controllers.py.
# Linearised damping limit -0.1398 s/m, encoder-noise T_e RMS 409 N*m (limit 450).
schema_version: 1
drivetrain: branched
decay2_1_s: 3.717918714581011
decay3_1_s: 2.9176520648828204
frequency_scale2: 1.1105901478166613
frequency_scale3: 0.9893356695949271
rigid_pole_rad_s: 11.838312832739735
observer_zeta: 0.018116722621218006
observer_frequency_scale: 1.0119864857710872
observer_rigid_pole_rad_s: 40.90736480901029
tau_s: 0.0009411347116553068
linear_limit_s_per_m: -0.13984375000000002
noise_torque_rms_nm: 408.7920431923829
noise_limit_nm: 450.0
