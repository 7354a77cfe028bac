# One OS process per node, DDS between all of them (what --processes runs): the integration tests'
# shape. It does not hold 1 kHz in real time on a 2-core machine (five interpreters).
schema_version: 1
name: one_per_node
description: one OS process per node (--processes)
processes:
  - name: recorder
    nodes: [recorder]
  - name: monitor
    nodes: [monitor]
  - name: estimator
    nodes: [estimator]
  - name: controller
    nodes: [controller]
  - name: plant
    nodes: [plant]
