# Design stage of the unbranched_curved_tooth drive-train, written by tools/design_stage.py (do not edit).
# Worst errors over r_w' 0.898-1: exact frequencies J_t -0.0540%, r_w' +0.1149%, c_r' +0.0000%;
# with +-0.5 % on omega2/omega3: J_t -0.493%, r_w' +0.494%, c_r' +0.000% (information bound 0.399%, 0.256%, 0.000%).
# phi33 0.5 (grid 0.4-1.5); the criterion, the worst J_t error with the band, at 0.4 / 1.5 / 1.9 / 1000: 0.4967% / 0.4951% / 0.4952% / 0.4951%
# flat at the grid's upper edge, within 0.01 percentage points of its limit phi33 -> inf: a wider grid buys nothing.
schema_version: 1
name: unbranched_curved_tooth
js_kgm2: 536.0974414905078
phi33: 0.5
omega_s_coefficients:
- 99.3095040226785
- 81.22298380788601
- -196.12986311620386
- -268.95096766647856
- -363.7038266935997
- 56.77349367265589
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
c1_new_nm_per_rad: 5287195.392599737
wheels_new_kgm2: 100.60760237371485
wheelset_inertia_new_kgm2: 248.65699999999998
total_inertia_new_kgm2: 637.04929
wheel_disc_inertia_fraction: 0.8
gear_ratio: 4.0
calibration: band
virtual_sensor_coefficients:
- 1.7783741866904919
- 0.0
- -0.9819491053365818
- 0.0
- 0.0
- 0.3743549695646576
