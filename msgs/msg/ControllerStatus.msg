# State of the traction controller's looping state machine (Fig. 6.17-6.18)
# and of its passive readhesion front end (Fig. 6.1, Tab. 6.1).
#
# Topic: controller/status (relative), reliable, transient local, depth 1,
# at 10 Hz or more and on every state change.

uint8 STATE_GO=0                    # active damping in its normal form
uint8 STATE_PROCEED_WITH_CAUTION=1  # vibration building up: stronger damping / filters switched
uint8 STATE_STOP=2                  # beyond the active limit: passive readhesion reduces the torque
                                    # (SCHEME_STANDARD_PI has none: its cause says the reduction is not applied)
uint8 STATE_FAULT=3                 # invalid input or lost feedback: torque ramped to zero

uint8 SCHEME_STANDARD_PI=0          # PI speed controller (Eq. 2.1)
uint8 SCHEME_MODAL_STATE=1          # modal state control (Eq. 6.1-6.21)
uint8 SCHEME_VIRTUAL_ABSORBER=2     # virtual absorber (Eq. 6.30-6.50)
uint8 SCHEME_VIRTUAL_FILTERS=3      # virtual filters + looping state machine (Sec. 6.5)
uint8 SCHEME_PASSIVE=4              # PI speed controller + passive readhesion only (Fig. 6.1, Tab. 6.1)

uint8 RECOMMENDATION_NO_ACTION=0    # Tab. 6.1: envelope decays, no action
uint8 RECOMMENDATION_ATTENTION=1    # Tab. 6.1: envelope grows slowly, watch it
uint8 RECOMMENDATION_TP_EVALUATION=2    # Tab. 6.1: evaluate the passive torque reduction T_p*
uint8 RECOMMENDATION_TR_REDUCTION=3 # Tab. 6.1: reduce the reference torque T_r

std_msgs/Header header              # stamp: simulation time of the last control step
uint64 step                         # last control step index k
uint8 state                         # one of STATE_*
uint8 scheme                        # one of SCHEME_*
string transition_cause             # why the last state change happened (human readable)
float64 sliding_factor              # kappa in [0, 1]: 0 = standard PI, 1 = active scheme (Fig. 6.7)
float64 passive_torque_reduction_nm # T_p*, torque taken off T* by passive readhesion, N*m
float64 adhesion_gradient_estimate_s_m  # estimated dmu/d(dv) from the closed-loop damping, s/m
float64 closed_loop_damping_1_s     # sigma_cl, exponential rise (+) or decay (-) of the T67 envelope, 1/s
uint8 recommendation                # one of RECOMMENDATION_*
float64 vibration_envelope_nm       # the front end's T67 envelope at the mode (|x| low-passed x pi/2), N*m
float64 tolerance_band_nm           # A_max: the envelope tolerated before passive readhesion acts (Tab. 6.1), N*m
