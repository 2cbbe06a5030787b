# The linear 7-DOF plant (the first demo; tests/integration/stack/test_stack_lockstep.py) over a
# 20 km/h speed bump (a = 100 mm, b = 200 mm, thesis Section 3.6.2), the MEM detector, and
# the recorder, in lock-step.
# Nodes start in this order and are stopped in this order once the plant has finished,
# so the recorder is stopped last and drains everything.
name: bump_demo_7dof
parameters: ../config/bump_demo_7dof.yaml
nodes:
  - name: plant
    package: his_plant_node
    executable: plant_node
    ends_stack: true
  - name: mem
    package: his_mem_node
    executable: mem_node
  - name: recorder
    package: his_ros
    executable: recorder
    stop_timeout_s: 15.0
