# The locomotive's traction as a whole: what one axle cannot show (seed Sec. 2.1, Eq. 2.16 with all axles).
# Published by the vehicle's drive once per control step, beside each axle's /axle<i>/ topics.
#
# Topic: vehicle/traction (relative), reliable, keep last 10000, control rate.

std_msgs/Header header                      # stamp: simulation time in lockstep mode
uint64 step                                 # control step index k of the plant sample
float64 tractive_effort_demanded_n          # sum over the axles of the torque reference T*_i i_g / r_w, N
float64 tractive_effort_applied_n           # sum over the axles of F_i = (z_d + z_i) / r_w at the rail, N
float64 tractive_effort_available_n         # sum over the axles of mu_max,i N_i (each on its rail and load), N
float64[] axle_loads_n                      # N_i, axle 1 (leading) first, N (under the axle-load shift)
float64[] axle_tractive_forces_n            # F_i, axle 1 first, N
