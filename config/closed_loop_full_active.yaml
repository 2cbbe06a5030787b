# Parameters of the full-active closed-loop stack (stacks/closed_loop_full_active.yaml): the
# Chapter 5 study's four ideal force actuators (one per corner) under the soft-switched
# H-infinity state feedback K = sum_i eta_i K_i (eq 5.1), eta = the MEM ratios of bounce,
# pitch, roll and articulation renormalised to sum 1. One block per node, keyed by the node
# name the stack gives it; SI units in the names (_s, _m, _J, _pa) or comments.
# Lock-step: the plant waits for the StepAck of mem, supervisor, controller and recorder each
# sample, and for the ServoCommand and CircuitConfig of that sample; command k uses state k
# and the MEM ratios of sample k-1, and the plant applies its forces over the step from
# sample k to k+1 (his.hydraulics.actuator full_active: f_act = force).
# The valve supervisor runs (the plant's lock-step waits for its CircuitConfig, and it is
# recorded) but the controller ignores it (use_supervisor: false): Ch 5's blend has no
# directional valves to sequence, and the supervisor's energy gate (passive in VIBRATION)
# and 40 ms switching pauses are features of the single-servo active HIS.
plant:
  ros__parameters:
    vehicle: suv_table3_2          # thesis Table 3.2
    model: 10dof                   # nonlinear car with Magic Formula tyres
    scenario: brake_steer_80kmh    # his/data/scenarios/brake_steer_80kmh.yaml
    timing: lockstep
    dt_s: 0.001                    # 1 kHz
    duration_s: 4.0                # s
    suspension: spring_damper      # car springs/dampers under the servo (or passive_his)
    actuation:
      enabled: true                # apply /his/servo_command + /his/circuit_config
      architecture: full_active    # four ideal force actuators, f_act = ServoCommand.force
      hydraulics: auto             # unused by full_active
      timeout_s: 0.05              # s, plant time: an older command gives zero force
      flow_limited: true           # unused by full_active
    lockstep:
      participants: ['/mem', '/supervisor', '/controller', '/recorder']
      min_subscribers: 3           # mem + controller + recorder on /his/vehicle_state
      wait_topics: ['/his/mode_energy', '/his/circuit_config', '/his/servo_command']
      start_delay_s: 0.5           # s; slack for the node -> recorder matches (transient local)
      ack_timeout_s: 10.0
mem:
  ros__parameters:
    vehicle: suv_table3_2
    use_sim_time: true
    alpha_J: 20.0                  # Table 3.1 thresholds (J)
    beta_J: 1000.0
    max_age_s: 0.5
    qos: lockstep
    lockstep_ack: true
supervisor:
  ros__parameters:
    use_sim_time: true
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
    architecture: full_active      # eq 5.1 blend, eta from the MEM ratios
    gains_file: shipped            # his/data/control/gains_<architecture>_<vehicle>.npz
    vehicle: suv_table3_2
    eta_source: mem                # ModeEnergy.ratio of sample k-1 (lock-step)
    use_supervisor: false          # no pressure_scale / switching pauses (see the top)
    config_timeout_s: 0.05         # s, sim time
    eta_timeout_s: 0.05
    qos: lockstep
    lockstep_ack: true
    status_every: 10               # ControllerStatus at 100 Hz (always on a fault)
recorder:
  ros__parameters:
    use_sim_time: true
    bag_path: bags/closed_loop_full_active
    lockstep_ack_topic: /his/vehicle_state
    overwrite: true
    qos: lockstep
    topics:
      - /his/vehicle_state=his_msgs/msg/VehicleState
      - /his/suspension_measurement=his_msgs/msg/SuspensionMeasurement
      - /his/mode_energy=his_msgs/msg/ModeEnergy
      - /his/circuit_config=his_msgs/msg/CircuitConfig
      - /his/servo_command=his_msgs/msg/ServoCommand
      - /his/controller_status=his_msgs/msg/ControllerStatus
      - /his/supervisor_transition=his_msgs/msg/SupervisorTransition
      - /his/run_status=his_msgs/msg/RunStatus
      - /diagnostics=diagnostic_msgs/msg/DiagnosticArray
