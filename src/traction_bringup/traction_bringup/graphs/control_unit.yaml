# The control unit against an external drive (an inverter, its gateway, a drive simulator of one's own), in
# three priorities. The controller alone in the control unit: nothing else of the graph lies on the path from
# a step's feedback to its command. The estimator (the virtual sensors, the wear estimate) in a process of its
# own below it (nice 5): its outputs feed the monitor and, rarely, the controller's wear adaptation
# (estimator/reduced_model), never a step's command; composed with the controller, its callback on the same
# feedback ran first in most steps and delayed the command by its own 0.2 ms. Diagnostics lowest (nice 10);
# the monitor reads the estimator's virtual sensors (source: virtual, set by traction run: a real drive
# publishes no plant/state). Not lockstep: the nodes follow the drive's steps; the run ends on Ctrl-C or
# --duration. The control unit asks for a 0.4 ms scheduler slice (slice_us): at a feedback's arrival it takes
# a CPU from a niced process at once instead of waiting out that one's slice (1.4 ms by default on two CPUs);
# its share of the CPU is unchanged.
schema_version: 1
name: control_unit
description: control unit (controller) | virtual sensors (estimator, niced) | diagnostics (monitor + recorder, niced more), against an external drive
processes:
  - name: control_unit
    slice_us: 400
    nodes: [controller]
  - name: virtual_sensors
    nice: 5
    nodes: [estimator]
  - name: diagnostics
    nice: 10
    executor: per_node
    nodes: [monitor, recorder]
