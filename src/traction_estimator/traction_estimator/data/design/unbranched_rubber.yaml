# Design stage of the unbranched_rubber drive-train, written by tools/design_stage.py (do not edit).
# Worst errors over r_w' 0.898-1, c_r 1-2.25: exact frequencies J_t -0.0259%, r_w' +0.0259%, c_r' +0.3777%;
# with +-0.5 % on omega2/omega3: J_t +0.837%, r_w' +0.342%, c_r' +5.395% (information bound 0.770%, 0.291%, 2.946%).
schema_version: 1
name: unbranched_rubber
js_kgm2: 236.94177306465897
phi33: 1.4999999999999996
omega_s_coefficients:
- 112.45709484680349
- 122.00970434731263
- -60.87243359076651
- 16.964605948353416
- -76.55821000229355
- -1.010887613631728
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
c1_new_nm_per_rad: 2996507.396333169
wheels_new_kgm2: 321.4084772991906
wheelset_inertia_new_kgm2: 369.85
total_inertia_new_kgm2: 558.495144375
wheel_disc_inertia_fraction: 0.997399
gear_ratio: 4.0
calibration: exact
