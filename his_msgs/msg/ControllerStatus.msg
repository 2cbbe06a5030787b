# Status of hinf_controller_node, published once per command (and at least every status
# period). The valve supervisor treats it as the controller's heartbeat and goes fail-safe on
# a non-empty fault.

std_msgs/Header header        # stamp: node clock at publication
uint8 architecture            # ServoCommand.ACTIVE_HIS or ServoCommand.FULL_ACTIVE
string active_controller      # mode whose gain is used ('roll', ...), 'blend' (full_active), 'none'
float64[4] eta                # blend weights eta_i (-) over bounce, pitch, roll, articulation
string eta_source             # 'mem' (ModeEnergy), 'nn' (ModeRatioEstimate) or 'none'
float64 eta_age               # age of the eta source against the state stamp (s); -1 if none
uint8 config                  # CircuitConfig constant last received from the supervisor
float64 pressure_scale        # supervisor factor applied (-)
bool saturated                # the last command was clipped
uint64 saturation_count       # commands clipped so far
uint64 command_count          # commands published so far
float64 compute_time          # wall time of the last control computation (s)
float64 compute_time_p99      # 99th percentile of the last 5000 computations (s)
string gains_file             # gains file in use
string fault                  # '' when healthy, else the reason (e.g. 'non-finite command')
