# Design stage of the branched drive-train, written by tools/design_stage.py (do not edit).
# Worst errors over r_w' 0.898-1, c_r 1-2.25: exact frequencies J_t +0.0271%, r_w' +0.0297%, c_r' +0.3806%;
# with +-0.5 % on omega2/omega3: J_t -0.572%, r_w' +0.336%, c_r' +5.437%;
# information bound over the same range 0.564%, 0.314%, 5.238% (worst / bound: jt 1.01, rw 1.07, cr 1.04).
# phi33 1.5 (grid 0.4-1.5); the criterion, the worst J_t error with the band, at 0.4 / 1.5 / 1.9 / 1000: 0.6054% / 0.5720% / 0.5709% / 0.5675%
# flat at the grid's upper edge, within 0.01 percentage points of its limit phi33 -> inf: a wider grid buys nothing.
schema_version: 1
name: branched
js_kgm2: 558.8097051099265
phi33: 1.4999999999999996
omega_s_coefficients:
- 83.27348285246906
- 95.5336097448526
- -89.1836770789624
- 20.916630838575873
- -112.54276990838648
- 15.19288721229933
omega2_new_rad_s: 143.0733844052041
omega3_new_rad_s: 410.4570441128089
cr_coefficients:
- 1.001111493784048
- 3.8261700300688726
- -2.1278244199983876
- 6.351449184350683
- -7.451167073074235
- 1.4418353116500622
- 50.71286908814679
- -117.29096485860293
- 84.67326387449121
- -18.765324228771405
c1_new_nm_per_rad: 3875050.7822596272
wheels_new_kgm2: 262.10246192859336
wheelset_inertia_new_kgm2: 369.85
total_inertia_new_kgm2: 821.0095951999999
wheel_disc_inertia_fraction: 0.997399
gear_ratio: 4.0
calibration: exact
virtual_sensor_coefficients:
- 0.5255341987668058
- 0.4913588166431129
- -0.7258193545013693
- -0.6480173827714292
- 1.6453253998489896
- -0.9348147685494103
wear_curve_coefficients: []
