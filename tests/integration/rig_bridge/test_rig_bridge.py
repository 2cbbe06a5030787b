"""rig_bridge_node (driver udp) against the fake rig process, with injected faults.

One session: recorder, bridge, then the fake rig (so the bag holds the rig's frames from
sequence 0). The fake rig injects, one after another, packet loss, reordering, corrupt
CRCs, delayed packets and a link-down; the bridge re-arms itself (watchdog.auto_rearm_s)
between them. For every fault: the bridge does not crash, it reaches a safe state while
the fault lasts (whatever the reason code: on a loaded machine a starved process can
trip for another reason first), it never commands ACTIVE more than one watchdog period
after the last sensor frame it received, /diagnostics reports the trips, and the bag
holds every sensor frame sent since the rig came up (first fault) or since the previous
fault settled, up to the fault.

These are behaviour checks, measured on the bridge's own clock, so they hold under CPU
load (issue 14, 4: checked with a busy loop on each core); how fast the safe state comes
is a timing goal, measured by ``bench/bench_rig_bridge.py``.
"""

import time

import numpy as np
import pytest
import rclpy
from rigutil import (
    bridge_key_args,
    diag_values,
    fake_rig_cmd,
    read_log,
    recorder_cmd,
    stamp_s,
    wait_for,
)
from stackutil import read_bag, start_node, stop_node

from his.rig.fake_rig import free_udp_ports

PERIOD_S = 0.2          # watchdog.period_s
RATE_HZ = 250.0         # bridge cycle rate
RIG_HZ = 200.0          # fake rig sensor rate
FAULT_S = 0.8           # each fault lasts four watchdog periods
FAULTS = [                               # (fake-rig fault, watchdog reasons expected)
    ('loss@2.0+0.8', {'stale'}),
    ('reorder@5.0+0.8', {'sequence_burst'}),
    ('crc@8.0+0.8', {'crc_burst'}),
    ('delay@11.0+0.8:0.4', {'stale', 'delayed'}),
    ('link_down@14.0+0.8', {'link_lost'}),
]
END_S = 16.0
ARMED = ('active', 'holding')


def bridge_cmd(rig_port, local_port, extra=()):
    return ['rig_bridge_node', '--ros-args', '-r', '__node:=rig_bridge', '-p', 'driver:=udp',
            '-p', f'rate_hz:={RATE_HZ}', '-p', f'udp.rig_port:={rig_port}',
            '-p', f'udp.local_port:={local_port}', '-p', f'watchdog.period_s:={PERIOD_S}',
            '-p', 'watchdog.auto_rearm_s:=0.6', '-p', 'qos:=lockstep', *bridge_key_args(),
            *extra]


def _subscribers(node, topic):
    return node.count_subscribers(topic)


@pytest.fixture(scope='module')
def fault_session(ros_env, tmp_path_factory):
    tmp = tmp_path_factory.mktemp('rig_faults')
    rig_port, local_port = free_udp_ports(2)
    bag = tmp / 'bag'
    rec = start_node(recorder_cmd(bag), ros_env, tmp / 'recorder.log')
    br = start_node(bridge_cmd(rig_port, local_port), ros_env, tmp / 'bridge.log')
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('rig_fault_probe')
    try:
        ok = wait_for(lambda: _subscribers(node, '/his/rig/applied_command') >= 1
                      and node.count_publishers('/his/suspension_measurement') >= 1, 60)
    finally:
        node.destroy_node()
        rclpy.shutdown()
    assert ok, (tmp / 'bridge.log').read_text()[-3000:]
    time.sleep(1.0)       # let the recorder finish matching the bridge's topics
    log = tmp / 'rig.jsonl'
    rig = start_node(fake_rig_cmd(rig_port, local_port, log, [f for f, _ in FAULTS], RIG_HZ,
                             ['--duration', str(END_S + 2.0)]), ros_env, tmp / 'rig.out')
    rig.wait(timeout=END_S + 60)
    bridge_alive = br.poll() is None
    bridge_rc = stop_node(br)[0]
    rec_rc = stop_node(rec)[0]
    return dict(tmp=tmp, bag=bag, log=read_log(log), bridge_alive=bridge_alive,
                bridge_rc=bridge_rc, rec_rc=rec_rc, rig_rc=rig.returncode,
                msgs=read_bag(bag), bridge_log=(tmp / 'bridge.log').read_text())


def _fault_events(log):
    starts = [e for e in log if e['event'] == 'fault_start']
    ends = [e for e in log if e['event'] == 'fault_end']
    assert len(starts) == len(FAULTS), log
    return starts, ends


def test_no_crash(fault_session):
    s = fault_session
    assert s['bridge_alive'], s['bridge_log'][-3000:]
    assert s['bridge_rc'] == 0 and s['rec_rc'] == 0 and s['rig_rc'] == 0, s['bridge_log'][-3000:]
    assert 'Traceback' not in s['bridge_log']


@pytest.mark.parametrize('k', range(len(FAULTS)), ids=[f.split('@')[0] for f, _ in FAULTS])
def test_safe_state_within_one_watchdog_period(fault_session, k):
    starts, ends = _fault_events(fault_session['log'])
    t_fault, t_end = starts[k]['wall'], ends[k]['wall']
    applied = [(stamp_s(m), m.bridge_state, m.safe_reason)
               for m in fault_session['msgs']['/his/rig/applied_command']]
    before = [a for a in applied if a[0] < t_fault]
    during = [a for a in applied if t_fault <= a[0] <= t_end + PERIOD_S]
    assert before, k
    meas = np.array(sorted(stamp_s(m) for m in
                           fault_session['msgs']['/his/suspension_measurement']))
    bound = PERIOD_S + 2.0 / RATE_HZ + 1e-3
    if FAULTS[k][0].split('@')[0] in ('loss', 'crc', 'link_down'):
        # the sensor stream stops: every cycle the bridge ran more than one watchdog
        # period (+ two cycles) after the last sensor frame it read commanded SAFE (both
        # stamped by the bridge; a starved bridge that did not run then sent nothing)
        stale = [(t, state) for t, state, _ in during
                 if t - meas[max(np.searchsorted(meas, t, side='right') - 1, 0)] > bound]
        assert all(state not in ARMED for _, state in stale), (k, stale[:5])
    else:
        # the stream goes on, late or reordered: a safe state is reached while the fault
        # lasts (or the bridge was already safe), whatever the reason code
        states = [before[-1][1]] + [a[1] for a in during]
        assert 'safe' in states, f'fault {k}: never safe ({set(states)})'


def test_fake_rig_received_the_safe_command(fault_session):
    """Cross-check on the rig side (all faults but link-down, during which it is deaf): the
    rig got a SAFE command frame after the fault began, before the next one."""
    log = fault_session['log']
    starts, ends = _fault_events(log)
    modes = [e for e in log if e['event'] == 'mode']
    for k, (fault, _) in enumerate(FAULTS):
        if fault.startswith('link_down'):
            continue
        lo, hi = starts[k]['t'] - PERIOD_S, ends[k]['t'] + 2 * PERIOD_S
        assert any(lo <= e['t'] <= hi and e['mode'] == 0 for e in modes), (fault, modes)


def test_diagnostics_report_every_trip(fault_session):
    st = diag_values(fault_session['msgs']['/diagnostics'])
    assert st, 'no /rig_bridge diagnostics recorded'
    final = st[-1][2]
    trips = sum(int(v) for k, v in final.items() if k.startswith('trip_'))
    assert trips >= len(FAULTS), final                     # whatever the reason codes
    expected = set().union(*(r for _, r in FAULTS))
    assert sum(int(final.get(f'trip_{r}', 0)) for r in expected) >= 3, final
    assert any(level == 2 and 'safe state' in msg for level, msg, _ in st)   # ERROR level
    assert int(final['link_crc_errors']) > 0 and int(final['udp_drop_crc']) > 0
    assert int(final['link_sequence_errors']) > 0


def test_bag_has_every_frame_up_to_each_fault(fault_session):
    starts, ends = _fault_events(fault_session['log'])
    seqs = sorted(m.sample_index for m in fault_session['msgs']['/his/suspension_measurement'])
    have = set(seqs)
    assert len(have) == len(seqs), 'a sensor frame was published twice'
    lo = 0                                   # the rig's first frame (it started last)
    for k, st in enumerate(starts):
        hi = st['next_seq']
        missing = [i for i in range(lo, hi) if i not in have]
        assert not missing, f'fault {k}: frames {missing[:10]}... of [{lo}, {hi}) not in the bag'
        # the next window starts once this fault's delayed frames have drained (0.5 s)
        lo = ends[k]['next_seq'] + int(0.5 * RIG_HZ)
    m = fault_session['msgs']['/his/suspension_measurement'][0]
    assert m.source_id == 'rig:six_channel' and all(m.deflection_valid)
