# Seed Sec. 2.1 on the locomotive: the Bo'Bo' (bobo_eurosprinter) starting on dry rail. The driver's traction
# lever ramps the locomotive's tractive effort to its starting tractive effort (300 kN, the vehicle file's,
# inside Tab. 2.1's 280-420 kN) in 1.5 s and holds it. Each motor may then command F r_w / (4 i_g) =
# 10.78 kN*m (the vehicle's drives are limited to that: traction_plant.vehicle.starting_motor_torque_nm);
# the controllers' reference limit is raised to 12 kN*m so that the demand, not the limit, sets T*. The slip
# controller (standard PI, 0.5 m/s reference) would take torque back only beyond the adhesion peak (dry:
# mu_max 0.416 at 0.223 m/s). The axle loads follow the quasi-static load shift: at 300 kN the leading axle
# carries 0.85 of its static load and uses 99.8 % of its adhesion (mu 0.415, slip 0.19 m/s), the others
# 74-91 % (the trailing axle, 1.15 of its load, the least). Exactly at the starting tractive effort the
# leading axle sits at its limit and does not slip through it: about 0.6 % of the demanded effort goes into
# accelerating the train's wheelsets and drives.
name: bobo_load_shift
figure: Fig. 2.3 (Bo'Bo') under the load shift of a start
description: Bo'Bo' starting on dry rail, tractive effort ramp to 300 kN, standard PI per axle
vehicle:
  name: bobo_eurosprinter
  load_shift: true
adhesion:
  conditions: [dry]
  starts: [0.0]
driver:
  slip_reference: [[0.0, 0.5]]
  tractive_effort_kn: [[0.0, 0.0], [1.5, 300.0]]
controller:
  scheme: standard_pi
  torque_limit_nm: 12000.0
duration_s: 2.5
seed: 0
