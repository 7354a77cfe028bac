# Static description of the simulated drive-train, so that the arrays of
# plant/state can be read without the parameter file.
#
# Topic: drive/info (relative), reliable, transient local, depth 1, on change.

std_msgs/Header header              # stamp: time the description was (re)published
string drivetrain                   # drive-train name, e.g. "branched" or a parameter-file path
string[] inertia_names              # names of the inertias, in seed numbering ("1 motor", ...)
string[] shaft_names                # stiffness names "i-j" with the seed's inertia numbers, e.g. "6-7"
float64 wheel_radius_m              # current wheel radius r_w, m
float64 wheel_radius_ratio          # r_w' = r_w / r_w,new, 1
float64 rubber_stiffness_ratio      # c_r' = c_r / c_r,new, 1
float64 gear_ratio                  # motor speed / wheelset speed, 1
float64 control_period_s            # control period T_s, s
