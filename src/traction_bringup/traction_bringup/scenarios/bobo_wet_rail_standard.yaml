# Seed Sec. 2.1 on the locomotive: the Bo'Bo' (bobo_eurosprinter, four branched cardan drives, individual
# axle control) on wet rail, curve III (Fig. 3.2) under the leading axle, each following axle's rail cleaner
# (its falling-branch gradient at 0.75 m/s less steep by 0.02 s/m per axle), the axle loads shifting under
# the tractive effort. Every axle's standard PI holds 0.75 m/s slip (Fig. 3.6's reference): the leading
# axle, on the worst rail and the most unloaded, goes into slip-stick first.
name: bobo_wet_rail_standard
figure: Sec. 2.1, Fig. 3.6
description: Bo'Bo' on wet rail (curve III leading, cleaner behind), standard PI per axle
vehicle:
  name: bobo_eurosprinter
  gradient_improvement_s_m_per_axle: 0.02
  load_shift: true
adhesion:
  conditions: [III]
  starts: [0.0]
driver:
  slip_reference: [[0.0, 0.0], [0.4, 0.75]]
controller:
  scheme: standard_pi
duration_s: 3.0
seed: 0
