# bobo_wet_rail_standard with every axle's virtual absorber (Sec. 6.4, Fig. 6.21) and passive readhesion
# standing by (tolerance band 18 kN*m, as in fig6_21): no axle's slip-stick may grow past half of the
# standard PI's peak, and the locomotive should deliver more tractive effort over the run than with the
# PI and passive readhesion alone (bobo_wet_rail_passive), which takes torque off to stop the vibrations.
name: bobo_wet_rail_virtual_absorber
figure: Fig. 6.21 on the Bo'Bo' of Fig. 2.3
description: Bo'Bo' on wet rail (curve III leading, cleaner behind), virtual absorber + passive per axle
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
  scheme: virtual_absorber
  max_amplitude_nm: 18000.0
duration_s: 3.0
seed: 0
