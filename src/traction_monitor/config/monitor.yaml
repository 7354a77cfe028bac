# Monitor node parameters (python -m traction_monitor.node --ros-args --params-file monitor.yaml).
# Keyed /** so that it applies under any namespace; read-only. Written by tools/param_files.py.
/**:
  ros__parameters:
    # where the shaft torques come from: plant (plant/state) or virtual (estimator/virtual_sensors)
    source: plant
    # source virtual: also read plant/state for a simulation's slip and gradient labels (false on a vehicle)
    simulation_labels: false
    # the axle's name in the damage state file and hardware_id ('' = from the namespace: /axle2 -> axle2)
    axle: ''
    # JSON file the run's Miner damage is added to, per axle, across runs ('' = none)
    damage_state_file: ''
    # period of the histograms and /diagnostics, s
    publish_period_s: 1.0
    # T67 envelope that starts a vibration event, N*m
    event_threshold_nm: 10000.0
    # normalisation of the load spectrum's amplitude axis, N*m (0 = the largest event)
    reference_max_nm: 0.0
    # no input for this long is reported (WARN), s
    stale_after_s: 2.0
    # test option: sleep this long in every input callback (a slowed diagnostics process), s; 0 on a vehicle
    test_callback_delay_s: 0.0
