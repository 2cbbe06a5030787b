"""``sim`` rig driver: the simulated plant (his_plant_node) stands in for the rig.

read(): the SuspensionMeasurements the plant published on ``sim.measurement_topic``
(run the plant with ``measurement_topic:=`` that topic, so the bridge's own output topic
stays free). write(): publishes the limited command as a RigCommand on
``sim.command_topic`` (a plant road of type rig_command follows it; see
docs/rig-bridge.md). The measured actuator positions are the last commanded ones.
"""

import time

import numpy as np
from rclpy.qos import qos_profile_sensor_data

from his.errors import ParameterError
from his.rig.driver import RigDriver
from his.rig.frames import N_ACTUATORS
from his_msgs.msg import RigCommand, SuspensionMeasurement
from his_ros import qos

from .messages import fill_rig_command, frame_from_measurement


class SimDriver(RigDriver):
    """Rig driver over the plant node's topics."""

    name = 'sim'
    defaults = {
        'measurement_topic': '/his/sim_rig/suspension_measurement',
        'command_topic': '/his/sim_rig/command',
        'qos': 'sensor',
    }

    def on_configure(self, config, context=None):
        super().on_configure(config, context)
        node = (context or {}).get('node')
        if node is None:
            raise ParameterError('sim driver needs the bridge node in its context')
        if self.config['qos'] not in qos.READER_PROFILES:
            raise ParameterError(f'sim driver: qos {self.config["qos"]!r} must be one of '
                                 f'{sorted(qos.READER_PROFILES)}')
        self.node = node
        self.pending = []
        self.position = np.zeros(N_ACTUATORS)
        self.last_index = None
        self.pub = node.create_publisher(RigCommand, self.config['command_topic'],
                                         qos_profile_sensor_data)
        self.sub = None
        self.out = RigCommand()

    def on_activate(self, now_ns):
        self.sub = self.node.create_subscription(
            SuspensionMeasurement, self.config['measurement_topic'], self._on_measurement,
            qos.READER_PROFILES[self.config['qos']], event_callbacks=qos.mismatch_callbacks(
                self.node, self.node.diag, self.config['measurement_topic'], 'subscription'))

    def _on_measurement(self, msg):
        rx = time.monotonic_ns()
        st = self.stats
        st.last_rx_ns = rx
        if self.last_index is not None and msg.sample_index <= self.last_index:
            st.sequence_errors += 1
            return
        if self.last_index is not None and msg.sample_index > self.last_index + 1:
            st.lost += msg.sample_index - self.last_index - 1
        self.last_index = msg.sample_index
        st.last_sensor_ns = rx
        st.sensor_frames += 1
        self.pending.append(frame_from_measurement(msg, self.position, rx))

    def read(self, now_ns):
        frames, self.pending = self.pending, []
        return frames

    def write(self, cmd, now_ns):
        self.position = cmd.position
        self.pub.publish(fill_rig_command(self.out, cmd, '', '', 0,
                                          self.node.get_clock().now().to_msg()))

    def on_deactivate(self, now_ns):
        if self.sub is not None:
            self.node.destroy_subscription(self.sub)
            self.sub = None
