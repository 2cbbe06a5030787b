# The active-HIS closed loop of stacks/closed_loop.yaml on the wall clock: plant (timing
# realtime, actuation enabled) -> MEM -> valve supervisor + H-infinity controller -> plant,
# plus the recorder, best-effort (sensor) QoS on the data topics. All five nodes share one
# process (container: loop, his_ros/container): one executor, in-process delivery between
# them, DDS to every other process; the whole loop then runs on one core
# (docs/realtime.md compares the three layouts: stacks/closed_loop_realtime.yaml,
# stacks/closed_loop_realtime_split.yaml).
# Parameters: config/closed_loop_realtime.yaml. The plant starts first but publishes sample 0
# only once the other nodes subscribe (realtime.start), so the bag holds the run from t = 0.
# tests/integration/closed_loop/test_realtime_stack.py runs it.
name: closed_loop_realtime_composed
parameters: ../config/closed_loop_realtime.yaml
nodes:
  - name: plant
    container: loop
    package: his_plant_node
    executable: plant_node
    ends_stack: true
  - name: mem
    container: loop
    package: his_mem_node
    executable: mem_node
  - name: supervisor
    container: loop
    package: his_controller_node
    executable: valve_supervisor_node
  - name: controller
    container: loop
    package: his_controller_node
    executable: hinf_controller_node
  - name: recorder
    container: loop
    package: his_ros
    executable: recorder
    stop_timeout_s: 15.0
