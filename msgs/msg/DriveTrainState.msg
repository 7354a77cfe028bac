# Ground truth of the simulated drive-train, published by the plant at the
# control rate. Inertia and shaft numbering follow the seed's figures
# (inertia 1 = motor rotor; see drive/info for the names of this drive).
#
# Topic: plant/state (relative), reliable, keep last 10000, 1 kHz.

uint8 ADHESION_DRY=0                # high adhesion, operating point on the rising branch
uint8 ADHESION_CURVE_I=1            # Fig. 3.2 curve (I): falling-branch gradient about -0.06 s/m
uint8 ADHESION_CURVE_II=2           # Fig. 3.2 curve (II): about -0.09 s/m
uint8 ADHESION_CURVE_III=3          # Fig. 3.2 curve (III): about -0.12 s/m
uint8 ADHESION_CUSTOM=255           # a curve from a parameter file

std_msgs/Header header              # stamp: simulation time
uint64 step                         # control step index k
float64[] inertia_speeds_rad_s      # angular speed of every inertia in seed numbering (omega_1..omega_n), rad/s
float64[] shaft_torques_nm          # torque in every stiffness, in the order of drive/info shaft_names, N*m
float64 electromagnetic_torque_nm   # actual air-gap torque T_e of the actuator, N*m
float64 hollow_shaft_torque_nm      # T45 (hollow shaft / motor-side shaft), N*m
float64 wheelset_shaft_torque_nm    # T67 (wheelset shaft between the wheels), N*m
float64 direct_wheel_slip_m_s       # slip velocity dv_d = r_w*omega_d - v_t of the direct-driven wheel, m/s
float64 indirect_wheel_slip_m_s     # slip velocity dv_i = r_w*omega_i - v_t of the indirect-driven wheel, m/s
float64 direct_adhesion_coefficient     # mu_d at the direct-driven wheel, 1
float64 indirect_adhesion_coefficient   # mu_i at the indirect-driven wheel, 1
float64 direct_adhesion_gradient_s_m    # dmu/d(dv) at the direct-driven wheel, s/m
float64 indirect_adhesion_gradient_s_m  # dmu/d(dv) at the indirect-driven wheel, s/m
float64 train_speed_m_s             # train (ground) speed v_t, m/s
uint8 adhesion_condition            # one of ADHESION_*, at the indirect-driven wheel
