# Reference torque from the traction controller to the drive's torque
# control (actuator input T* of Eq. 2.2).
#
# Topic: drive/torque_command (relative), reliable, keep last 10000, 1 kHz.
# In lockstep mode the plant applies a command only if its step equals the
# step of the feedback it answers.

std_msgs/Header header              # stamp: the stamp of the drive/feedback message this command answers
uint64 step                         # control step index k this command is for
float64 torque_reference_nm         # reference electromagnetic torque T*, N*m at the motor shaft
bool saturated                      # true when T* was clipped at the torque limit (anti-windup active)
