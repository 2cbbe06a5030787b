# The detection and control chain on a rig's sensors alone (issue 15): the fake rig (the
# rig's own controller and a 7-DOF car on its posts, his.rig.fake_rig) and rig_bridge_node
# over the authenticated UDP link, the posts driven by the bridge's excitation generator
# (a roll sine by default); the state estimator (his.estimate) reads the bridge's
# SuspensionMeasurement and, as the road input, the post positions the bridge applied
# (/his/rig/applied_command); mem, nn, supervisor and controller run unchanged on its
# VehicleState (model_id estimate), and the controller's ServoCommand goes back to the rig
# through the bridge. Real time on the wall clock, at the bridge's 200 Hz.
# Parameters: config/rig_estimated.yaml. The rig link needs a key (mode 0600, made by
# `python -m his.rig.auth keygen KEY`), given to both ends:
#   his launch stacks/rig_estimated.yaml --set fake_rig.key_file=KEY --set rig_bridge.udp.key_file=KEY
# (the fake rig takes `--set fake_rig.NAME=VALUE` for its option --NAME: listen, send_to,
# rate_hz, duration, key_file, ...). tests/integration/estimate/test_rig_estimated.py runs it.
name: rig_estimated
parameters: ../config/rig_estimated.yaml
nodes:
  - name: recorder
    package: his_ros
    executable: recorder
    stop_timeout_s: 15.0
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
  - name: rig_bridge
    package: rig_bridge_node
    executable: rig_bridge_node
  - name: fake_rig
    package: rig_bridge_node
    executable: fake_rig
    ends_stack: true
    start_delay_s: 1.0
    param_overrides:
      listen: 127.0.0.1:47001
      send_to: 127.0.0.1:47002
      rate_hz: 200.0
      duration: 12.0
