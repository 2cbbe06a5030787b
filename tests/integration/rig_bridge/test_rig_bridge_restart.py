"""Restarting the bridge and the rig mid-run (issue 13, 5): the link epoch resynchronises
both sides at once, and neither restart moves the rig.

The fake rig and rig_bridge_node (driver udp) run; the operator sends a set-point. Then
the bridge is stopped and a new one started on the same ports: the rig recognises the new
epoch at once (the old receiver dropped a restarted bridge's frames as reordered for
~12 s), and the new bridge holds where the rig is. Then the rig is restarted: the bridge
counts the peer restart, drops nothing as reordered, goes safe (the rig's state is new),
re-arms itself and holds where the new rig is until the next command.
"""

import time

import numpy as np
import rclpy
from rigutil import Operator, bridge_key_args, fake_rig_cmd, read_log
from stackutil import start_node, stop_node

from his.rig.fake_rig import free_udp_ports

SET = 0.004          # m, the operator's post set-point


def _bridge(ports, env, log):
    return start_node(['rig_bridge_node', '--ros-args', '-r', '__node:=rig_rs',
                       '-p', 'driver:=udp', '-p', 'rate_hz:=200.0',
                       '-p', f'udp.rig_port:={ports[0]}', '-p', f'udp.local_port:={ports[1]}',
                       '-p', 'watchdog.period_s:=0.3', '-p', 'watchdog.auto_rearm_s:=0.5',
                       '-p', 'qos:=lockstep', *bridge_key_args()], env, log)


def test_restart_bridge_then_rig(ros_env, in_domain, tmp_path):
    ports = free_udp_ports(2)
    log1, log2 = tmp_path / 'rig1.jsonl', tmp_path / 'rig2.jsonl'
    rig = start_node(fake_rig_cmd(*ports, log1, rate_hz=200.0), ros_env, tmp_path / 'rig1.out')
    br = _bridge(ports, ros_env, tmp_path / 'bridge1.log')
    rclpy.init()
    node = rclpy.create_node('rig_restart_operator')
    op = Operator(node, 'rig_rs')
    try:
        assert op.wait_state('active', 60), (tmp_path / 'bridge1.log').read_text()[-3000:]
        op.send(post=(SET,) * 4)
        assert op.spin_until(lambda: abs(op.applied.post_position[0] - SET) < 1e-9, 10)
        op.spin_until(lambda: False, 1.5)
        last_cycle = op.applied.cycle
        # -- the bridge restarts ------------------------------------------------------
        assert stop_node(br)[0] == 0
        t_restart = time.monotonic()
        br = _bridge(ports, ros_env, tmp_path / 'bridge2.log')
        assert op.spin_until(lambda: op.applied.cycle < last_cycle           # the new one
                             and op.state()[0] == 'active', 60), \
            (tmp_path / 'bridge2.log').read_text()[-3000:]
        # the new bridge holds where the rig is (no command yet), not at 0
        first = np.asarray(op.applied.post_position)
        np.testing.assert_allclose(first, SET, atol=1e-6)
        ev = read_log(log1)
        restarts = [e for e in ev if e['event'] == 'peer_restart' and e['t'] >= t_restart]
        assert len(restarts) == 1, ev[-5:]
        # the rig follows the new bridge's frames at once (ACTIVE again, cmd_echo new)
        assert op.spin_until(lambda: any(e['event'] == 'mode' and e['mode'] == 1
                                         and e['t'] > restarts[0]['t']
                                         for e in read_log(log1)), 10)
        # -- the rig restarts ---------------------------------------------------------
        assert stop_node(rig)[0] == 0
        summary = [e for e in read_log(log1) if e['event'] == 'summary'][-1]
        assert summary['rx_errors']['sequence'] == 0, summary      # nothing as reordered
        rig = start_node(fake_rig_cmd(*ports, log2, rate_hz=200.0), ros_env, tmp_path / 'rig2.out')
        assert op.spin_until(lambda: int(op.diag.get('link_peer_restarts', 0)) >= 1, 30), \
            op.diag
        assert op.wait_state('holding', 30), op.state()
        assert int(op.diag.get('udp_drop_sequence_old', 0)) == 0, op.diag
        # the new rig starts at 0: the bridge holds there, it does not drive it to SET
        assert op.spin_until(lambda: np.allclose(op.applied.post_position, 0.0, atol=1e-6), 5)
        op.spin_until(lambda: False, 1.0)
        assert op.state()[0] == 'holding'
        np.testing.assert_allclose(op.applied.post_position, 0.0, atol=1e-6)
        op.send(post=(SET,) * 4)                                   # a new command
        assert op.wait_state('active', 10)
        assert op.spin_until(lambda: abs(op.applied.post_position[0] - SET) < 1e-9, 10)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        assert stop_node(br)[0] == 0
        stop_node(rig)[0]
    assert 'Traceback' not in (tmp_path / 'bridge2.log').read_text()

