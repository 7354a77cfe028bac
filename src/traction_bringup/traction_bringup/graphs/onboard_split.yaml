# A traction control unit per axle, for the multi-axle locomotive that comes next: each axle's drive
# and control unit in its own namespace, one diagnostics process for both. traction run drives one axle
# and refuses this file (it names why); it is validated like every graph file.
schema_version: 1
name: onboard_split
description: two axles - a drive and a control unit per axle, one diagnostics process (the locomotive)
processes:
  - name: drive_axle1
    nodes:
      - {node: plant, namespace: /axle1}
  - name: control_unit_axle1
    nodes:
      - {node: controller, namespace: /axle1}
      - {node: estimator, namespace: /axle1}
  - name: drive_axle2
    nodes:
      - {node: plant, namespace: /axle2}
  - name: control_unit_axle2
    nodes:
      - {node: controller, namespace: /axle2}
      - {node: estimator, namespace: /axle2}
  - name: diagnostics
    nice: 10
    nodes:
      - {node: monitor, namespace: /axle1}
      - {node: monitor, namespace: /axle2}
      - {node: recorder, namespace: ""}
