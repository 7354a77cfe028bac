# Design stage of the branched drive-train, written by tools/design_stage.py (do not edit).
# Worst errors over r_w' 0.898-1, c_r 1-2.25: exact frequencies J_t -0.0249%, r_w' +0.0251%, c_r' +0.3806%;
# with +-0.5 % on omega2/omega3: J_t +0.829%, r_w' +0.341%, c_r' +5.437% (information bound 0.764%, 0.291%, 2.974%).
schema_version: 1
name: branched
js_kgm2: 241.72727767003445
phi33: 1.4999999999999996
omega_s_coefficients:
- 110.13243754888366
- 119.39240314384783
- -60.446110462790955
- 16.278099731313986
- -75.48669212621493
- -0.7674904400686177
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
c1_new_nm_per_rad: 2931947.328626048
wheels_new_kgm2: 320.8348502318223
wheelset_inertia_new_kgm2: 369.85
total_inertia_new_kgm2: 562.7022420312499
wheel_disc_inertia_fraction: 0.997399
gear_ratio: 4.0
calibration: exact
