"""The plant's rig-like mode (issue 15): measurements through sensor models, truth apart.

With ``rig_like.enabled`` the plant publishes its VehicleState on ``rig_like.truth_topic``
(default ``/his/truth/vehicle_state``, a grading topic no control node subscribes to)
instead of ``state_topic``, and passes every SuspensionMeasurement channel through the
seeded sensor models of :mod:`his.sensors` (``rig_like.sensors``: ``default`` = the
datasheet-like defaults of docs/estimation.md, ``ideal`` = unchanged) streamed sample by
sample (:class:`his.sensors.stream.StreamingSensorSet`). ``rig_like.dropout_rate`` > 0
overrides every channel's dropout probability. A dropped sample is NaN with its flag false.
"""

import math

from his.sensors import SensorSet
from his.sensors.stream import StreamingSensorSet
from his_ros.params import Param

SPECS = (
    Param('rig_like.enabled', False, bool, 'publish measurements through sensor models and '
          'the true state on rig_like.truth_topic only'),
    Param('rig_like.truth_topic', '/his/truth/vehicle_state', str,
          'VehicleState topic of the true state in rig-like mode (grading only)'),
    Param('rig_like.sensors', 'default', str, 'sensor models of the measurements',
          choices=('default', 'ideal')),
    Param('rig_like.seed', 0, int, 'seed of the sensor noise, bias and dropout draws',
          min=0, max=2**31 - 1),
    Param('rig_like.dropout_rate', 0.0, float, 'dropout probability of every channel '
          "(0 = the models' own, 0 by default)", min=0.0, max=0.99),
)

#: SuspensionMeasurement fields per plant measurement() key: (channel names, flag field)
_CHANNELS = {'deflection': ([f'deflection_{i}' for i in range(1, 5)], 'deflection_valid'),
             'hub_accel': ([f'hub_accel_{i}' for i in range(1, 5)], 'hub_accel_valid'),
             'accel_vertical': (['accel_vertical'], 'accel_vertical_valid'),
             'accel_lateral': (['accel_lateral'], 'accel_lateral_valid'),
             'accel_longitudinal': (['accel_longitudinal'], 'accel_longitudinal_valid'),
             'roll_rate': (['roll_rate'], 'roll_rate_valid'),
             'pitch_rate': (['pitch_rate'], 'pitch_rate_valid')}


def state_topic(p):
    """The VehicleState topic of the plant: the truth topic in rig-like mode."""
    return p['rig_like.truth_topic'] if p['rig_like.enabled'] else p['state_topic']


class RigLikeSensors:
    """The plant's measurement() dict through the sensor models (identity when disabled)."""

    def __init__(self, p):
        self.enabled = p['rig_like.enabled']
        sensors = SensorSet(seed=p['rig_like.seed'], ideal=p['rig_like.sensors'] == 'ideal')
        if p['rig_like.dropout_rate'] > 0:
            for names, _ in _CHANNELS.values():
                for n in names:
                    sensors = sensors.with_spec(n, dropout_rate=p['rig_like.dropout_rate'])
            # with_spec on an ideal set makes the spec non-ideal only by its dropout
        self.stream = StreamingSensorSet(sensors, 1.0 / p['dt_s'])

    def apply(self, meas):
        if not self.enabled:
            return meas
        out = dict(meas)
        for key, (names, _) in _CHANNELS.items():
            if key not in meas:
                continue
            vals = [meas[key]] if len(names) == 1 else list(meas[key])
            got = self.stream.measure(dict(zip(names, vals, strict=True)))
            out[key] = got[names[0]] if len(names) == 1 else [got[n] for n in names]
        return out

    def mark_invalid(self, msg):
        """Clear the flag of every NaN channel of a filled SuspensionMeasurement."""
        if not self.enabled:
            return msg
        for key, (names, flag) in _CHANNELS.items():
            vals = getattr(msg, key)
            if len(names) == 1:
                if math.isnan(vals):
                    setattr(msg, flag, False)
            else:
                flags = list(getattr(msg, flag))
                setattr(msg, flag, [f and not math.isnan(v) for f, v in zip(flags, vals,
                                                                            strict=True)])
        return msg


__all__ = ['SPECS', 'RigLikeSensors', 'state_topic']
