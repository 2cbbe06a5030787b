# The lock-step closed loop of stacks/closed_loop.yaml (config/closed_loop.yaml) as one
# installation over three machines (docs/deployment.md): the rig PC runs the plant (standing
# in for the rig), the control PC the MEM detector, the valve supervisor and the controller,
# the operator PC the recorder. Each machine runs its part with
#     his launch stacks/closed_loop_multihost.yaml --host rig|control|operator
# and the same DDS domain (ROS_DOMAIN_ID) and discovery settings (docs/deployment.md).
# Without --host every node runs here, as stacks/closed_loop.yaml does.
# tests/integration/multihost/ runs it on three network namespaces.
name: closed_loop_multihost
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
hosts:
  rig: [plant]
  control: [mem, supervisor, controller]
  operator: [recorder]
