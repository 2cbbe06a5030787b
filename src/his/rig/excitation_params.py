"""Parameter schema of the rig excitation generator (:mod:`his.rig.excitation`), under a prefix.

``rig_bridge_node`` declares it as ``excitation.*``, the plant node as ``road.rig.*``; both
pass ``his.params.spec.group(values, prefix)`` to
:func:`his.rig.excitation.excitation_from_config`. Plain :class:`his.params.spec.Param`
data: no ROS here.
"""

from his.params.spec import Param


def excitation_specs(prefix='excitation'):
    """The Param specs of an excitation under ``prefix`` (units in the descriptions)."""
    return (
        Param(f'{prefix}.type', 'none', str, 'built-in excitation replacing the set-points',
              choices=('none', 'sine', 'half_sine', 'drop', 'csv', 'road')),
        Param(f'{prefix}.mode', 'bounce', str, 'mode pattern of a sine / half-sine',
              choices=('bounce', 'pitch', 'roll', 'articulation')),
        Param(f'{prefix}.amplitude_m', 0.01, float, 'amplitude (m)', min=-0.076, max=0.076),
        Param(f'{prefix}.frequency_hz', 1.0, float, 'sine frequency (Hz)', min=0.1, max=60.0),
        Param(f'{prefix}.cycles', 10.0, float, 'sine cycles', min=0.5, max=1e6),
        Param(f'{prefix}.width_s', 0.5, float, 'half-sine width (s)', min=0.0084, max=5.0),
        Param(f'{prefix}.start_s', 0.5, float, 'half-sine start (s)', min=0.0, max=3600.0),
        Param(f'{prefix}.lateral_amplitude_m', 0.0, float, 'lateral sine at the CG, its own '
              'channel (m); 0 = off', min=-0.076, max=0.076),
        Param(f'{prefix}.lateral_frequency_hz', 1.0, float, 'lateral sine frequency (Hz)',
              min=0.1, max=60.0),
        Param(f'{prefix}.yaw_amplitude_rad', 0.0, float, 'yaw sine, its own channel (rad); '
              '0 = off', min=-0.1, max=0.1),
        Param(f'{prefix}.yaw_frequency_hz', 1.0, float, 'yaw sine frequency (Hz)', min=0.1,
              max=60.0),
        Param(f'{prefix}.drop_group', 'bounce', str, 'drop test group (7.2.3)',
              choices=('bounce', 'roll', 'pitch')),
        Param(f'{prefix}.height_m', 0.05, float, 'drop test block height (m)', min=0.001,
              max=0.076),
        Param(f'{prefix}.road_type', 'bump', str, 'road under the posts (his.road)',
              choices=('bump', 'pothole', 'sine', 'iso8608')),
        Param(f'{prefix}.road_height_m', 0.05, float, 'bump height a / sine amplitude (m)',
              min=-0.5, max=0.5),
        Param(f'{prefix}.road_width_m', 0.5, float, 'bump width b (m)', min=0.001, max=20.0),
        Param(f'{prefix}.road_speed_mps', 20 / 3.6, float, 'vehicle speed over the road (m/s)',
              min=0.01, max=70.0),
        Param(f'{prefix}.road_start_m', 1.0, float, 'front axle to the feature at t = 0 (m)',
              min=0.0, max=1000.0),
        Param(f'{prefix}.road_class', 'C', str, 'ISO 8608 class',
              choices=tuple('ABCDEFGH')),
        Param(f'{prefix}.road_seed', 0, int, 'ISO 8608 seed', min=0, max=2**31 - 1),
        Param(f'{prefix}.duration_s', 10.0, float, 'road excitation duration (s)', min=0.01,
              max=3600.0),
        Param(f'{prefix}.csv_path', '', str, 'CSV profile (docs/rig-bridge.md)'),
        Param(f'{prefix}.fit', 'error', str, 'beyond the limits: refuse or scale down',
              choices=('error', 'scale')),
    )
