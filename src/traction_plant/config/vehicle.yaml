# Vehicle plant node parameters (python -m traction_plant.vehicle_node --ros-args --params-file <this
# file>): a locomotive's drives; drivetrain, train.n_axles and train.locomotive_mass_kg come from the
# vehicle file. Keyed /**; read-only. Written by tools/param_files.py.
/**:
  ros__parameters:
    # wheel wear r_w' = r_w / r_w,new in [0.8, 1] (Eq. 4.37)
    wheel_radius_ratio: 1.0
    # rubber ageing c_r' = c_r / c_r,new in [1, 4] (Eq. 4.36)
    rubber_stiffness_ratio: 1.0
    # > 0 adds a tuned absorber at the indirect wheel (Fig. 6.10)
    mechanical_absorber_ratio: 0.0
    adhesion:
      # adhesion curve per segment: dry, I, II, III (Fig. 3.2) or gradient:G (falling branch with dmu/dDv = G s/m at 0.75 m/s)
      conditions: [III]
      # segment starts, s or m (see adhesion.trigger)
      starts: [0.0]
      # time or distance
      trigger: time
      # relative std of the adhesion-force noise (OU process)
      fluctuation_std: 0.0
      # correlation time of that noise, s
      fluctuation_time_constant_s: 0.05
      # falling-gradient offset, direct-driven wheel, s/m
      direct_gradient_offset_s_m: 0.0
    train:
      # m_t: whole train (Eq. 2.16)
      train_mass_kg: 1500000.0
      # train speed at t = 0, wheels rolling
      initial_speed_m_s: 5.0
    actuator:
      # torque-control bandwidth of Eq. 2.2
      bandwidth_hz: 200.0
      # damping of the second-order lag of Eq. 2.2
      damping: 0.7
      # inverter dead time t_d (multiple of dt_s / substeps)
      dead_time_s: 0.00025
    sensor:
      # encoder counts per revolution after quadrature (0: ideal)
      encoder_counts_per_rev: 8192
      # white noise on the measured motor speed
      speed_noise_std_rad_s: 0.02
      # white noise on the estimated torque T~e
      torque_noise_std_nm: 0.0
    # control period
    dt_s: 0.001
    # integrator substeps per control period
    substeps: 8
    # seed of all noise sources
    seed: 0
    # lockstep or realtime
    mode: lockstep
    # stop after this simulated time (0: run until stopped)
    duration_s: 0.0
    lockstep:
      # stop with an error when no command arrives within this time
      timeout_s: 5.0
      # stop with an error when no controller appears within this time
      start_timeout_s: 30.0
      # start when this many subscribers are on plant/state
      wait_for_state_subscribers: 0
      # wait this long once everything is matched (DDS discovery settles)
      start_delay_s: 0.3
      # start no earlier than this after the node came up: the domain's other /clock publishers are discovered (about 0.6 s after a participant appears on a quiet machine, over 1.5 s beside a real-time run)
      discovery_settle_s: 3.0
      # matched subscribers to wait for on /clock, drive/feedback, vehicle/speed, plant/state
      min_subscribers: [0, 1, 0, 0]
    watchdog:
      # real time: commands older than this trip the watchdog
      timeout_s: 0.01
      # real time: torque ramp to zero after a watchdog trip
      ramp_nm_per_s: 50000.0
      # real time: no command this long after the first period, or after a command publisher matched if later, is a fault (no command source)
      start_grace_s: 3.0
    # vehicle file: a name of traction_plant/data/vehicles or a path
    vehicle: bobo_eurosprinter
    rail:
      # how much less steep each following axle's falling-branch gradient is at 0.75 m/s, s/m (0: one rail)
      gradient_improvement_s_m_per_axle: 0.02
      # a set rail under given axles, AXLE=CONDITION, comma-separated (3=II, 4=gradient:-0.05; axle 2 or later): instead of the improvement per axle
      axle_conditions: ''
    # whether the axle loads follow the quasi-static axle-load shift (plant README)
    load_shift: true
