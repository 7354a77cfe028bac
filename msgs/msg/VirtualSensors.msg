# Virtual sensors of the modal estimator (Ch. 5 of the seed): the states of
# the reduced three-inertia model estimated from motor speed and T~e alone,
# de-scaled to their drive-train positions (Eq. 5.38, Fig. 8.2).
#
# Topic: estimator/virtual_sensors (relative), reliable, keep last 10000, 1 kHz.

uint8 STATUS_OK=0                   # estimate follows the drive
uint8 STATUS_CONVERGING=1           # observer was (re)started within the last settling time
uint8 STATUS_INPUT_REJECTED=2       # this step's feedback was invalid (NaN, out of order): predicted without it

std_msgs/Header header              # stamp: stamp of the drive/feedback sample that produced this estimate
uint64 step                         # control step index k of that sample
uint8 status                        # one of STATUS_*
uint32 model_revision               # revision of the reduced model the observer runs on
float64 motor_speed_rad_s           # omega~1, estimated motor speed, rad/s (motor side)
float64 direct_wheel_speed_rad_s    # omega~2 = omega6, estimated direct-driven wheel speed, rad/s (wheelset)
float64 indirect_wheel_speed_rad_s  # omega~3 = omega7, estimated indirect-driven wheel speed, rad/s (wheelset)
float64 hollow_shaft_torque_nm      # T~12 = T45 estimate, N*m (wheelset side)
float64 wheelset_shaft_torque_nm    # T~23 = T67 estimate, N*m (wheelset side)
float64 adhesion_torque_nm          # z~1 + z~2, estimated total adhesion torque of both wheels, N*m (wheelset)
