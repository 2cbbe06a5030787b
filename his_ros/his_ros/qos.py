"""QoS profiles of the stack's topics, and QoS-mismatch detection.

| profile   | reliability | durability      | history       | used for                        |
|-----------|-------------|-----------------|---------------|---------------------------------|
| LOCKSTEP  | reliable    | transient local | keep last 1000| state/measurement/energy, lock-step |
| SENSOR    | best effort | volatile        | keep last 5   | the same topics in real time    |
| STATUS    | reliable    | transient local | keep last 1   | /his/run_status (late joiners)  |
| ACK       | reliable    | volatile        | keep last 100 | /his/step_ack                   |

Lock-step writers keep a 1000-sample transient-local history, but the stack's own readers
(``LOCKSTEP_READER``) are volatile, so that they also match reliable volatile writers (a
replayed bag, another vendor's node). A volatile reader receives nothing published before
it matched: in lock-step, the plant therefore waits until every participant is matched
(``lockstep.participants``, ``min_subscribers``) before the first sample, and then for every
participant's StepAck of each sample, so nothing is published before it can be read. A
reader that wants the history (a late ``ros2 bag record``) can ask for transient local.
"""

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

LOCKSTEP = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL,
                      history=HistoryPolicy.KEEP_LAST, depth=1000)
SENSOR = qos_profile_sensor_data
STATUS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL,
                    history=HistoryPolicy.KEEP_LAST, depth=1)
ACK = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                 history=HistoryPolicy.KEEP_LAST, depth=100)
#: Subscriber side of lock-step topics: volatile, so it also matches SENSOR-less writers
#: that are reliable but volatile.
LOCKSTEP_READER = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE,
                             history=HistoryPolicy.KEEP_LAST, depth=1000)

#: Reliable volatile reader for low-rate status and event topics in a best-effort stack (the
#: recorder's ``reliable_topics``): matches STATUS, ACK and default (reliable) writers.
EVENT_READER = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE,
                          history=HistoryPolicy.KEEP_LAST, depth=100)

PROFILES = {'lockstep': LOCKSTEP, 'sensor': SENSOR}
READER_PROFILES = {'lockstep': LOCKSTEP_READER, 'sensor': SENSOR}


def qos_to_dict(qos):
    """A QoS profile as rosbag2 writes it into ``offered_qos_profiles``."""
    def dur(d):
        sec, nsec = divmod(int(d.nanoseconds), 1_000_000_000)
        return {'sec': sec, 'nsec': nsec}
    return {
        'history': int(qos.history), 'depth': int(qos.depth),
        'reliability': int(qos.reliability), 'durability': int(qos.durability),
        'deadline': dur(qos.deadline), 'lifespan': dur(qos.lifespan),
        'liveliness': int(qos.liveliness),
        'liveliness_lease_duration': dur(qos.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions),
    }


def mismatch_callbacks(node, diagnostics, topic, kind):
    """Event callbacks that turn an incompatible-QoS or -type event, and (for a
    subscription) a lost message, into a counted warning.

    Every subscription and publisher of the stack's nodes passes these as
    ``event_callbacks``. A subscription also counts the rmw ``message_lost`` event as
    ``dropped_message_lost`` (warning naming the topic, throttled to one a second): a
    sample the reader never got. Fast DDS raises it, for example, for a zero-length payload
    on a reliable topic, which the reader never receives and which holds back every later
    message until the writer's KEEP_LAST history has pushed it out (docs/rig-bridge.md,
    "Lost input messages"); the event is its only trace at the reader.

    Parameters
    ----------
    node : rclpy.node.Node
    diagnostics : his_ros.diagnostics.NodeDiagnostics
    topic : str
    kind : {'publisher', 'subscription'}
    """
    def on_qos(event):
        diagnostics.count('qos_incompatible', warn=(
            f'{kind} on {topic}: incompatible QoS with a peer (policy '
            f'{event.last_policy_kind}, {event.total_count} total); no data flows on that link'))

    def on_type(event):
        diagnostics.count('type_incompatible', warn=(
            f'{kind} on {topic}: a peer uses an incompatible message type '
            f'({event.total_count} total)'))

    if kind == 'publisher':
        return PublisherEventCallbacks(incompatible_qos=on_qos, incompatible_type=on_type)

    def on_lost(event):
        diagnostics.count('dropped_message_lost', n=event.total_count_change, warn=(
            f'{topic}: {event.total_count_change} message(s) lost before this node could '
            f'take them ({event.total_count} total; e.g. an empty or undeliverable payload: '
            f'the reliable link stalled behind it)'))

    return SubscriptionEventCallbacks(incompatible_qos=on_qos, incompatible_type=on_type,
                                      message_lost=on_lost)


class AdaptiveSubscription:
    """A lock-step subscription created once its publishers are discovered.

    Our lock-step writers keep a transient-local history, but a volatile reader that
    matches a writer after its first samples misses them, and in lock-step a missed sample
    stalls the whole stack (no StepAck for it). So a ``LOCKSTEP_READER`` subscription is
    created only when the topic has publishers, with a transient-local reader if they all
    offer transient local (the history then delivers what was published before the match)
    and a volatile one otherwise (so reliable volatile writers, e.g. another vendor's node,
    still match), as ``ros2 bag record`` adapts to offered QoS. Publishers are polled on
    the steady clock every ``period_s``.
    """

    def __init__(self, node, msg_type, topic, callback, profile, period_s=0.05, **kwargs):
        self.node, self.topic_name = node, topic
        self._args = (msg_type, topic, callback, profile, kwargs)
        self.subscription = None
        self.durability = None
        self._timer = node.create_timer(period_s, self._poll,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._poll()

    def _poll(self):
        if self.subscription is not None:
            return
        msg_type, topic, callback, profile, kwargs = self._args
        infos = self.node.get_publishers_info_by_topic(topic)
        if not infos:
            return
        tl = DurabilityPolicy.TRANSIENT_LOCAL
        durability = (tl if all(i.qos_profile.durability == tl for i in infos)
                      else DurabilityPolicy.VOLATILE)
        reader = QoSProfile(reliability=profile.reliability, history=profile.history,
                            depth=profile.depth, durability=durability)
        self.durability = durability
        self.subscription = self.node.create_subscription(msg_type, topic, callback, reader,
                                                          **kwargs)
        self._timer.cancel()


def subscribe(node, msg_type, topic, callback, profile, **kwargs):
    """``node.create_subscription``, adapted to the publishers for lock-step readers.

    With ``LOCKSTEP_READER`` returns an :class:`AdaptiveSubscription`; any other profile
    subscribes at once and returns the rclpy subscription.
    """
    if profile is LOCKSTEP_READER:
        return AdaptiveSubscription(node, msg_type, topic, callback, profile, **kwargs)
    return node.create_subscription(msg_type, topic, callback, profile, **kwargs)
