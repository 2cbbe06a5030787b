# Body-wheel state of the vehicle in the 7-DOF coordinates of thesis eqs 3.4-3.8,
# plus the road input under each wheel and, where the producing model has them,
# the planar (handling) states of the 10-DOF car.
#
# Axes (ISO 8855 vehicle axes, right-handed): x forward, y to the left, z up.
# Origin: sprung-mass centre of gravity at static equilibrium. All displacements are
# measured from static equilibrium on a level road.
# Sign conventions:
#   roll  phi   : right-hand rotation about +x; positive = left side up, right side down.
#   pitch theta : right-hand rotation about +y; positive = nose DOWN (front lower, rear higher).
#                 NOTE: thesis eq 3.4 uses the opposite pitch sign (front up positive):
#                 theta_thesis = -theta.
#   vertical z  : positive up.
# Wheel (corner) order, used by every per-wheel array in his_msgs:
#   1 = front left (FL), 2 = front right (FR), 3 = rear left (RL), 4 = rear right (RR).

std_msgs/Header header        # stamp: sample time (sim time in lock-step); frame_id: vehicle frame, e.g. 'base_link'
string model_id               # model that produced the state: '7dof', '10dof', 'rig', 'replay', ...
uint64 sample_index           # producer's 0-based sample counter; a gap means samples were lost

# 7-DOF body-wheel displacements [z_s (m), theta (rad), phi (rad), z_u1, z_u2, z_u3, z_u4 (m)]
float64[7] q
# their rates [m/s, rad/s, rad/s, m/s, m/s, m/s, m/s]
float64[7] q_dot
# road elevation under wheels 1..4 (m, +z up, from the level-road reference)
float64[4] z_g
# road elevation rates (m/s)
float64[4] z_g_dot

# Planar states, valid only when has_planar is true (10-DOF car, rig with IMU); else all 0.
bool has_planar
float64 v_x                   # longitudinal velocity of the CG in the vehicle frame (m/s)
float64 v_y                   # lateral velocity of the CG in the vehicle frame (m/s, + left)
float64 yaw_rate              # r, right-hand about +z (rad/s, + counter-clockwise seen from above)
float64 a_x                   # longitudinal acceleration of the CG (m/s^2)
float64 a_y                   # lateral acceleration of the CG (m/s^2, + left)
float64 steer_angle           # road-wheel steer angle of the front wheels (rad, + left turn)
float64[4] tyre_normal_load   # F_z per wheel 1..4 (N, + compressive; <= 0 means lift-off)
