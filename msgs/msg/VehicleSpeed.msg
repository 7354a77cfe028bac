# Ground speed of the vehicle (train speed v_t, Eq. 2.16), as a radar or a
# non-driven axle would measure it. Never derived from the driven wheels.
#
# Topic: vehicle/speed (relative), reliable, keep last 10000, control rate or lower.

std_msgs/Header header              # stamp: simulation time in lockstep mode
uint64 step                         # control step index k of the plant sample
float64 speed_m_s                   # train (ground) speed v_t, m/s, positive forward
float64 acceleration_m_s2           # train acceleration dv_t/dt, m/s^2
