"""Message <-> core conversion and QoS shared by the controller and supervisor nodes.

QoS (his_ros.qos profiles; the parameter ``qos`` picks lockstep or sensor for data topics):

- ``/his/circuit_config`` (CircuitConfig) and ``/his/servo_command`` (ServoCommand): the
  ``qos`` profile (lockstep: reliable, transient local, depth 1000; sensor: best effort).
- ``/his/controller_status`` (ControllerStatus): written reliable, transient local, depth
  1000 (``qos.LOCKSTEP``), so a recorder that matches late still gets every status; read by
  the supervisor reliable, volatile, depth 100 (``qos.ACK``), so a (re)matched supervisor
  judges the heartbeat on fresh statuses only.
- ``/his/supervisor_transition`` (SupervisorTransition): reliable, transient local, depth
  1000 (``qos.LOCKSTEP``), so a late recorder still gets every event.
- ``/his/step_ack`` (StepAck): ``qos.ACK``, lock-step only.
"""

from his.control.supervisor import CONFIGS, PHASES, SIGN_PATTERN, valve_states
from his_msgs.msg import CircuitConfig
from his_ros import qos

STATUS_QOS = qos.ACK                 # supervisor's reader
STATUS_WRITER_QOS = qos.LOCKSTEP     # controller's writer
TRANSITION_QOS = qos.LOCKSTEP

CONFIG_INDEX = {name: i for i, name in enumerate(CONFIGS)}
PHASE_INDEX = {name: i for i, name in enumerate(PHASES)}

assert CONFIG_INDEX == {'passive': CircuitConfig.PASSIVE, 'bounce': CircuitConfig.BOUNCE,
                        'pitch': CircuitConfig.PITCH, 'roll': CircuitConfig.ROLL,
                        'articulation': CircuitConfig.ARTICULATION,
                        'locked': CircuitConfig.LOCKED}
assert PHASE_INDEX['failsafe'] == CircuitConfig.PHASE_FAILSAFE
assert PHASE_INDEX['ramp_up'] == CircuitConfig.PHASE_RAMP_UP


def fill_circuit_config(msg, out, stamp, sequence, sample_index, switch_time):
    """Fill a CircuitConfig from a :class:`his.control.supervisor.SupervisorOutput`."""
    msg.header.stamp = stamp
    msg.sequence = int(sequence)
    msg.sample_index = int(sample_index)
    msg.config = CONFIG_INDEX[out.config]
    msg.target = CONFIG_INDEX[out.target]
    msg.phase = PHASE_INDEX[out.phase]
    msg.pressure_scale = float(out.pressure_scale)
    msg.switching = bool(out.switching)
    msg.switch_time = float(switch_time)
    msg.directional_valve = [int(v) for v in valve_states(out.config)]
    msg.sign_pattern = ([int(s) for s in SIGN_PATTERN[out.config]]
                        if out.servo_connected else [0, 0, 0, 0])
    msg.servo_connected = bool(out.servo_connected)
    msg.locked = bool(out.locked)
    msg.failsafe = out.phase == 'failsafe' or bool(out.faults)
    msg.reason = out.reason
    msg.faults = list(out.faults)
    return msg


def config_name(index):
    """Configuration name of a CircuitConfig constant, or None if out of range."""
    return CONFIGS[index] if 0 <= index < len(CONFIGS) else None
