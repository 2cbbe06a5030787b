"""Rig data exchanged between the bridge, its drivers and the limits/watchdog logic.

Pure data, no transport: the UDP codec (:mod:`his.rig.protocol`) and the CAN driver
(:mod:`his.rig.drivers.can`) both translate to and from these classes.

Channel order of the sensor set (``SENSOR_CHANNELS``) is that of
``his_msgs/SuspensionMeasurement`` (thesis 6.3.4, 7.3.5): four LVDT deflections, the
three CG accelerations, four hub accelerations, two circuit pressures, roll and pitch
rate. Actuators are ordered posts FL, FR, RL, RR, then the lateral actuators front, rear
(thesis 6.2: two horizontal cylinders in line with the CG, in phase = lateral force, out
of phase = yaw moment).
"""

import math
from dataclasses import dataclass, field

import numpy as np

SENSOR_CHANNELS = (
    'deflection_fl', 'deflection_fr', 'deflection_rl', 'deflection_rr',   # m, + extension
    'accel_vertical', 'accel_lateral', 'accel_longitudinal',             # m/s^2 (kinematic)
    'hub_accel_fl', 'hub_accel_fr', 'hub_accel_rl', 'hub_accel_rr',      # m/s^2, + up
    'circuit_pressure_1', 'circuit_pressure_2',                          # Pa gauge
    'roll_rate', 'pitch_rate',                                           # rad/s, ISO 8855
)
N_SENSOR = len(SENSOR_CHANNELS)          # 15
N_POSTS = 4
N_LATERAL = 2
N_ACTUATORS = N_POSTS + N_LATERAL        # 6
N_VALVES = 4
N_CIRCUITS = 2

#: Modes of a command frame.
MODE_SAFE = 0      # hold position, zero velocity, valves fail-safe, servo pressure safe value
MODE_ACTIVE = 1    # follow the set-points

#: Valve positions: 0 is the de-energised, fail-safe position of every valve.
VALVE_FAILSAFE = 0
VALVE_MAX = 3

#: Rig status bits of a sensor frame.
STATUS_HYDRAULICS_ON = 1 << 0
STATUS_ESTOP = 1 << 1
STATUS_SAFE = 1 << 2
STATUS_FAULT = 1 << 3
STATUS_INTERLOCK = 1 << 4


@dataclass
class SensorFrame:
    """One sample of the rig's sensors.

    Attributes
    ----------
    seq : int
        Sender sequence number (uint32, wraps).
    stamp_ns : int
        Sender timestamp (ns, sender clock).
    values : ndarray, shape (15,)
        Channels in ``SENSOR_CHANNELS`` order, SI units.
    valid : ndarray of bool, shape (15,)
    status : int
        ``STATUS_*`` bits.
    actuator_position : ndarray, shape (6,)
        Measured actuator displacements (m): posts FL FR RL RR (+ up), lateral front, rear
        (+ left).
    cmd_echo : int
        Sequence number of the last command frame the rig applied.
    rx_ns : int
        Receive time on the bridge's monotonic clock (ns); 0 if unknown.
    sample_ns : int
        When the rig took the sample, on the bridge's monotonic clock (ns; a driver with
        rig stamps maps them, :mod:`his.rig.sample_time`); 0 if unknown (then ``rx_ns``).
    """

    seq: int = 0
    stamp_ns: int = 0
    values: np.ndarray = field(default_factory=lambda: np.zeros(N_SENSOR))
    valid: np.ndarray = field(default_factory=lambda: np.zeros(N_SENSOR, dtype=bool))
    status: int = 0
    actuator_position: np.ndarray = field(default_factory=lambda: np.zeros(N_ACTUATORS))
    cmd_echo: int = 0
    rx_ns: int = 0
    sample_ns: int = 0

    def channel(self, name):
        """Value of one channel (NaN if invalid)."""
        i = SENSOR_CHANNELS.index(name)
        return float(self.values[i]) if self.valid[i] else float('nan')


@dataclass
class CommandFrame:
    """One command to the rig.

    Attributes
    ----------
    mode : int
        ``MODE_SAFE`` or ``MODE_ACTIVE``.
    valves : ndarray of int, shape (4,)
        Valve positions 0..3; 0 = fail-safe (de-energised). Index 0..2: directional
        valves 1..3 of the active HIS (1 straight, 2 crossed); 3: servo isolation valve
        (0 isolated = passive HIS, 1 servo connected, 2 cylinders locked).
    servo_pressure : ndarray, shape (2,)
        Pressure set-points of the two pressure-control servo valves (Pa, gauge).
    post_position, post_velocity : ndarray, shape (4,)
        Four-post set-points FL FR RL RR (m, + up) and velocity feed-forward (m/s).
    lateral_position, lateral_velocity : ndarray, shape (2,)
        Lateral actuators front, rear (m, + left) and velocity feed-forward (m/s).
    """

    mode: int = MODE_SAFE
    valves: np.ndarray = field(default_factory=lambda: np.zeros(N_VALVES, dtype=np.uint8))
    servo_pressure: np.ndarray = field(default_factory=lambda: np.zeros(N_CIRCUITS))
    post_position: np.ndarray = field(default_factory=lambda: np.zeros(N_POSTS))
    post_velocity: np.ndarray = field(default_factory=lambda: np.zeros(N_POSTS))
    lateral_position: np.ndarray = field(default_factory=lambda: np.zeros(N_LATERAL))
    lateral_velocity: np.ndarray = field(default_factory=lambda: np.zeros(N_LATERAL))

    @property
    def position(self):
        """All six actuator set-points (m), posts then lateral."""
        return np.concatenate([self.post_position, self.lateral_position])

    @property
    def velocity(self):
        return np.concatenate([self.post_velocity, self.lateral_velocity])

    def with_actuators(self, position, velocity):
        """A copy with the six actuator set-points replaced."""
        return CommandFrame(mode=self.mode, valves=np.array(self.valves, dtype=np.uint8),
                            servo_pressure=np.array(self.servo_pressure, dtype=float),
                            post_position=np.array(position[:N_POSTS], dtype=float),
                            post_velocity=np.array(velocity[:N_POSTS], dtype=float),
                            lateral_position=np.array(position[N_POSTS:], dtype=float),
                            lateral_velocity=np.array(velocity[N_POSTS:], dtype=float))

    def is_finite(self):
        return all(math.isfinite(v) for arr in (
            self.servo_pressure, self.post_position, self.post_velocity, self.lateral_position,
            self.lateral_velocity) for v in arr)


def safe_command(hold_position=None, safe_pressure=0.0):
    """The safe-state command: hold ``hold_position`` (6,) with zero velocity, valves 0."""
    pos = np.zeros(N_ACTUATORS) if hold_position is None else np.asarray(hold_position, float)
    pos = np.where(np.isfinite(pos), pos, 0.0)
    cmd = CommandFrame(mode=MODE_SAFE)
    cmd.servo_pressure = np.full(N_CIRCUITS, float(safe_pressure))
    cmd.post_position, cmd.lateral_position = pos[:N_POSTS].copy(), pos[N_POSTS:].copy()
    return cmd
