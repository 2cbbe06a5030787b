"""The authenticated rig link on the test bed, with an intruder on the rig network (issue 18).

Hosts (network namespaces, his.netbed): ``rigctl`` runs the fake rig (the rig's own
controller: docs/rig-udp-protocol.md, rig side), ``rig`` the rig PC with rig_bridge_node
(driver udp) and a recorder of its /diagnostics, ``intruder`` a host without the key whose
switch port mirrors the rig link. The intruder captures the link, then sends forged
(guessed key), altered (CRC fixed, tag kept), truncated (tag cut off) and replayed
datagrams to both sides; the fake rig is then restarted (a new link epoch) and the
intruder replays the first run's datagrams (stale).

What must hold (receiver checks 5-12): the rig never moves (its largest actuator
displacement stays 0: the bridge holds the start position and every forged command asks
for +50 mm), every attack datagram is counted at the rig by kind (auth, crc, sequence,
unbound/stale; the altered ones fail the tag, not the CRC, which the intruder fixed), and
the bridge counts the bad tags on /diagnostics and trips
``auth_burst``.
"""

import json
import sys
import time
from pathlib import Path

import pytest
from rigutil import diag_values, read_log, rig_key_file
from stackutil import read_bag

from his.netbed.bed import UDP_ONLY_ENV, NetBed, available

pytestmark = pytest.mark.multihost
HERE = Path(__file__).resolve().parent
RIG_PORT, BRIDGE_PORT = 47001, 47002


@pytest.fixture(scope='module')
def bed():
    ok, why = available()
    if not ok:
        pytest.skip(why)
    with NetBed(('rigctl', 'rig', 'intruder'), prefix='hk') as b:
        yield b


def _fake_rig(bed, log, env, out):
    return bed.popen('rigctl', [sys.executable, '-m', 'his.rig.fake_rig', '--listen',
                                f'0.0.0.0:{RIG_PORT}', '--send-to',
                                f'{bed.addr["rig"]}:{BRIDGE_PORT}', '--rate-hz', '200',
                                '--log', log, '--key-file', rig_key_file()], env=env, log=out)


def _intruder(bed, tmp, name, **kw):
    argv = [sys.executable, HERE / 'intruder.py', '--rig', f'{bed.addr["rigctl"]}:{RIG_PORT}',
            '--bridge', f'{bed.addr["rig"]}:{BRIDGE_PORT}', '--out', tmp / f'{name}.json']
    for k, v in kw.items():
        argv += [f'--{k.replace("_", "-")}', v]
    return bed.popen('intruder', argv, log=tmp / f'{name}.log')


def test_intruder_never_moves_the_rig(bed, ros_env, tmp_path):
    env = dict(ros_env, **UDP_ONLY_ENV)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'     # the bridge's DDS stays on its host
    bag = tmp_path / 'bag'
    rec = bed.popen('rig', ['recorder', '--ros-args', '-r', '__node:=rig_recorder', '-p',
                            f'bag_path:={bag}', '-p', 'overwrite:=true', '-p',
                            'topics:=[/diagnostics=diagnostic_msgs/msg/DiagnosticArray]'],
                    env=env, log=tmp_path / 'rec.log')
    bridge = bed.popen('rig', [
        'rig_bridge_node', '--ros-args', '-r', '__node:=rig_bridge', '-p', 'driver:=udp',
        '-p', 'rate_hz:=200.0', '-p', f'udp.rig_host:={bed.addr["rigctl"]}',
        '-p', f'udp.rig_port:={RIG_PORT}', '-p', 'udp.local_host:=0.0.0.0',
        '-p', f'udp.local_port:={BRIDGE_PORT}', '-p', f'udp.key_file:={rig_key_file()}',
        '-p', 'watchdog.period_s:=0.3', '-p', 'watchdog.auto_rearm_s:=0.5',
        '-p', 'diagnostics_period_s:=0.5'], env=env, log=tmp_path / 'bridge.log')
    log1, log2 = tmp_path / 'rig1.jsonl', tmp_path / 'rig2.jsonl'
    rig = _fake_rig(bed, log1, env, tmp_path / 'rig1.out')
    bed.mirror('intruder')
    # the link is up once the rig has been commanded (first_command in its log)
    end = time.monotonic() + 60
    while time.monotonic() < end and not any(
            e['event'] == 'first_command' for e in (read_log(log1) if log1.exists() else [])):
        time.sleep(0.2)
    assert bridge.poll() is None, bridge.log.read_text()[-3000:]
    att = _intruder(bed, tmp_path, 'attack1', capture_s=2.0, attack_s=2.0,
                    save=tmp_path / 'capture.json')
    assert att.wait(60) == 0, att.log.read_text()
    rig.send_signal(2)
    assert rig.wait(20) == 0, rig.log.read_text()[-2000:]
    rig = _fake_rig(bed, log2, env, tmp_path / 'rig2.out')       # a new rig epoch
    time.sleep(2.0)
    att2 = _intruder(bed, tmp_path, 'attack2', capture_s=0, attack_s=1.5,
                     replay_from=tmp_path / 'capture.json')
    assert att2.wait(60) == 0, att2.log.read_text()
    rig.send_signal(2)
    assert rig.wait(20) == 0, rig.log.read_text()[-2000:]
    for proc in (bridge, rec):
        proc.send_signal(2)
        assert proc.wait(30) == 0, proc.log.read_text()[-3000:]

    sent1 = json.loads((tmp_path / 'attack1.json').read_text())
    sent2 = json.loads((tmp_path / 'attack2.json').read_text())
    assert sent1['captured'] > 100, sent1                     # the mirror worked
    assert all(sent1['sent'][k] > 0 for k in ('forged', 'altered', 'truncated', 'replayed')), \
        sent1
    assert sent2['sent']['stale'] > 0, sent2
    s1 = [e for e in read_log(log1) if e['event'] == 'summary'][-1]
    s2 = [e for e in read_log(log2) if e['event'] == 'summary'][-1]
    # the rig never moved: the bridge holds 0, every forged command asked for +50 mm
    assert s1['max_abs_position_m'] == 0.0 and s2['max_abs_position_m'] == 0.0, (s1, s2)
    e1, e2 = s1['rx_errors'], s2['rx_errors']
    assert e1['auth'] > 0, e1                         # forged, altered (CRC fixed), truncated
    assert e1['sequence'] > 0, e1                             # replayed within the run
    assert e2['unbound'] + e2['stale_epoch'] > 0, e2          # the first run's datagrams
    assert s1['commands'] > 50 and s2['commands'] > 50        # the bridge's own got through
    # the bridge: bad tags counted and diagnosed, a burst tripped the watchdog
    st = diag_values(read_bag(bag).get('/diagnostics', []), '/rig_bridge')
    assert st, 'no /rig_bridge diagnostics recorded'
    last = st[-1][2]
    assert int(last['link_auth_errors']) > 0, last
    assert int(last.get('udp_drop_key_id', 0)) + int(last.get('udp_drop_tag_missing', 0)) > 0
    assert int(last['trip_auth_burst']) >= 1, last
    assert last.get('link_last_auth_error'), last               # why the last tag failed
