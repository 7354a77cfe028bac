# bobo_wet_rail_standard with the standard PI and passive readhesion on every axle (the state of the art,
# tolerance band 18 kN*m as in fig6_9_passive_only): the baseline bobo_wet_rail_virtual_absorber's tractive
# effort is compared with.
name: bobo_wet_rail_passive
figure: Fig. 6.9 (baseline) on the Bo'Bo' of Fig. 2.3
description: Bo'Bo' on wet rail (curve III leading, cleaner behind), standard PI + passive per axle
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
  scheme: passive
  max_amplitude_nm: 18000.0
duration_s: 3.0
seed: 0
