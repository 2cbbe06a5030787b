# Closed loop of the Chapter 5 full-active car (issue 5), every node a separate process, in
# lock-step: plant (10-DOF, four force actuators) -> MEM -> H-infinity controller (soft
# switching K = sum_i eta_i K_i, eq 5.1, eta from the MEM ratios) -> plant, plus the valve
# supervisor (run for the plant's lock-step and the record; the controller ignores it) and
# the recorder. Parameters: config/closed_loop_full_active.yaml.
# tests/integration/closed_loop/test_closed_loop_full_active.py checks it against the offline loop.
# Nodes start in this order and stop in this order once the plant has finished.
name: closed_loop_full_active
parameters: ../config/closed_loop_full_active.yaml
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
