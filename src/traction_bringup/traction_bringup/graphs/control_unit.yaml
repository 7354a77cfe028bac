# The control unit against an external drive (an inverter, its gateway, a drive simulator of one's own): the
# onboard shape without its drive process. The control unit (the controller first, as in onboard) and
# diagnostics beside it at a lower priority; the monitor reads the estimator's virtual sensors
# (source: virtual, set by traction run: a real drive publishes no plant/state). Not lockstep: the nodes
# follow the drive's steps; the run ends on Ctrl-C or --duration.
schema_version: 1
name: control_unit
description: control unit (controller + estimator) | diagnostics (monitor + recorder, niced), against an external drive
processes:
  - name: control_unit
    nodes: [controller, estimator]
  - name: diagnostics
    nice: 10
    executor: per_node
    nodes: [monitor, recorder]
