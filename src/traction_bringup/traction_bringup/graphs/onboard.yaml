# The production shape of one axle: the drive (the inverter, here its simulation), the traction control
# unit (the controller and the estimator composed on one executor: the control loop crosses one process
# boundary each way; the controller first, so that its reader of drive/feedback is served before the
# estimator's and the command goes out first - 71-81 % of the steps answered within 2 ms against 66-70 %
# the other way round, two 20 s real-time runs each), and diagnostics beside them at a lower priority
# (nice 10), which must never stall the loop: the recorder and the monitor catch up from their deep reader
# queues, each on its own executor thread (a slow monitor must not hold up the lossless recorder, whose full
# queue would block the writers).
schema_version: 1
name: onboard
description: drive | control unit (controller + estimator) | diagnostics (monitor + recorder, niced)
processes:
  - name: drive
    nodes: [plant]
  - name: control_unit
    nodes: [controller, estimator]
  - name: diagnostics
    nice: 10
    executor: per_node
    nodes: [monitor, recorder]
