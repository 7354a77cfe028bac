# Design stage of the unbranched_rubber drive-train, written by tools/design_stage.py (do not edit).
# Worst errors over r_w' 0.898-1, c_r 1-2.25: exact frequencies J_t +0.0274%, r_w' +0.0299%, c_r' +0.3777%;
# with +-0.5 % on omega2/omega3: J_t -0.593%, r_w' +0.337%, c_r' +5.395%;
# information bound over the same range 0.585%, 0.315%, 5.201% (worst / bound: jt 1.01, rw 1.07, cr 1.04).
# phi33 1.5 (grid 0.4-1.5); the criterion, the worst J_t error with the band, at 0.4 / 1.5 / 1.9 / 1000: 0.6310% / 0.5929% / 0.5916% / 0.5880%
# flat at the grid's upper edge, within 0.01 percentage points of its limit phi33 -> inf: a wider grid buys nothing.
schema_version: 1
name: unbranched_rubber
js_kgm2: 529.7272732838779
phi33: 1.4999999999999996
omega_s_coefficients:
- 86.34429313384798
- 99.0501114355505
- -90.19250232025678
- 21.932768338691385
- -114.62254059692343
- 13.878229644774203
omega2_new_rad_s: 145.3531022254212
omega3_new_rad_s: 410.5849954149753
cr_coefficients:
- 1.0011154580002586
- 3.832001311196137
- -2.072590122565425
- 6.288647491023228
- -7.123488895519613
- 1.2828326948626882
- 51.3665282070782
- -115.7336331058024
- 81.1885322857313
- -17.424999720694267
c1_new_nm_per_rad: 3949295.317529643
wheels_new_kgm2: 263.60524515591993
wheelset_inertia_new_kgm2: 369.85
total_inertia_new_kgm2: 793.43796
wheel_disc_inertia_fraction: 0.997399
gear_ratio: 4.0
calibration: exact
virtual_sensor_coefficients:
- 0.5223512582281719
- 0.4855241916088042
- -0.7196526321716825
- -0.6456352526113599
- 1.6104526533336794
- -0.9177285912112341
wear_curve_coefficients: []
