# Issue 15: the closed-loop demo on estimates. The plant (10-DOF car, active HIS, rig-like
# mode) publishes SuspensionMeasurement through the default sensor models and its true state
# only on /his/truth/vehicle_state (recorded for grading; no control node reads it);
# state_estimator_node turns the measurements into /his/vehicle_state (model_id
# 'estimate'), and mem_node, nn_node, valve_supervisor_node and hinf_controller_node close
# the loop on it unchanged. Lock-step. Parameters: config/closed_loop_estimated.yaml;
# docs/estimation.md.
name: closed_loop_estimated
parameters: ../config/closed_loop_estimated.yaml
nodes:
  - name: plant
    package: his_plant_node
    executable: plant_node
    ends_stack: true
  - name: estimator
    package: his_mem_node
    executable: state_estimator_node
  - name: mem
    package: his_mem_node
    executable: mem_node
  - name: nn
    package: his_mem_node
    executable: nn_node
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
