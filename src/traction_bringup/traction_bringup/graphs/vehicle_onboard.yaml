# The production shape of a locomotive with individual axle control (seed Sec. 2.1.1, Fig. 2.3): the
# drives (here their simulation, one process for the vehicle), one traction control unit per axle in its
# own process (the controller first, as in onboard), and diagnostics beside them at a lower priority: every
# axle's monitor and the vehicle's recorder, each on its own executor thread.
schema_version: 1
name: vehicle_onboard
description: drives | one control unit per axle (controller + estimator) | diagnostics (monitors + recorder, niced)
processes:
  - name: drive
    nodes: [vehicle]
  - name: control_unit
    per_axle: true
    nodes: [controller, estimator]
  - name: diagnostics
    nice: 10
    executor: per_node
    nodes:
      - {node: monitor, per_axle: true}
      - recorder
