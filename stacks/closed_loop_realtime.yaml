# The active-HIS closed loop of stacks/closed_loop.yaml on the wall clock: plant (timing
# realtime, actuation enabled) -> MEM -> valve supervisor + H-infinity controller -> plant,
# plus the recorder, best-effort (sensor) QoS on the data topics. Two processes, one per
# core: the plant alone (the real rig's place: rig_bridge_node), and the control chain
# (mem, supervisor, controller, recorder) in one container (container: control,
# his_ros/container), whose nodes pass samples in-process and take each plant topic from
# DDS once (docs/realtime.md; stacks/closed_loop_realtime_split.yaml runs one process per
# node, stacks/closed_loop_realtime_composed.yaml all five in one).
# Parameters: config/closed_loop_realtime.yaml. The plant starts first but publishes sample 0
# only once the control container reads /his/vehicle_state and publishes the command and
# configuration it subscribes (seen from the plant, the container's readers of a topic
# are one reader: min_subscribers 1, and /his/mode_energy never leaves the container), so
# the bag holds the run from t = 0. The controller comes first in the container: a state
# sample goes to its readers in the order they subscribed, so the command is computed
# before the MEM and the recorder take their turn (every 10th state costs the MEM ~0.5 ms).
# tests/integration/closed_loop/test_realtime_stack.py runs it.
name: closed_loop_realtime
parameters: ../config/closed_loop_realtime.yaml
nodes:
  - name: plant
    package: his_plant_node
    executable: plant_node
    ends_stack: true
    param_overrides:
      lockstep.min_subscribers: 1
      lockstep.wait_topics: ['/his/servo_command', '/his/circuit_config']
  - name: controller
    container: control
    package: his_controller_node
    executable: hinf_controller_node
  - name: mem
    container: control
    package: his_mem_node
    executable: mem_node
  - name: supervisor
    container: control
    package: his_controller_node
    executable: valve_supervisor_node
  - name: recorder
    container: control
    package: his_ros
    executable: recorder
    stop_timeout_s: 15.0
