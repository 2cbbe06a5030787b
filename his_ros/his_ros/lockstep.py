"""The lock-step rules of a stack, in one place: the leader waits, each participant acks.

- :class:`StepAcker` (participant: mem_node, nn_node, the supervisor, the controller, the
  recorder): after it has handled sample k it publishes a StepAck (``node_name`` its fully
  qualified name, ``sample_index`` k, the header of the sample) on :data:`ACK_TOPIC`.
- :class:`AckBarrier` (leader: plant_node, bag_player): after publishing sample k it waits
  until every configured participant has acknowledged k (or a later sample), serving its
  executor meanwhile, up to a timeout; before the first sample it waits until each
  participant's StepAck publisher has matched (:meth:`AckBarrier.publishers_matched`), so
  no early acknowledgement is lost.
"""

import time

from his_msgs.msg import StepAck
from his_ros import qos

#: The StepAck topic (QoS ``qos.ACK``).
ACK_TOPIC = '/his/step_ack'


class StepAcker:
    """Participant side: ``ack(header, sample_index)`` publishes the StepAck (no-op if off).

    Parameters
    ----------
    node : rclpy.node.Node
    enabled : bool
        False = not in lock-step: no publisher, :meth:`ack` does nothing.
    """

    def __init__(self, node, enabled):
        self.enabled = bool(enabled)
        self.pub = node.create_publisher(StepAck, ACK_TOPIC, qos.ACK) if enabled else None
        self.name = node.get_fully_qualified_name()

    def ack(self, header, sample_index):
        """Acknowledge sample ``sample_index`` (header copied from the sample).

        A new message each time: callbacks of a multi-threaded executor may ack at once.
        """
        if self.pub is not None:
            msg = StepAck(node_name=self.name, sample_index=sample_index)
            # the header of an rclpy message or of a his_ros.cdr record
            msg.header.stamp.sec, msg.header.stamp.nanosec = (header.stamp.sec,
                                                              header.stamp.nanosec)
            msg.header.frame_id = header.frame_id
            self.pub.publish(msg)


class AckBarrier:
    """Leader side: which participants have acknowledged which sample, and the wait for it.

    Parameters
    ----------
    node : rclpy.node.Node
    participants : iterable of str
        Fully qualified node names; empty entries are ignored.
    enabled : bool
        False = no subscription, the barrier is always open.
    diagnostics : his_ros.diagnostics.NodeDiagnostics, optional
        Counts QoS mismatches and lost acknowledgements of the StepAck subscription
        (:func:`his_ros.qos.mismatch_callbacks`).
    """

    def __init__(self, node, participants, enabled=True, diagnostics=None):
        self.node = node
        self.participants = {n for n in participants if n} if enabled else set()
        self.acked = {}
        if self.participants:
            events = (None if diagnostics is None else
                      qos.mismatch_callbacks(node, diagnostics, ACK_TOPIC, 'subscription'))
            node.create_subscription(StepAck, ACK_TOPIC, self._on_ack, qos.ACK,
                                     event_callbacks=events)

    def _on_ack(self, msg):
        if msg.sample_index >= self.acked.get(msg.node_name, -1):
            self.acked[msg.node_name] = msg.sample_index

    def reset(self):
        """Forget every acknowledgement (a new pass over the same sample indices)."""
        self.acked.clear()

    def missing(self, index):
        """Sorted names of the participants that have not acknowledged sample ``index``."""
        return sorted(n for n in self.participants if self.acked.get(n, -1) < index)

    def publishers_matched(self):
        """(ok, have): every participant's StepAck publisher is matched (``have`` of them)."""
        have = self.node.count_publishers(ACK_TOPIC)
        return have >= len(self.participants), have

    def wait(self, executor, index, timeout_s, stop, also=None):
        """Serve ``executor`` until sample ``index`` is acknowledged by every participant.

        Parameters
        ----------
        executor : rclpy executor
        index : int
        timeout_s : float
            Longest wall wait (s).
        stop : his_ros.runner stop flag
            A requested stop ends the wait (returns None).
        also : callable, optional
            ``also() -> list of str``: further inputs sample ``index`` waits for (e.g. the
            plant's ServoCommand / CircuitConfig); empty = present.

        Returns
        -------
        None when acknowledged (or stopped), else the list of what was missing at the
        timeout (the caller reports it and stops).
        """
        deadline = time.monotonic() + timeout_s
        acked, parts = self.acked, self.participants
        while any(acked.get(n, -1) < index for n in parts) or (also is not None and also()):
            executor.spin_once(timeout_sec=0.005)
            if stop:
                return None
            if time.monotonic() > deadline:
                return self.missing(index) + (also() if also is not None else [])
        executor.spin_once(timeout_sec=0)
        return None

    def await_step(self, executor, index, timeout_s, stop, diag, also=None):
        """:meth:`wait`, and on a timeout report what was missing on ``diag`` (ERROR) and
        request the stop ('ack timeout'). True when the step may go on."""
        missing = self.wait(executor, index, timeout_s, stop, also)
        if missing:
            diag.set_error(f'lock-step: no StepAck for sample {index} from {missing} '
                           f'within {timeout_s} s; stopping')
            stop.request('ack timeout')
            return False
        return True
