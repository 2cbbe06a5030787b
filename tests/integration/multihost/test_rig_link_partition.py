"""The rig link cut between two hosts of the test bed, then rejoined (issue 18).

Hosts (network namespaces, his.netbed): ``rigctl`` runs the fake rig (the rig's own
controller, his.rig.fake_rig), ``rig`` the rig PC with rig_bridge_node (driver udp, the
authenticated link) and a recorder of its measurements, applied commands and
/diagnostics. The bed's switch cuts rigctl|rig for 1.5 s (15 watchdog periods), then
joins them again.

What must hold, judged on the bridge's own stamps (so a loaded machine that runs the
bridge late changes no verdict):

- every command the bridge sent more than one watchdog period (+ two cycles) after the
  last sensor frame it had received was not an armed one: the safe state within the
  watchdog, whatever the reason code (stale or link_lost), and the trip is counted;
- after the rejoin the first command the rig hears is SAFE (never a stale active one), the
  sensor frames come back, and once the link has been healthy for ``auto_rearm_s`` the
  bridge re-arms by itself (holding the measured position): nothing is restarted.
"""

import sys
import time

import numpy as np
import pytest
from rigutil import diag_values, read_log, rig_key_file, stamp_s
from stackutil import read_bag

from his.netbed.bed import UDP_ONLY_ENV, NetBed, available

pytestmark = pytest.mark.multihost
RIG_PORT, BRIDGE_PORT = 47011, 47012
PERIOD_S = 0.1           # watchdog.period_s
RATE_HZ = 200.0          # bridge cycle rate
REARM_S = 0.5            # watchdog.auto_rearm_s
CUT_S = 1.5
ARMED = ('active', 'holding')
TOPICS = ('/diagnostics=diagnostic_msgs/msg/DiagnosticArray,'
          '/his/rig/applied_command=his_msgs/msg/RigCommand,'
          '/his/suspension_measurement=his_msgs/msg/SuspensionMeasurement')


@pytest.fixture(scope='module')
def cut_run(ros_env, tmp_path_factory):
    ok, why = available()
    if not ok:
        pytest.skip(why)
    tmp = tmp_path_factory.mktemp('rig_cut')
    env = dict(ros_env, **UDP_ONLY_ENV)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'     # the bridge's DDS stays on its host
    bag, log = tmp / 'bag', tmp / 'rig.jsonl'
    with NetBed(('rigctl', 'rig'), prefix='hc') as bed:
        rec = bed.popen('rig', ['recorder', '--ros-args', '-r', '__node:=rig_recorder',
                                '-p', f'bag_path:={bag}', '-p', 'overwrite:=true',
                                '-p', f'topics:=[{TOPICS}]'], env=env, log=tmp / 'rec.log')
        bridge = bed.popen('rig', [
            'rig_bridge_node', '--ros-args', '-r', '__node:=rig_bridge', '-p', 'driver:=udp',
            '-p', f'rate_hz:={RATE_HZ}', '-p', f'udp.rig_host:={bed.addr["rigctl"]}',
            '-p', f'udp.rig_port:={RIG_PORT}', '-p', 'udp.local_host:=0.0.0.0',
            '-p', f'udp.local_port:={BRIDGE_PORT}', '-p', f'udp.key_file:={rig_key_file()}',
            '-p', f'watchdog.period_s:={PERIOD_S}', '-p', f'watchdog.auto_rearm_s:={REARM_S}',
            '-p', 'diagnostics_period_s:=0.5'], env=env, log=tmp / 'bridge.log')
        rig = bed.popen('rigctl', [sys.executable, '-m', 'his.rig.fake_rig', '--listen',
                                   f'0.0.0.0:{RIG_PORT}', '--send-to',
                                   f'{bed.addr["rig"]}:{BRIDGE_PORT}', '--rate-hz', '200',
                                   '--log', log, '--key-file', rig_key_file()],
                        env=env, log=tmp / 'rig.out')
        end = time.monotonic() + 90
        while time.monotonic() < end and not any(
                e['event'] == 'first_command' for e in (read_log(log) if log.exists() else [])):
            assert bridge.poll() is None, bridge.log.read_text()[-3000:]
            time.sleep(0.2)
        time.sleep(REARM_S + 1.0)                 # armed (holding) before the cut
        cut = {'wall': time.time(), 'mono': time.monotonic()}
        bed.partition('rigctl', 'rig')
        time.sleep(CUT_S)
        bed.partition('rigctl', 'rig', down=False)
        heal = {'wall': time.time(), 'mono': time.monotonic()}
        time.sleep(REARM_S + 2.5)
        for proc in (rig, bridge, rec):
            proc.send_signal(2)
            assert proc.wait(30) == 0, proc.log.read_text()[-3000:]
    msgs = read_bag(bag)
    return {'cut': cut, 'heal': heal, 'log': read_log(log),
            'applied': [(stamp_s(m), m.bridge_state, m.safe_reason)
                        for m in msgs['/his/rig/applied_command']],
            'meas': np.array(sorted(stamp_s(m) for m in msgs['/his/suspension_measurement'])),
            'diag': diag_values(msgs.get('/diagnostics', []), '/rig_bridge')}


def test_safe_within_the_watchdog_while_the_link_is_cut(cut_run):
    applied, meas = cut_run['applied'], cut_run['meas']
    t_cut, t_heal = cut_run['cut']['wall'], cut_run['heal']['wall']
    before = [a for a in applied if a[0] < t_cut]
    assert before and before[-1][1] in ARMED, before[-3:]
    bound = PERIOD_S + 2.0 / RATE_HZ + 1e-3
    during = [a for a in applied if t_cut <= a[0] <= t_heal]
    overdue = [(t, state) for t, state, _ in during
               if t - meas[max(np.searchsorted(meas, t, side='right') - 1, 0)] > bound]
    assert overdue, 'the cut never made the sensor stream overdue'
    assert all(state not in ARMED for _, state in overdue), overdue[:5]
    reasons = {r for _, s, r in during if s == 'safe'}
    assert reasons & {'stale', 'link_lost'}, reasons
    final = cut_run['diag'][-1][2]
    assert int(final['trip_stale']) + int(final['trip_link_lost']) >= 1, final


def test_after_the_rejoin_the_rig_hears_safe_first_and_the_bridge_rearms(cut_run):
    t_cut = cut_run['cut']['mono']
    modes = [e for e in cut_run['log'] if e['event'] == 'mode' and e['t'] > t_cut]
    assert modes and modes[0]['mode'] == 0, modes[:3]              # MODE_SAFE first
    assert modes[-1]['mode'] == 1, modes                            # MODE_ACTIVE again
    assert cut_run['meas'][-1] > cut_run['heal']['wall'] + 1.0      # frames came back
    applied = cut_run['applied']
    after = [a for a in applied if a[0] > cut_run['heal']['wall']]
    rearmed = [t for t, s, _ in after if s in ARMED]
    assert rearmed, after[-3:]
    # re-armed on its own, once the link had been healthy for auto_rearm_s
    assert rearmed[0] - cut_run['heal']['wall'] >= REARM_S - 0.05, rearmed[0]
