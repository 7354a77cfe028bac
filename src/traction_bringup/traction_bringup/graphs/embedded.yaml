# Every node on one executor in the traction run process itself (what --single-process runs): the
# fastest lockstep shape on this machine, a test bench's and a laptop's, not a vehicle's.
schema_version: 1
name: embedded
description: every node in the traction run process, on one executor (--single-process)
processes:
  - name: embedded
    in_run: true
    nodes: [recorder, monitor, estimator, controller, plant]
