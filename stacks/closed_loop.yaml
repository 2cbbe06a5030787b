# Closed loop of the active HIS (issue 5), every node a separate process, in lock-step:
# plant -> MEM -> valve supervisor (circuit configuration) and H-infinity controller
# (servo command) -> plant, plus the recorder. Parameters: config/closed_loop.yaml.
# The plant applies the commands (plant.actuation.enabled: his.hydraulics.actuator), so the loop
# is closed; tests/integration/closed_loop/test_closed_loop.py checks it against the offline loop.
# Nodes start in this order and stop in this order once the plant has finished.
name: closed_loop
parameters: ../config/closed_loop.yaml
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
