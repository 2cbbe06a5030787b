# Parameters of the real-time closed-loop stack (stacks/closed_loop_realtime.yaml): the nodes
# of config/closed_loop.yaml on the wall clock instead of in lock-step. SI units.
# - plant: timing realtime; realtime.start 'wait' (the default 'auto' waits too, the run is
#   bounded): sample 0 is published only once mem, controller and recorder subscribe to
#   /his/vehicle_state and the wait_topics have a publisher and a subscriber (then
#   start_delay_s), so a node that starts after the plant does not miss the beginning.
#   It counts samples published more than realtime.max_lag_s late as overruns on
#   /diagnostics; a ServoCommand older than actuation.timeout_s commands zero
#   (actuation_stale on /diagnostics).
# - every data topic best effort (qos: sensor, his_ros.qos.SENSOR); no StepAck, no /clock,
#   use_sim_time false (stamps: the plant's wall-clock start + sample time).
# - every node SCHED_FIFO (sched_priority; the recorder one below the loop), so other
#   processes on the machine do not preempt the loop; without CAP_SYS_NICE or an rtprio
#   limit each node logs a warning and runs under normal scheduling.
# - the loop nodes hold a PM QoS CPU latency request of 0 us (cpu_dma_latency_us): idle
#   CPUs poll instead of sleeping, so a 1 kHz callback starts with warm caches (on this
#   2-vCPU VM it halves the nodes' p99 callback time; docs/controller-nodes.md). Costs
#   idle power; without write access to /dev/cpu_dma_latency each node logs a warning.
# Not deterministic: which samples each node drops depends on the machine's load.
plant:
  ros__parameters:
    sched_priority: 50             # SCHED_FIFO (his_ros.runner); refused -> warning, normal
    cpu_dma_latency_us: 0          # PM QoS request held while running; refused -> warning
    vehicle: suv_table3_2          # thesis Table 3.2
    model: 10dof                   # nonlinear car with Magic Formula tyres
    scenario: brake_steer_80kmh    # his/data/scenarios/brake_steer_80kmh.yaml
    timing: realtime
    dt_s: 0.001                    # 1 kHz
    duration_s: 4.0                # s
    suspension: spring_damper
    actuation:
      enabled: true
      architecture: active_his
      hydraulics: auto
      timeout_s: 0.05              # s: an older command gives zero force (counted)
      flow_limited: true           # servo at its rated flow (derivatives_with_flow)
    realtime:
      start: wait                  # same start condition as lock-step (lockstep.* below)
      max_lag_s: 0.05              # s: later than this = an overrun
    lockstep:                      # the start condition only (no StepAck in real time)
      participants: ['']
      min_subscribers: 3           # mem + controller + recorder on /his/vehicle_state
      wait_topics: ['/his/mode_energy', '/his/circuit_config', '/his/servo_command']
      # s; slack for the matches the plant cannot observe (mem, supervisor, controller ->
      # recorder: best-effort volatile readers lose what precedes their match). Covers one
      # Fast DDS participant re-announcement period (3 s) when the first announcements of a
      # pair were lost on a loaded machine (seen: no mem -> recorder match for 3.8 s).
      start_delay_s: 3.0
      start_timeout_s: 60.0
mem:
  ros__parameters:
    sched_priority: 50             # SCHED_FIFO, as the plant
    cpu_dma_latency_us: 0          # PM QoS, as the plant
    vehicle: suv_table3_2
    use_sim_time: false
    alpha_J: 20.0                  # Table 3.1 thresholds (J)
    beta_J: 1000.0
    max_age_s: 0.5
    decimation: 10                 # mode path at 100 Hz (every 10th state): docs/realtime.md
    qos: sensor
    lockstep_ack: false
supervisor:
  ros__parameters:
    sched_priority: 50             # SCHED_FIFO, as the plant
    cpu_dma_latency_us: 0          # PM QoS, as the plant
    use_sim_time: false
    update_on: mode_energy
    dwell_time_s: 0.5
    ratio_hysteresis: 0.1
    min_ratio: 0.3
    release_fraction: 0.5
    ramp_down_s: 0.02
    switch_time_s: 0.04
    ramp_up_s: 0.02
    input_timeout_s: 0.2           # s, wall clock (a loaded machine delays samples)
    heartbeat_timeout_s: 0.5
    pressure_limit_pa: 6.0e+6      # 60 bar
    recovery_time_s: 1.0
    failsafe_config: passive
    required_heartbeats: ['controller']
    watchdog_s: 1.0                # s wall time without a mode sample -> stale-input fault
    publish: on_change             # CircuitConfig on a change of the valve command ...
    keepalive_s: 0.02              # ... and at least every 20 ms (< controller config_timeout_s)
    qos: sensor
    lockstep_ack: false
controller:
  ros__parameters:
    sched_priority: 50             # SCHED_FIFO, as the plant
    cpu_dma_latency_us: 0          # PM QoS, as the plant
    use_sim_time: false
    architecture: active_his
    gains_file: shipped
    vehicle: suv_table3_2
    eta_source: mem
    config_timeout_s: 0.2          # s, wall clock
    eta_timeout_s: 0.2
    max_age_s: 0.02                # s: a state this late gets no command (counted dropped_late)
    qos: sensor
    lockstep_ack: false
    status_every: 10
recorder:
  ros__parameters:
    sched_priority: 40             # SCHED_FIFO below the loop: keeps up with best effort
    use_sim_time: false
    bag_path: bags/closed_loop_realtime
    overwrite: true
    qos: sensor
    # reliable readers for how the run ends: a recorder starved on a loaded machine drops
    # best-effort 1 kHz data, never the final RunStatus or the last diagnostics
    reliable_topics: ['/his/run_status', '/diagnostics', '/his/supervisor_transition']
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
