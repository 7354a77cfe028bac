# Design stage of the unbranched_curved_tooth drive-train, written by tools/design_stage.py (do not edit).
# Worst errors over r_w' 0.898-1: exact frequencies J_t -0.0032%, r_w' +0.0054%, c_r' +0.0000%;
# with +-0.5 % on omega2/omega3: J_t -0.398%, r_w' +0.354%, c_r' +0.000%;
# information bound over the same range 0.399%, 0.352%, 0.000% (worst / bound: jt 1.00, rw 1.01).
# phi33 0.6 (grid 0.4-1.5); the criterion, the worst J_t error with the band, at 0.4 / 1.5 / 1.9 / 1000: 0.4317% / 0.4174% / 0.4186% / 0.4216%
# flat at the grid's upper edge, within 0.01 percentage points of its limit phi33 -> inf: a wider grid buys nothing.
schema_version: 1
name: unbranched_curved_tooth
js_kgm2: 387.5791358447543
phi33: 0.6
omega_s_coefficients:
- 141.66742737658075
- 0.0
- 0.0
- 0.0
- 0.0
- 0.0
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
c1_new_nm_per_rad: 7778581.471552188
wheels_new_kgm2: 249.45002161592038
wheelset_inertia_new_kgm2: 248.65699999999998
total_inertia_new_kgm2: 637.04929
wheel_disc_inertia_fraction: 0.8
gear_ratio: 4.0
calibration: exact
virtual_sensor_coefficients:
- 1.18875482746997
- 0.0
- -0.4193478351052129
- 0.0
- 0.0
- -0.15837849907656737
wear_curve_coefficients:
- 1.505425621606833e-08
- 0.6441425169938184
- 0.09222334570877187
- -0.034449353476448084
