# Parameters of the estimator node (python -m traction_estimator.node --ros-args --params-file estimator.yaml).
# Every parameter is listed in traction_estimator/README.md.
/**:
  ros__parameters:
    drivetrain: branched
    design_stage_file: ""
    dt_s: 0.001
    initial_omega2_rad_s: 0.0
    initial_omega3_rad_s: 0.0
    observer.zeta: 0.2
    observer.frequency_scale: 1.0
    observer.rigid_pole_rad_s: 60.0
    observer.disturbance_pole_rad_s: 40.0
    identification.window_s: 16.0
    identification.interval_s: 0.0
    identification.vibration_threshold_nm: 20000.0
    identification.band_hz: [8.0, 150.0]
    identification.min_snr: 3.0
    identification.smoothing_hz: 2.0
    identification.events: 1
    identification.calibration: ""
    diagnostics_period_s: 1.0
