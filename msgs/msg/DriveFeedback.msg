# Measured drive feedback, published by the plant (or the vehicle's drive
# control) at the control rate. This is all a real traction controller sees
# of the drive-train: the encoder speed of the motor and the torque the
# converter's own torque control reports (Fig. 2.10 of the seed).
#
# Topic: drive/feedback (relative), reliable, keep last 10000, 1 kHz.

std_msgs/Header header              # stamp: simulation time in lockstep mode, wall time in real time
uint64 step                         # control step index k (0-based); the command for this step must echo it
float64 motor_speed_rad_s           # measured rotor angular speed omega_r of inertia 1 (encoder: quantised + noise), rad/s
float64 electromagnetic_torque_nm   # estimated electromagnetic torque T~e reported by the drive control, N*m at the motor shaft
