"""state_estimator_node: the 7-DOF state from the rig's sensors (issue 15, his.estimate).

Subscribes ``/his/suspension_measurement`` (SuspensionMeasurement) and, with
``post_topic`` set, the rig's post positions (RigCommand.post_position, the road input of
a four-post rig); publishes ``/his/vehicle_state`` (VehicleState, model_id ``estimate``)
for every measurement, so mem_node, the supervisor and the controller run unchanged, and
in lock-step ``/his/step_ack``. Invalid channels (flag false, NaN, out of range) are left
out of the update, counted per channel and shown on /diagnostics with the covariance
diagonal, the NIS and the innovation RMS per channel. When every channel has been invalid
for longer than ``max_invalid_s`` the node stops publishing and says why (ERROR on
/diagnostics); it never publishes a stale state as fresh. Divergence resets are counted.
"""

import time

import numpy as np

from his.errors import ParameterError
from his.estimate import (
    MEASURED_CHANNELS,
    EstimatorConfig,
    EstimatorModel,
    FilterOptions,
    KalmanEstimator,
)
from his.estimate.model import road_noise_density
from his.estimate.records import measurement_fields_to_channels
from his.params import load_vehicle
from his.params.vehicle import DEFAULT_VEHICLE
from his_msgs.msg import RigCommand, SuspensionMeasurement, VehicleState
from his_ros import qos
from his_ros.composition import HisNode
from his_ros.convert import decode_counted, stamp_ns
from his_ros.diagnostics import NodeDiagnostics, diagnostics_param
from his_ros.endpoints import publisher, subscription
from his_ros.lockstep import StepAcker
from his_ros.params import Param, declare, stream_params
from his_ros.runner import executor_param, node_main, realtime_params

_CFG, _OPT = EstimatorConfig(), FilterOptions()
SPECS = (
    Param('vehicle', DEFAULT_VEHICLE, str, 'vehicle parameter set: shipped name or YAML path'),
    Param('dt_s', _CFG.dt_s, float, 'nominal sample step of the steady-state gain (s)',
          min=1e-5, max=0.1),
    Param('road_class', _CFG.road_class, str, 'ISO 8608 class of the road model',
          choices=('A', 'B', 'C', 'D', 'E', 'F', 'G', 'H')),
    Param('road_speed_mps', _CFG.road_speed_mps, float, 'speed of the road model (m/s)',
          min=0.0, max=100.0),
    Param('max_invalid_s', 0.05, float, 'stop publishing when every channel has been '
          'invalid for longer than this (s)', min=0.0, max=10.0),
    Param('max_gap_s', _OPT.max_gap_s, float, 'a longer gap between samples restarts the '
          'filter (s)', min=1e-4, max=60.0),
    Param('divergence_nis', _OPT.divergence_nis, float, 'NIS per degree of freedom that '
          'counts towards divergence (-)', min=1.0, max=1e6),
    Param('divergence_samples', _OPT.divergence_samples, int, 'consecutive such samples '
          'that reset the filter', min=1, max=1_000_000),
    Param('post_topic', '', str, "RigCommand topic of the post positions ('' = estimate "
          'the road)'),
    Param('diagnostics_every', 100, int, 'samples between updates of the covariance / '
          'innovation values on /diagnostics', min=1, max=1_000_000),
    *stream_params('measurement/state', '/his/suspension_measurement',
                   'SuspensionMeasurement topic', '/his/vehicle_state',
                   'VehicleState topic of the estimate'),
    executor_param(),
    diagnostics_param(),
    *realtime_params(),
)


def _check(p):
    try:
        road_noise_density(p['road_class'], p['road_speed_mps'])
    except ParameterError as exc:
        return str(exc)
    return ''


class StateEstimatorNode(HisNode):
    """Kalman-filter state estimator node."""

    def __init__(self, stop):
        super().__init__('state_estimator_node')
        self.stop = stop
        self.p = p = declare(self, SPECS, validate=_check)
        vehicle = load_vehicle(p['vehicle'])
        channels = MEASURED_CHANNELS[:11] + (MEASURED_CHANNELS[11:] if p['post_topic'] else ())
        cfg = EstimatorConfig(dt_s=p['dt_s'], road_class=p['road_class'],
                              road_speed_mps=p['road_speed_mps'])
        opt = FilterOptions(max_gap_s=p['max_gap_s'], divergence_nis=p['divergence_nis'],
                            divergence_samples=p['divergence_samples'])
        self.kf = KalmanEstimator(EstimatorModel(vehicle, channels, cfg), opt)
        self.channels = self.kf.model.channels
        self.diag = NodeDiagnostics(self)
        self.diag.set_value('vehicle', vehicle.name)
        self.diag.set_value('channels', ','.join(self.channels))
        self.pub = publisher(self, VehicleState, p['output_topic'], qos.PROFILES[p['qos']])
        self.acker = StepAcker(self, p['lockstep_ack'])
        self.sub = subscription(self, SuspensionMeasurement, p['input_topic'], self.on_raw,
                                qos.READER_PROFILES[p['qos']], adaptive=True, raw=True)
        self.posts = np.full(4, np.nan)
        if p['post_topic']:        # best effort with qos sensor: the bridge writes so
            subscription(self, RigCommand, p['post_topic'], self.on_posts,
                         qos.SENSOR if p['qos'] == 'sensor' else 10)
        self.out = VehicleState()
        self.out.model_id = 'estimate'
        self.silent = False
        self.n = 0
        self.last_t = None
        self.get_logger().info(f'estimator on {vehicle.name}: {len(self.channels)} channels; '
                               f'{p["input_topic"]} -> {p["output_topic"]}')

    def on_posts(self, msg):
        pos = np.asarray(msg.post_position, dtype=float)
        if pos.shape == (4,) and np.all(np.isfinite(pos)):
            self.posts = pos
        else:
            self.diag.count('dropped_post_command', warn='RigCommand post_position unusable')

    def on_raw(self, data):
        t0 = time.perf_counter()
        msg = decode_counted(self.diag, data, SuspensionMeasurement)
        if msg is not None:
            self.on_measurement(msg, t0)

    def on_measurement(self, msg, t0):
        try:
            ch = measurement_fields_to_channels(msg)
        except ParameterError as exc:
            return self.diag.count('dropped_wrong_size', warn=str(exc))
        t = stamp_ns(msg.header.stamp) * 1e-9
        if self.last_t is not None and t <= self.last_t:
            return self.diag.count('dropped_stale_stamp', warn=(
                f'measurement {msg.sample_index} stamped {t:.6f} s, not after {self.last_t:.6f}'))
        self.last_t = t
        ch.update({f'post_position_{i + 1}': self.posts[i] for i in range(4)})
        y = np.array([ch[c] for c in self.channels])
        s = self.kf.step(t, y, u=[ch['accel_longitudinal'], ch['accel_lateral']])
        for i in np.flatnonzero(~s.valid):
            self.diag.count(f'dropped_{self.channels[i]}')
        if s.reset:
            self.diag.count(f'reset_{s.reset}', warn=f'estimator restarted ({s.reset}) at '
                            f'sample {msg.sample_index}')
        self.n += 1
        if self.n % self.p['diagnostics_every'] == 1:
            self._values(s)
        age = t - self.kf.last_valid_t if self.kf.last_valid_t is not None else np.inf
        if s.dof == 0 and age > self.p['max_invalid_s']:
            if not self.silent:
                self.silent = True
                why = (f'every channel invalid for {age:.3f} s > max_invalid_s '
                       f'{self.p["max_invalid_s"]} s at sample {msg.sample_index}: not '
                       'publishing a stale state')
                self.diag.set_error(why)
                self.diag.set_value('suppressed_reason', why)
            self.diag.count('suppressed')
            return
        if self.silent:
            self.silent = False
            self.diag.set_error('')
            self.get_logger().info('valid channels again: publishing')
        o = self.out
        o.header = msg.header
        o.sample_index = msg.sample_index
        o.q, o.q_dot, o.z_g, o.z_g_dot = s.x[:7], s.x[7:14], s.x[14:18], s.z_g_dot
        self.diag.record_latency(time.perf_counter() - t0, 'compute')
        self.pub.publish(o)
        self.diag.count('published')
        self.diag.record_latency(time.perf_counter() - t0)
        self.acker.ack(msg.header, msg.sample_index)

    def _values(self, s):
        sd = np.sqrt(s.p_diag[:18])
        self.diag.set_value('std_q_qdot_zg', ' '.join(f'{v:.3g}' for v in sd))
        self.diag.set_value('nis', f'{s.nis:.3g}')
        self.diag.set_value('nis_dof', s.dof)
        self.diag.set_value('steady_gain', s.steady)
        for c, r in zip(self.channels, self.kf.innovation_rms(), strict=True):
            self.diag.set_value(f'innovation_rms_{c}', f'{r:.3g}')


#: The class his_ros.container builds (the node can share a process with others).
NODE = StateEstimatorNode
main = node_main(NODE, __name__)
