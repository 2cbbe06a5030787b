# Parameters of stacks/closed_loop_estimated.yaml (issue 15): config/closed_loop_demo.yaml
# with the plant in rig-like mode (sensor models on the measurements, truth on
# /his/truth/vehicle_state) and state_estimator_node between the measurements and every
# node that needs a VehicleState. One block per node, keyed by the node name; SI units.
plant:
  ros__parameters:
    vehicle: suv_table3_2          # thesis Table 3.2
    model: 10dof                   # nonlinear car with Magic Formula tyres
    scenario: brake_steer_iso_c_80kmh  # his/data/scenarios/brake_steer_iso_c_80kmh.yaml
    timing: lockstep
    dt_s: 0.001                    # 1 kHz
    duration_s: 4.0                # s
    suspension: passive_his        # the passive HIS circuits under the servo
    his_working_pressure_pa: 2.0e+6  # 20 bar (his.hydraulics HISParams default)
    actuation:
      enabled: true                # apply /his/servo_command + /his/circuit_config
      architecture: active_his     # one servo valve + directional valves
      hydraulics: auto             # his.hydraulics eq 7.15 pressure unit and valve set
      timeout_s: 0.05              # s, plant time: an older command gives zero force
      # Off here (on by default, and in closed_loop.yaml): the flow limit's load volume is the
      # servo manifold alone (pressure_unit.LOAD_CAPACITANCE, no accumulators), so over the
      # passive HIS on the class C road the strut flow (up to 6e-3 m^3/s against the rated
      # 6.7e-4) drives dp to the 60 bar relief and circuit B to -10 bar gauge, a pressure
      # no oil can have. See docs/closed-loop-demo.md, "Flow-limited servo".
      flow_limited: false
    rig_like:
      enabled: true                # measurements through the sensor models, truth apart
      truth_topic: /his/truth/vehicle_state
      sensors: default             # docs/estimation.md, "Sensor models"
      seed: 0
      dropout_rate: 0.0
    lockstep:
      participants: ['/estimator', '/mem', '/nn', '/supervisor', '/controller', '/recorder']
      min_subscribers: 1           # the recorder on /his/truth/vehicle_state
      wait_topics: ['/his/vehicle_state', '/his/mode_energy', '/his/mode_ratio_nn',
                    '/his/circuit_config', '/his/servo_command']
      start_delay_s: 0.5           # s; slack for the node -> recorder matches (transient local)
      ack_timeout_s: 10.0
estimator:
  ros__parameters:
    vehicle: suv_table3_2
    use_sim_time: true
    dt_s: 0.001                    # s, the plant's step
    road_class: C                  # ISO 8608 class of the road model (the scenario's road)
    road_speed_mps: 22.2           # m/s, 80 km/h
    max_invalid_s: 0.05            # s without any valid channel -> stop publishing
    qos: lockstep
    lockstep_ack: true
mem:
  ros__parameters:
    vehicle: suv_table3_2
    use_sim_time: true
    alpha_J: 20.0                  # Table 3.1 thresholds (J)
    beta_J: 1000.0
    max_age_s: 0.5
    qos: lockstep
    lockstep_ack: true
nn:
  ros__parameters:
    vehicle: suv_table3_2          # the shipped model's vehicle (digest checked)
    model: ''                      # '' = the shipped his/data/nn/mode_ratio_suv.npz
    interpretation: model          # the model file's own reading (docs/nn.md)
    combination: energy
    use_sim_time: true
    qos: lockstep
    lockstep_ack: true             # recorded beside the MEM (the supervisor follows the MEM)
supervisor:
  ros__parameters:
    use_sim_time: true
    pressure_topic: /his/suspension_measurement  # simulated circuit pressures (limit fault)
    update_on: mode_energy         # one update per MEM sample, at its stamp (deterministic)
    dwell_time_s: 0.5              # minimum time a configuration is held
    ratio_hysteresis: 0.1          # ratio lead a new mode needs (-)
    min_ratio: 0.3                 # ratio a mode needs to be actuated (-)
    release_fraction: 0.5          # released below 0.5 alpha (J/J)
    ramp_down_s: 0.02              # pressure ramp before a valve switch
    switch_time_s: 0.04            # directional valves (his.hydraulics.valves default)
    ramp_up_s: 0.02
    input_timeout_s: 0.05          # sim time
    heartbeat_timeout_s: 0.5
    pressure_limit_pa: 6.0e+6      # 60 bar, his.hydraulics PressureLimits.dp_max
    recovery_time_s: 1.0
    failsafe_config: passive       # servo isolated, passive HIS
    required_heartbeats: ['controller']
    watchdog_s: 0.0                # lock-step: the plant may pause; no wall-clock watchdog
    qos: lockstep
    lockstep_ack: true
controller:
  ros__parameters:
    use_sim_time: true
    architecture: active_his       # or full_active (then eta from the MEM ratios)
    gains_file: shipped            # his/data/control/gains_<architecture>_<vehicle>.npz
    vehicle: suv_table3_2
    eta_source: mem
    config_timeout_s: 0.05         # s, sim time
    eta_timeout_s: 0.05
    qos: lockstep
    lockstep_ack: true
    status_every: 10               # ControllerStatus at 100 Hz (always on a fault)
recorder:
  ros__parameters:
    use_sim_time: true
    bag_path: bags/closed_loop_estimated
    lockstep_ack_topic: /his/vehicle_state
    overwrite: true
    qos: lockstep
    topics:
      - /his/vehicle_state=his_msgs/msg/VehicleState
      - /his/truth/vehicle_state=his_msgs/msg/VehicleState
      - /his/suspension_measurement=his_msgs/msg/SuspensionMeasurement
      - /his/mode_energy=his_msgs/msg/ModeEnergy
      - /his/mode_ratio_nn=his_msgs/msg/ModeRatioEstimate
      - /his/circuit_config=his_msgs/msg/CircuitConfig
      - /his/servo_command=his_msgs/msg/ServoCommand
      - /his/controller_status=his_msgs/msg/ControllerStatus
      - /his/supervisor_transition=his_msgs/msg/SupervisorTransition
      - /his/run_status=his_msgs/msg/RunStatus
      - /diagnostics=diagnostic_msgs/msg/DiagnosticArray
