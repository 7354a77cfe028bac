# A locomotive on one executor in the traction run process itself (what --single-process runs for a
# scenario with a vehicle): the vehicle's drives (one plant node for every axle, one /clock), each axle's
# control unit and monitor in /axle<i>, one recorder and one bag for the vehicle.
schema_version: 1
name: vehicle_embedded
description: a locomotive in the traction run process, on one executor (--single-process with a vehicle)
processes:
  - name: embedded
    in_run: true
    nodes:
      - recorder
      - {node: monitor, per_axle: true}
      - {node: estimator, per_axle: true}
      - {node: controller, per_axle: true}
      - vehicle
