"""recorder: records topics into a rosbag2-compatible MCAP bag (stand-in for ros2 bag record).

Each entry of ``topics`` is ``/name`` (type discovered from the publishers, polled every
``discovery_period_s``) or ``/name=pkg/msg/Type`` (subscribed at once, so nothing published
after start-up is missed). Messages are written as received (serialized CDR, no
re-encoding), stamped with the node clock (sim time when ``use_sim_time`` is set). On
SIGINT the node keeps draining until no message arrived for ``drain_idle_s`` (at most
``drain_timeout_s``), then closes the bag; a killed recording stays readable up to its
last complete chunk (``his bag info`` reports it, ``his bag reindex`` repairs it).
"""

import importlib
import time

from rclpy.node import Node
from rclpy.serialization import deserialize_message

from his.bag import BagWriter, full_definition
from his.errors import ParameterError
from his_msgs.msg import StepAck
from his_ros import qos
from his_ros.diagnostics import NodeDiagnostics
from his_ros.params import Param, declare

SPECS = (
    Param('bag_path', '', str, 'bag directory to create'),
    Param('topics', [''], 'str[]', "topics to record: '/name' or '/name=pkg/msg/Type'"),
    Param('qos', 'lockstep', str, 'subscription QoS', choices=('lockstep', 'sensor')),
    Param('overwrite', False, bool, 'replace an existing bag at bag_path'),
    Param('chunk_size_bytes', 1024 * 1024, int, 'MCAP chunk size (bytes)', min=1024,
          max=256 * 1024 * 1024),
    Param('max_chunk_age_s', 1.0, float, 'close a chunk after this long, bounding the data a '
          'crash can lose (s)', min=0.01, max=3600.0),
    Param('discovery_period_s', 0.1, float, 'poll period for untyped topics (s)', min=0.01,
          max=10.0),
    Param('drain_idle_s', 0.5, float, 'on stop, close after no message for this long (s)',
          min=0.0, max=60.0),
    Param('lockstep_ack_topic', '', str, "in lock-step, publish /his/step_ack after recording "
          "each message of this topic (its type must have a sample_index field); '' = never"),
    Param('drain_timeout_s', 10.0, float, 'on stop, close after this long at most (s)',
          min=0.0, max=600.0),
)


def _message_class(msgtype):
    pkg, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


class RecorderNode(Node):
    """Bag recorder node."""

    def __init__(self, stop):
        super().__init__('recorder')
        self.stop = stop
        self.p = p = declare(self, SPECS)
        if not p['bag_path']:
            raise ParameterError('recorder: parameter bag_path must name the bag directory')
        wanted = [t for t in p['topics'] if t]
        if not wanted:
            raise ParameterError('recorder: parameter topics must list at least one topic')
        self.diag = NodeDiagnostics(self)
        self.writer = BagWriter(p['bag_path'], chunk_size=p['chunk_size_bytes'],
                                overwrite=p['overwrite'], max_chunk_age_s=p['max_chunk_age_s'])
        self.diag.set_value('bag_path', p['bag_path'])
        self.pending = {}
        self.ack_topic = p['lockstep_ack_topic']
        self.ack_pub = (self.create_publisher(StepAck, '/his/step_ack', qos.ACK)
                        if self.ack_topic else None)
        self.subs = {}
        for entry in wanted:
            topic, _, msgtype = entry.partition('=')
            if msgtype:
                self._subscribe(topic, msgtype)
            else:
                self.pending[topic] = None
        if self.pending:
            self.create_timer(p['discovery_period_s'], self._discover)
        self.last_message = time.monotonic()
        self.get_logger().info(f'recording {wanted} into {p["bag_path"]}')

    def _offered(self, topic):
        infos = self.get_publishers_info_by_topic(topic)
        if infos:
            return [qos.qos_to_dict(i.qos_profile) for i in infos]
        return [qos.qos_to_dict(qos.PROFILES[self.p['qos']])]

    def _subscribe(self, topic, msgtype):
        try:
            cls = _message_class(msgtype)
            msgdef = full_definition(msgtype)
        except (ValueError, ImportError, AttributeError) as exc:
            raise ParameterError(
                f'recorder: cannot record {topic} as {msgtype!r}: {exc}') from None
        self.writer.add_topic(topic, msgtype, msgdef, offered_qos_profiles=self._offered(topic))

        acking = topic == self.ack_topic

        def on_message(data, topic=topic):
            self.writer.write(topic, self.get_clock().now().nanoseconds, data)
            self.last_message = time.monotonic()
            self.diag.count('recorded')
            if acking:
                msg = deserialize_message(data, cls)
                self.ack_pub.publish(StepAck(header=msg.header, sample_index=msg.sample_index,
                                             node_name=self.get_fully_qualified_name()))
        self.subs[topic] = self.create_subscription(
            cls, topic, on_message, qos.READER_PROFILES[self.p['qos']], raw=True,
            event_callbacks=qos.mismatch_callbacks(self, self.diag, topic, 'subscription'))
        self.diag.set_value('topics', len(self.subs))

    def _discover(self):
        for topic in [t for t in self.pending]:
            infos = self.get_publishers_info_by_topic(topic)
            if infos:
                del self.pending[topic]
                self._subscribe(topic, infos[0].topic_type)

    def finish(self, executor):
        """Drain what is still in flight, then close the bag (metadata.yaml, summary)."""
        start = time.monotonic()
        self.last_message = min(self.last_message, start)
        while (time.monotonic() - self.last_message < self.p['drain_idle_s']
               and time.monotonic() - start < self.p['drain_timeout_s']):
            executor.spin_once(timeout_sec=0.02)
        self.writer.close()
        self.get_logger().info(
            f'closed {self.p["bag_path"]}: {self.writer.message_count} messages')


def main(args=None):
    from his_ros.runner import run
    raise SystemExit(run(RecorderNode, args))


if __name__ == '__main__':
    main()
