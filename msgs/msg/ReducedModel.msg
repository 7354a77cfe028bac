# Reduced three-inertia model of the drive-train (Ch. 4 of the seed) and the
# wear / ageing state estimated from it. Referred to the wheelset (Fig. 4.3a):
# motor-side inertias count u^2 times, the motor torque u times.
#
# Topic: estimator/reduced_model (relative), reliable, transient local, depth 1, on change.

uint8 METHOD_FREQUENCY_RESPONSE=0   # Eq. 4.3-4.15
uint8 METHOD_MODAL_APPROXIMATION=1  # Eq. 4.30-4.35
uint8 METHOD_PARAMETER_ESTIMATION=2 # Eq. 4.41-4.56 (from identified omega2, omega3)
uint8 METHOD_NATURAL_IDENTIFICATION=3   # Sec. 4.5 / 8.1 (FFT of the motor speed)

std_msgs/Header header              # stamp: time the model was identified
uint32 revision                     # increases by one with every new model
uint8 method                        # one of METHOD_*
float64 j1_kgm2                     # J1, motor-side inertia referred to the wheelset, kg*m^2
float64 c1_nm_per_rad               # c1, stiffness between inertias 1 and 2, N*m/rad
float64 j2_kgm2                     # J2, direct-driven wheel inertia, kg*m^2
float64 c2_nm_per_rad               # c2, wheelset-shaft stiffness between inertias 2 and 3, N*m/rad
float64 j3_kgm2                     # J3, indirect-driven wheel inertia, kg*m^2
float64 gear_ratio                  # u = motor speed / wheelset speed in rigid motion, 1
float64 omega2_rad_s                # 2nd eigen angular frequency, rad/s
float64 omega3_rad_s                # 3rd eigen angular frequency, rad/s
float64 total_inertia_kgm2          # J_t = J1 + J2 + J3, kg*m^2
float64 rubber_stiffness_ratio      # c_r' estimate, 1 (1 = new)
float64 wheel_radius_ratio          # r_w' estimate, 1 (1 = new)
float64 phi33                       # fine-tuning value phi33 of the approximated mode shapes, 1
