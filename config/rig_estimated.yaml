# Parameters of stacks/rig_estimated.yaml: the rig's sensors -> estimator -> MEM, NN ->
# supervisor + controller -> rig, real time on the wall clock at the bridge's 200 Hz.
# SI units. Sign conventions: ISO 8608 / ISO 8855 as in docs/parameters.md (roll positive
# right side down, pitch positive nose down).
rig_bridge:
  ros__parameters:
    driver: udp
    rate_hz: 200.0                 # read/write cycle (Hz): one sensor frame per cycle
    vehicle: suv_table3_2          # thesis Table 3.2: its mass sets the force limit
    udp:
      rig_host: 127.0.0.1
      rig_port: 47001
      local_host: 127.0.0.1
      local_port: 47002
      key_file: ''                 # required: --set rig_bridge.udp.key_file=KEY
    watchdog:
      period_s: 0.2                # s: stale / link / delay timeout (a loaded machine)
    servo:
      base_pressure_pa: 2.0e+6     # 20 bar, the HIS working pressure (his.hydraulics
                                   # HISParams): circuits 1/2 at base +/- dp/2, both > 0
    qos: sensor                    # the measurement stream, best effort as in real time
    applied_every: 1               # the applied post positions with every cycle: the
                                   # estimator's road input
    excitation:                    # the posts, from the moment the bridge is active
      type: sine
      mode: roll                   # left posts up, right posts down (his.rig.excitation)
      amplitude_m: 0.01            # m
      frequency_hz: 1.5            # Hz, near the body roll mode
      cycles: 12.0
estimator:
  ros__parameters:
    vehicle: suv_table3_2
    use_sim_time: false
    dt_s: 0.005                    # s, the bridge's cycle
    post_topic: /his/rig/applied_command  # the road input: the posts the bridge applied
    max_invalid_s: 0.5             # s without any valid channel -> stop publishing
    qos: sensor
    lockstep_ack: false
mem:
  ros__parameters:
    vehicle: suv_table3_2
    use_sim_time: false
    alpha_J: 20.0                  # Table 3.1 thresholds (J)
    beta_J: 1000.0
    max_age_s: 0.5
    qos: sensor
    lockstep_ack: false
nn:
  ros__parameters:
    vehicle: suv_table3_2          # the shipped model's vehicle (digest checked)
    model: ''
    interpretation: model
    combination: energy
    use_sim_time: false
    qos: sensor
    lockstep_ack: false
supervisor:
  ros__parameters:
    use_sim_time: false
    pressure_topic: /his/suspension_measurement  # the rig's circuit pressures (limit fault)
    update_on: mode_energy
    dwell_time_s: 0.5
    ratio_hysteresis: 0.1
    min_ratio: 0.3
    release_fraction: 0.5
    ramp_down_s: 0.02
    switch_time_s: 0.04
    ramp_up_s: 0.02
    input_timeout_s: 0.2           # s, wall clock
    heartbeat_timeout_s: 1.0       # s wall time without a ControllerStatus -> lost_node
    pressure_limit_pa: 6.0e+6      # 60 bar
    recovery_time_s: 1.0
    failsafe_config: passive
    required_heartbeats: ['controller']
    watchdog_s: 1.0                # s wall time without a mode sample -> stale-input fault
    publish: on_change
    keepalive_s: 0.02
    qos: sensor
    lockstep_ack: false
controller:
  ros__parameters:
    use_sim_time: false
    architecture: active_his
    gains_file: shipped
    vehicle: suv_table3_2
    eta_source: mem
    config_timeout_s: 0.2          # s, wall clock
    eta_timeout_s: 0.2
    max_age_s: 0.05                # s: a state this late gets no command (dropped_late)
    qos: sensor
    lockstep_ack: false
    status_every: 1                # a ControllerStatus per command (200 Hz at most): on a
                                   # loaded machine the chain keeps up with a few states a
                                   # second, and every 10th would miss the heartbeat
recorder:
  ros__parameters:
    use_sim_time: false
    bag_path: bags/rig_estimated
    overwrite: true
    qos: sensor
    reliable_topics: ['/his/run_status', '/diagnostics', '/his/supervisor_transition']
    topics:
      - /his/suspension_measurement=his_msgs/msg/SuspensionMeasurement
      - /his/rig/applied_command=his_msgs/msg/RigCommand
      - /his/vehicle_state=his_msgs/msg/VehicleState
      - /his/mode_energy=his_msgs/msg/ModeEnergy
      - /his/mode_ratio_nn=his_msgs/msg/ModeRatioEstimate
      - /his/circuit_config=his_msgs/msg/CircuitConfig
      - /his/servo_command=his_msgs/msg/ServoCommand
      - /his/controller_status=his_msgs/msg/ControllerStatus
      - /his/supervisor_transition=his_msgs/msg/SupervisorTransition
      - /diagnostics=diagnostic_msgs/msg/DiagnosticArray
