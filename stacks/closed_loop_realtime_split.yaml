# The active-HIS closed loop of stacks/closed_loop.yaml on the wall clock: plant (timing
# realtime, actuation enabled) -> MEM -> valve supervisor + H-infinity controller -> plant,
# plus the recorder, each a separate process, best-effort (sensor) QoS on the data topics.
# The layout before issue 14's container (stacks/closed_loop_realtime.yaml puts the control
# chain in one, stacks/closed_loop_realtime_composed.yaml all five nodes);
# bench/bench_cpu_budget.py --layouts measures all three in one run.
# Parameters: config/closed_loop_realtime.yaml. The plant starts first but publishes sample 0
# only once the other nodes subscribe (realtime.start), so the bag holds the run from t = 0.
# tests/integration/closed_loop/test_realtime_stack.py runs it.
name: closed_loop_realtime_split
parameters: ../config/closed_loop_realtime.yaml
nodes:
  - name: plant
    package: his_plant_node
    executable: plant_node
    ends_stack: true
  - name: mem
    package: his_mem_node
    executable: mem_node
  - name: supervisor
    package: his_controller_node
    executable: valve_supervisor_node
  - name: controller
    package: his_controller_node
    executable: hinf_controller_node
  - name: recorder
    package: his_ros
    executable: recorder
    stop_timeout_s: 15.0
