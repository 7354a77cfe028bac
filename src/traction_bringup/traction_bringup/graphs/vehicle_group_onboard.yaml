# The production shape of a locomotive under group axle control (seed Sec. 2.1.1, Fig. 2.8): the drives (here
# their simulation, one process for the vehicle), one traction control unit per inverter group in its own
# process (its controller on the group's mean feedback), and diagnostics beside them at a lower priority:
# every axle's monitor on its own drive-train state and the vehicle's recorder, each on its own thread.
schema_version: 1
name: vehicle_group_onboard
description: drives | one control unit per inverter group (controller) | diagnostics (monitors + recorder, niced)
processes:
  - name: drive
    nodes: [vehicle]
  - name: control_unit
    per_group: true
    nodes: [controller]
  - name: diagnostics
    nice: 10
    executor: per_node
    nodes:
      - {node: monitor, per_axle: true, parameters: {source: plant}}
      - recorder
