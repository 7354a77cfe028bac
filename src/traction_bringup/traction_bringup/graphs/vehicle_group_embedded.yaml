# A locomotive under group axle control (seed Sec. 2.1.1, Fig. 2.8) on one executor in the traction run process
# itself (--single-process for a scenario whose vehicle has control: group): the vehicle's drives (one plant
# node, one /clock), one controller per inverter group in /group<g> on the group's mean feedback, each axle's
# monitor in /axle<i> on its own drive-train state (no estimator: one stator voltage system for two machines
# gets no anti-vibration control), one recorder and one bag for the vehicle.
schema_version: 1
name: vehicle_group_embedded
description: a group-controlled locomotive in the traction run process, on one executor
processes:
  - name: embedded
    in_run: true
    nodes:
      - recorder
      - {node: monitor, per_axle: true, parameters: {source: plant}}
      - {node: controller, per_group: true}
      - vehicle
