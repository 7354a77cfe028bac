# Controller node parameters (python -m traction_controller.node --ros-args --params-file <this file>).
# Keyed /** so that it applies under any namespace (-r __ns:=/axle1). [run time]: settable while the
# node runs (ros2 param set, bumpless); the others are read-only. Written by tools/param_files.py.
/**:
  ros__parameters:
    # control scheme: standard, standard_pi, passive, modal_state, virtual_absorber, virtual_filters (standard_pi = standard) [run time]
    scheme: standard_pi
    # drive-train series of the design stage (front-end mapping, modal-state tuning)
    drivetrain: branched
    # modal_state: time the sliding factor kappa leaves 0 (standard controller before), s [run time]
    kappa_start_s: 0.0
    # modal_state: kappa ramp 0 -> 1 (0 = hard switching, Fig. 6.8), s [run time]
    kappa_ramp_s: 0.0
    # modal_state, virtual_absorber: passive readhesion beyond the active limit (Fig. 6.9) [run time]
    passive_coupling: true
    # passive readhesion: tolerance band of the T67 envelope (T_p* > 0 above it), N*m [run time]
    max_amplitude_nm: 30000.0
    # PI gain K_p (Eq. 2.1), N*m*s/rad [run time]
    kp_nms_per_rad: 2000.0
    # PI reset time T_N (Eq. 2.1), s [run time]
    tn_s: 0.05
    # none | classic | modified (Fig. 6.6) [run time]
    anti_windup: modified
    # pole of the modified windup prevention, 1/s [run time]
    delta1_1_s: 20.0
    # reference-torque limit, N*m
    torque_limit_nm: 10000.0
    # control period, s
    dt_s: 0.001
    slip_reference:
      # breakpoints of the demanded slip, s [run time]
      times_s: [0.0, 0.4]
      # demanded slip at the breakpoints, m/s [run time]
      slips_m_s: [0.0, 0.75]
    traction_demand:
      # breakpoints of the driver's traction demand, s [run time]
      times_s: [0.0]
      # the driver's traction demand at the breakpoints: the fraction of torque_limit_nm the controller may command (1 = the full limit) [run time]
      fractions: [1.0]
    # motor/wheel speed ratio until drive/info arrives (then the drive's)
    gear_ratio: 4.0
    # wheel radius until drive/info arrives (then the drive's), m
    wheel_radius_m: 0.575
    # period of controller/status, s
    status_period_s: 0.1
    # same_step: each feedback waits (at most until the next one) for the vehicle/speed of its step (lockstep determinism); latest: answered at once with the latest ground speed (a drive whose vehicle/speed comes at a lower rate or unsynchronised: no added latency)
    speed_join: same_step
    # FAULT when drive/feedback stops for this long while active (wall clock, after the first sample), s; 0 = off (traction run: the simulated drive's lockstep owns the timing)
    feedback_timeout_s: 0.5
    # in real time against a drive that stamps drive/feedback with its wall clock: a sample older than this when it is read goes unanswered (a backlog, as the samples a late-matched reader is repaired at start-up); stamps more than an hour off this machine's clock are another time base and never checked, s; 0 = off (lockstep, replay: the drive owns the timing; traction run against an external drive sets 0.05)
    max_feedback_age_s: 0.0
