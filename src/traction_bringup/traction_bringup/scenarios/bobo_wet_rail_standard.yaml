# Seed Sec. 2.1 on the locomotive: the Bo'Bo' (bobo_eurosprinter, four branched cardan drives, individual
# axle control) on wet rail, curve III (Fig. 3.2) under the leading axle, each following axle's rail cleaner
# (its falling-branch gradient at 0.75 m/s less steep by 0.02 s/m per axle), the axle loads shifting under
# the tractive effort. Every axle's standard PI holds 0.75 m/s slip (Fig. 3.6's reference). The contact's
# negative damping goes with N_i dmu/dDv: the leading axle, on the worst rail and the most unloaded, has the
# steepest (-0.109 s/m in static-load units) and the strongest slip-stick; the cleanest rail (axle 4) holds.
# The load shift loads axle 2 (the front bogie's trailing axle) 14 % above axle 1 and so cancels most of its
# cleaner rail (-0.103 s/m): the two start vibrating within tens of milliseconds, in an order the noise sets.
name: bobo_wet_rail_standard
figure: Fig. 3.6 on the Bo'Bo' of Fig. 2.3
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
