"""Parameters of plant_node (units in the descriptions; defaults from the core objects)."""

from his.hydraulics.actuator import ACTUATION_DEFAULTS as _A
from his.params.vehicle import DEFAULT_VEHICLE
from his.rig.excitation_params import excitation_specs
from his.sim.plants import PLANT_DEFAULTS as _P
from his.sim.plants import SUSPENSIONS
from his_ros.diagnostics import diagnostics_param
from his_ros.params import Param
from his_ros.runner import executor_param, realtime_params

SPECS = (
    Param('vehicle', DEFAULT_VEHICLE, str, 'vehicle parameter set: shipped name or YAML path'),
    Param('model', '7dof', str, 'vehicle model: linear 7-DOF or nonlinear 10-DOF car',
          choices=('7dof', '10dof')),
    Param('scenario', 'unnamed', str, "his.scenarios name or YAML path (road, driver, speed; "
          "reported in /his/run_status); '' or 'unnamed' = use the road.* parameters"),
    Param('dt_s', _P['dt_s'], float, 'integration and publication step (s)', min=1e-5, max=0.01),
    Param('duration_s', _P['duration_s'], float, 'simulated duration (s); 0 = until SIGINT; '
          "< 0 = the scenario's duration (5 s without a scenario)", min=-1.0, max=1e7),
    Param('timing', 'lockstep', str, 'timing mode', choices=('lockstep', 'realtime')),
    *realtime_params(),
    executor_param(),
    Param('frame_id', 'base_link', str, 'header frame_id (ISO 8855 vehicle frame)'),
    Param('state_topic', '/his/vehicle_state', str, 'VehicleState topic'),
    Param('measurement_topic', '/his/suspension_measurement', str, 'SuspensionMeasurement topic'),
    Param('lockstep.participants', [''], 'str[]', 'fully qualified names of nodes whose StepAck '
          'each sample waits for (lock-step); empty entries are ignored'),
    Param('lockstep.min_subscribers', 1, int, 'start once the state topic has this many '
          'subscribers (lock-step)', min=0, max=100),
    Param('lockstep.wait_topics', [''], 'str[]', 'also wait until each of these topics has a '
          'publisher and a subscriber (e.g. /his/mode_energy: the recorder reads it with a '
          'volatile QoS, so it must be matched before the first sample); empty = none'),
    Param('lockstep.start_delay_s', 0.2, float, 'wait this long after the readers appeared '
          'before the first sample (s)', min=0.0, max=60.0),
    Param('lockstep.start_timeout_s', 30.0, float, 'give up if the subscribers do not appear '
          'within this time (s)', min=0.1, max=600.0),
    Param('realtime.start', 'auto', str, "real-time start condition: 'wait' = as lock-step, "
          "once the state topic has lockstep.min_subscribers subscribers and every "
          "lockstep.wait_topics topic a publisher and a subscriber (lockstep.start_delay_s "
          "after, lockstep.start_timeout_s at most); 'immediate' = at once; 'auto' = 'wait' "
          "for a bounded run (duration_s != 0), 'immediate' for an unbounded one",
          choices=('auto', 'wait', 'immediate')),
    Param('realtime.max_lag_s', 0.05, float, 'real time: a sample published more than this '
          'after its wall-clock due time counts as an overrun (s)', min=0.0, max=10.0),
    Param('lockstep.ack_timeout_s', 5.0, float, 'give up if a step is not acknowledged within '
          'this time (s)', min=0.01, max=600.0),
    Param('road.type', 'flat', str, "road input; 'rig_excitation' = the road.rig.* "
          "excitation under the posts, 'rig_command' = follow RigCommand set-points",
          choices=('flat', 'bump', 'pothole', 'sine', 'rig_excitation', 'rig_command')),
    Param('road.height_m', 0.1, float, 'bump height a (m), eq 3.17; negative = pothole',
          min=-0.5, max=0.5),
    Param('road.width_m', 0.2, float, 'bump width b (m), eq 3.17', min=0.001, max=20.0),
    Param('road.speed_mps', 20 / 3.6, float, 'vehicle speed over the bump (m/s)', min=0.01,
          max=70.0),
    Param('road.start_m', 1.0, float, 'distance from the front axle to the bump at t = 0 (m)',
          min=0.0, max=1000.0),
    Param('road.track', 'both', str, 'wheels that meet the bump',
          choices=('left', 'right', 'both')),
    Param('road.amplitude_m', [0.0, 0.0, 0.0, 0.0], 'float[]', 'sine amplitude per wheel '
          'FL FR RL RR (m), eq 3.18', min=-0.2, max=0.2),
    Param('road.frequency_hz', 1.0, float, 'sine frequency (Hz)', min=0.0, max=100.0),
    Param('road.phase_rad', [0.0, 0.0, 0.0, 0.0], 'float[]', 'sine phase per wheel (rad)',
          min=-100.0, max=100.0),
    Param('road.noise_std_m', 0.0, float, 'white-noise standard deviation per wheel (m)',
          min=0.0, max=0.1),
    Param('road.seed', 0, int, 'noise seed', min=0, max=2**31 - 1),
    Param('road.rig_command_topic', '/his/sim_rig/command', str, "RigCommand topic the "
          "posts follow with road.type 'rig_command'"),
    *excitation_specs('road.rig'),
    Param('suspension', _P['suspension'], str, 'suspension-force system under the 10-DOF car '
          '(his.hydraulics)', choices=SUSPENSIONS),
    Param('his_working_pressure_pa', _P['his_working_pressure_pa'], float,
          'passive HIS working pressure (Pa)', min=1e5, max=2e7),
    Param('actuation.enabled', _A['enabled'], bool, 'apply ServoCommand + CircuitConfig forces '
          '(active HIS closed loop; 10-DOF only)'),
    Param('actuation.architecture', _A['architecture'], str, 'actuator architecture',
          choices=('active_his', 'full_active')),
    Param('actuation.hydraulics', _A['hydraulics'], str, "servo/valve model: 'model' "
          "(his.hydraulics), 'ideal' (instant), 'auto' (the model)",
          choices=('auto', 'model', 'ideal')),
    Param('actuation.flow_limited', _A['flow_limited'], bool, 'servo limited to its rated '
          'flow by the strut load flow (PressureControlUnit.derivatives_with_flow; '
          'hydraulics model)'),
    Param('actuation.timeout_s', _A['timeout_s'], float, 'command older than this (plant '
          'time) gives zero force (s)', min=1e-4, max=10.0),
    Param('initial.mode', '', str, "start in a free vibration of this mode ('' = at rest)"),
    Param('initial.amplitude', 0.01, float, 'largest entry of that mode shape at t = 0 (m or rad)',
          min=-1.0, max=1.0),
    diagnostics_param(),
)
