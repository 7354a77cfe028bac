# Virtual sensors of the modal estimator (Ch. 5 of the seed): the states of
# the reduced three-inertia model estimated from motor speed and T~e alone.
#
# Topic: estimator/virtual_sensors (relative), reliable, keep last 10000, 1 kHz.

std_msgs/Header header              # stamp: stamp of the drive/feedback sample that produced this estimate
uint64 step                         # control step index k of that sample
float64 motor_speed_rad_s           # omega~1, estimated motor speed, rad/s (motor side)
float64 direct_wheel_speed_rad_s    # omega~2, estimated direct-driven wheel speed referred to the motor, rad/s
float64 indirect_wheel_speed_rad_s  # omega~3, estimated indirect-driven wheel speed referred to the motor, rad/s
float64 hollow_shaft_torque_nm      # T~12 = T45 estimate, N*m referred to the wheelset
float64 wheelset_shaft_torque_nm    # T~23 = T67 estimate, N*m referred to the wheelset
float64 adhesion_torque_nm          # z~1 + z~2, estimated total adhesion torque, N*m referred to the wheelset
