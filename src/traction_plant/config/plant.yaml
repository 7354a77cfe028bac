# Plant node parameters (python -m traction_plant.node --ros-args --params-file plant.yaml).
# Every key is validated by traction_plant.config.plant_config_from_parameters.
/**:
  ros__parameters:
    drivetrain: branched            # branched | unbranched_rubber | unbranched_curved_tooth | axle_hung | path.yaml
    wheel_radius_ratio: 1.0         # r_w' (Eq. 4.37), 0.8..1
    rubber_stiffness_ratio: 1.0     # c_r' (Eq. 4.36), 1..4
    mechanical_absorber_ratio: 0.0  # > 0: absorber inertia / indirect wheel inertia (Fig. 6.10)
    adhesion:
      conditions: ["III"]           # dry | I | II | III, one per segment (Fig. 3.2)
      starts: [0.0]                 # segment starts, s or m (trigger)
      trigger: time                 # time | distance
      fluctuation_std: 0.0          # relative noise on the adhesion force
      fluctuation_time_constant_s: 0.05   # correlation time of that noise (OU process)
      direct_gradient_offset_s_m: 0.0   # direct-driven wheel: falling gradient offset
    train:
      locomotive_mass_kg: 86000.0
      train_mass_kg: 1500000.0
      n_axles: 4
      initial_speed_m_s: 5.0
    actuator:
      bandwidth_hz: 200.0           # Eq. 2.2
      damping: 0.7
      dead_time_s: 0.00025
      torque_limit_nm: 10000.0
    sensor:
      encoder_counts_per_rev: 8192
      speed_noise_std_rad_s: 0.02
      torque_noise_std_nm: 0.0
    dt_s: 0.001                     # control period
    substeps: 8
    seed: 0
    mode: lockstep                  # lockstep | realtime
    duration_s: 20.0                # s of simulated time, then the run ends (0: run until stopped; slip-stick on
                                    # curve III grows a bag by about 0.4 MB/s)
    lockstep:
      timeout_s: 5.0
      start_timeout_s: 30.0
      wait_for_state_subscribers: 0
      start_delay_s: 0.3          # settle time after all endpoints are matched
      discovery_settle_s: 3.0     # no start earlier after the node came up: other /clock publishers discovered
      min_subscribers: [0, 1, 0, 0]   # matched readers on /clock, drive/feedback, vehicle/speed, plant/state
    watchdog:
      timeout_s: 0.01
      ramp_nm_per_s: 50000.0
      start_grace_s: 3.0          # no command this long after the first period (or a publisher match): a fault
