# The production shape of one axle: the drive (the inverter, here its simulation), the traction control
# unit (the estimator and the controller composed on one executor: the control loop crosses one process
# boundary each way), and diagnostics beside them at a lower priority (nice 10), which must never stall
# the loop: the recorder and the monitor catch up from their deep reader queues, each on its own executor
# thread (a slow monitor must not hold up the lossless recorder, whose full queue would block the writers).
schema_version: 1
name: onboard
description: drive | control unit (estimator + controller) | diagnostics (monitor + recorder, niced)
processes:
  - name: drive
    nodes: [plant]
  - name: control_unit
    nodes: [estimator, controller]
  - name: diagnostics
    nice: 10
    executor: per_node
    nodes: [monitor, recorder]
