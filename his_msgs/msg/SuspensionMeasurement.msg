# The rig / vehicle sensor set of thesis sections 6.3.4 and 7.3.5.
# Axes and signs: ISO 8855 (x forward, y left, z up); roll positive = left side up,
# pitch positive = nose down; wheel order 1 = FL, 2 = FR, 3 = RL, 4 = RR (see VehicleState.msg).
# Every channel has a validity flag; a consumer must ignore a channel whose flag is false
# (its value is then unspecified and may be NaN).
# Accelerations are kinematic: gravity removed, 0 at rest on level ground (a rig driver whose
# accelerometers read specific force must subtract g before publishing).

std_msgs/Header header        # stamp: sample time; frame_id: vehicle frame
string source_id              # producer: '7dof', '10dof', 'rig:<name>', 'replay', ...
uint64 sample_index           # producer's 0-based sample counter

# LVDT suspension deflections s_i = z_body_corner_i - z_u_i (m), 0 at static equilibrium,
# positive = extension (body corner moves away from the wheel).
float64[4] deflection
bool[4] deflection_valid

# Accelerations of the sprung-mass CG (m/s^2)
float64 accel_vertical        # + up
float64 accel_lateral         # + left
float64 accel_longitudinal    # + forward
bool accel_vertical_valid
bool accel_lateral_valid
bool accel_longitudinal_valid

# Vertical wheel-hub accelerations, wheels 1..4 (m/s^2, + up)
float64[4] hub_accel
bool[4] hub_accel_valid

# HIS circuit pressures, circuits 1..2 (Pa, gauge: 0 = atmospheric)
float64[2] circuit_pressure
bool[2] circuit_pressure_valid

# Body angular rates from rate gyros (rad/s, ISO 8855 signs as above)
float64 roll_rate
float64 pitch_rate
bool roll_rate_valid
bool pitch_rate_valid
