# Design stage of the unbranched_curved_tooth drive-train, written by tools/design_stage.py (do not edit).
# Worst errors over r_w' 0.898-1: exact frequencies J_t -0.0843%, r_w' +0.1122%, c_r' +0.0000%;
# with +-0.5 % on omega2/omega3: J_t -0.792%, r_w' +0.493%, c_r' +0.000% (information bound 0.646%, 0.256%, 0.000%).
schema_version: 1
name: unbranched_curved_tooth
js_kgm2: 286.87180477206533
phi33: 0.4
omega_s_coefficients:
- 135.82473557278294
- 180.40557323493508
- -248.70396258641193
- -373.3099423994487
- -498.08382567254307
- 56.67507634053578
omega2_new_rad_s: 197.23027732350454
omega3_new_rad_s: 428.63907176628294
cr_coefficients:
- 1.0
- 0.0
- 0.0
- 0.0
- 0.0
- 0.0
- 0.0
- 0.0
- 0.0
- 0.0
c1_new_nm_per_rad: 5292313.982149966
wheels_new_kgm2: 106.5166076644756
wheelset_inertia_new_kgm2: 248.65699999999998
total_inertia_new_kgm2: 393.7203212499999
wheel_disc_inertia_fraction: 0.8
gear_ratio: 4.0
calibration: band
