"""The closed loop split over three hosts of the network-namespace test bed (issue 18).

stacks/closed_loop_multihost.yaml (lock-step) and stacks/closed_loop_realtime_multihost.yaml
(real time), each host started with ``his launch STACK --host H`` in its namespace: rig
(plant), control (mem, supervisor, controller), operator (recorder). DDS: Fast DDS over
UDPv4 only with config/dds/fastdds_multihost.xml (docs/deployment.md), through the bed's
emulated switch (his.netbed.switch): the switch's counters prove the traffic crossed it.

- Lock-step, static peers, multicast blocked, every link 5 % loss, 5 ms +/- 2 ms delay,
  5 % reordering: no sample is lost (every index 0..N-1 of every loop topic is in the
  bag), only the run is slower (bench/bench_multihost_latency.py measures by how much).
- Lock-step, the Fast DDS discovery server on the control host instead (multicast
  blocked, no static peers), 1 % loss on every link: the same.
- Real time, multicast discovery: a partition of rig from control (2.5 s), then of
  control from operator (1.5 s), then rejoin: the plant counts its commands stale (zero
  force after actuation.timeout_s: its fail-safe), the supervisor trips its watchdog and
  goes fail-safe, the recorder counts the missing samples as gaps, and after each rejoin
  the commands come back without restarting anything.
- Real time: the control host's processes are killed (SIGKILL) and started again: the
  plant runs on with stale (zero) commands, counted, and the restarted nodes close the
  loop again.
- Mismatched ROS_DOMAIN_ID between the rig and the other hosts: the plant sees no peer and
  says so, exit 1, within its lockstep.start_timeout_s; never an endless wait.

Behaviour only (the machine is loaded): figures are in the bench and docs/deployment.md.
"""

import os
import time

import numpy as np
import pytest
from rigutil import diag_values
from stackutil import read_bag

from his.netbed.bed import NetBed, available
from his.netbed.split import (
    HOSTS,
    REPO,
    SplitRun,
    arrivals,
    dds_env,
    domain_for,
    start_discovery_server,
)

HERE = REPO / 'tests' / 'integration' / 'multihost'

pytestmark = pytest.mark.multihost
LOCKSTEP = REPO / 'stacks' / 'closed_loop_multihost.yaml'
REALTIME = REPO / 'stacks' / 'closed_loop_realtime_multihost.yaml'
LOOP_TOPICS = ('/his/vehicle_state', '/his/mode_energy', '/his/circuit_config',
               '/his/servo_command')
GAP_TOPICS = "recorder.gap_topics=['/his/vehicle_state','/his/servo_command']"
#: The real-time runs at 250 Hz, not the stack's 1 kHz: on the 2 shared cores of CI (load
#: average 12-27 while these tests were written) a 1 kHz Python plant falls seconds behind
#: the wall clock with or without a network between the hosts, and the control nodes then
#: drop every sample as late (max_age_s): nothing left to see a partition in.
RT_RATE = ['plant.dt_s=0.004', 'plant.realtime.max_lag_s=0.1']


@pytest.fixture(scope='module')
def bed():
    ok, why = available()
    if not ok:
        pytest.skip(why)
    with NetBed(HOSTS, prefix='hm') as b:
        yield b


def _last(diag, name):
    st = diag_values(diag, name)
    return st[-1][2] if st else {}


def _lockstep_loses_no_sample(bed, env, tmp_path):
    """The lock-step loop over the bed as it is set: every host exits 0, the links' faults
    were there (losses, multicast blocked) and the data crossed them, and every index of
    every loop topic is in the bag, in order."""
    duration, dt = 0.2, 0.001
    n = int(round(duration / dt)) + 1
    run = SplitRun(bed, LOCKSTEP, env, [f'plant.duration_s={duration}',
                                        f'recorder.bag_path={tmp_path / "bag"}'], tmp_path)
    run.start_all()
    codes, wall = run.finish(240)
    stats = bed.stats()
    bed.reset()
    # a host's launcher that did not stop within SplitRun.stop's 30 s after SIGINT was
    # killed (code None): its log says how far it got (seen once in a fresh-clone run: the
    # control host logged nothing after its nodes' start-up lines)
    assert codes == {'rig': 0, 'control': 0, 'operator': 0}, (
        codes, {h: run.log(h)[-2000:] for h, c in codes.items() if c != 0})
    for link, c in stats.items():          # the faults were there and the data crossed them
        assert c.get('lost', 0) > 0 and c.get('forwarded', 0) > 100, (link, c)
        assert c.get('multicast_blocked', 0) > 0, (link, c)
    msgs = read_bag(tmp_path / 'bag')
    for topic in LOOP_TOPICS:
        idx = [m.sample_index for m in msgs.get(topic, [])]
        assert idx == list(range(n)), f'{topic}: {len(idx)} of {n} samples, in order'


def test_lockstep_static_peers_lossy_links_lose_no_sample(bed, tmp_path):
    bed.reset()
    bed.set_all(multicast=False, loss=0.05, delay_s=0.005, jitter_s=0.002, reorder=0.05)
    env = dds_env(os.environ, domain_for(1), 'static', list(bed.addr.values()))
    _lockstep_loses_no_sample(bed, env, tmp_path)


def test_lockstep_discovery_server_lossy_links_lose_no_sample(bed, tmp_path):
    """Discovery through the Fast DDS discovery server on the control host (no multicast,
    no static peers: with multicast blocked nothing else can match the hosts), 1 % loss
    on every link."""
    bed.reset()
    bed.set_all(multicast=False, loss=0.01)
    server, peers = start_discovery_server(bed, 'control', tmp_path / 'discovery_server.log')
    env = dds_env(os.environ, domain_for(5), 'server', peers)
    try:
        _lockstep_loses_no_sample(bed, env, tmp_path)
    finally:
        server.send_signal(2)
        server.wait(10)


def _wait_for_run(bed, env, tmp_path):
    """Block until the plant reports RUNNING (run_probe.py on the operator host); return
    the probe's wall time of it (read as soon as printed: the probe's DDS teardown takes
    seconds on a loaded machine)."""
    import subprocess
    import sys
    probe = subprocess.Popen(bed.argv('operator', [sys.executable, HERE / 'run_probe.py',
                                                   '180']),
                             env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                             text=True)
    bed.procs.append(probe)                  # reaped by bed.close() at the latest
    line = probe.stdout.readline()
    assert line.startswith('RUNNING'), line
    return float(line.split()[1])


def _stamp(m):
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9


def test_realtime_partitions_then_rejoin(bed, tmp_path):
    """Partition rig|control, rejoin, partition control|operator, rejoin."""
    bed.reset()
    env = dds_env(os.environ, domain_for(2), 'multicast')
    run = SplitRun(bed, REALTIME, env, ['plant.duration_s=10.0', GAP_TOPICS, *RT_RATE,
                                        f'recorder.bag_path={tmp_path / "bag"}'], tmp_path)
    run.start_all()
    t0 = _wait_for_run(bed, env, tmp_path)
    time.sleep(1.0)
    cut1 = time.time()
    bed.partition('rig', 'control')
    time.sleep(2.5)
    bed.partition('rig', 'control', down=False)
    heal1 = time.time()
    time.sleep(1.0)
    cut2 = time.time()
    bed.partition('control', 'operator')
    time.sleep(1.5)
    bed.partition('control', 'operator', down=False)
    heal2 = time.time()
    codes, _ = run.finish(120)
    assert codes == {'rig': 0, 'control': 0, 'operator': 0}, (codes, run.log('control')[-3000:])
    msgs = read_bag(tmp_path / 'bag')
    diag = msgs.get('/diagnostics', [])
    plant, sup, rec = _last(diag, '/plant'), _last(diag, '/supervisor'), _last(diag, '/recorder')
    # the plant's fail-safe: commands older than actuation.timeout_s give zero force
    assert int(plant.get('actuation_stale', 0)) > 0, plant
    # the supervisor went fail-safe (its watchdog_s: no mode sample; or the controller's
    # heartbeat lost) during the rig|control partition
    assert int(sup.get('watchdog', 0)) >= 1 or 'no heartbeat' in sup.get('faults', ''), sup
    # the recorder counted what the control|operator partition kept from it
    assert int(rec.get('gaps', 0)) >= 1, rec
    assert int(rec.get('gap_samples /his/servo_command', 0)) >= 100, rec   # ~1.5 s at 250 Hz
    # recovery: commands from the control host reach the operator after each rejoin
    servo = [t for t, _ in arrivals(tmp_path / 'bag', '/his/servo_command')]
    span = (f'run at {t0 % 1000:.2f}, cut {cut1 % 1000:.2f}..{heal1 % 1000:.2f}, '
            f'{cut2 % 1000:.2f}..{heal2 % 1000:.2f}; commands arrived '
            f'{servo[0] % 1000:.2f}..{servo[-1] % 1000:.2f}')
    assert any(heal1 + 0.1 < t < cut2 for t in servo), 'no command after the first rejoin: ' + span
    assert any(t > heal2 + 0.1 for t in servo), 'no command after the second rejoin'
    state = [t for t, _ in arrivals(tmp_path / 'bag', '/his/vehicle_state')]
    assert any(cut2 < t < heal2 for t in state)     # rig -> operator stayed up
    assert np.all(np.diff([m.sample_index for m in msgs['/his/vehicle_state']]) > 0)
    # the last command before the cut and the first after the rejoin, at the recorder
    before = max(t for t in servo if t < cut1 + 0.2)
    print(f'\nfigures: running at {t0:.3f}, cut1 +{cut1 - t0:.2f} s; last servo command '
          f'{before - cut1:+.3f} s from the cut; supervisor watchdog trips '
          f'{sup.get("watchdog")}; plant stale '
          f'{plant.get("actuation_stale")}; recorder gaps {rec.get("gaps")}, '
          f'{rec.get("gap_samples /his/servo_command")} servo samples missing, first servo '
          f'after rejoin 1 {min(t for t in servo if t > heal1) - heal1:.3f} s, after rejoin 2 '
          f'{min(t for t in servo if t > heal2) - heal2:.3f} s')


def test_realtime_control_host_killed_and_restarted(bed, tmp_path):
    bed.reset()
    env = dds_env(os.environ, domain_for(3), 'multicast')
    run = SplitRun(bed, REALTIME, env, ['plant.duration_s=300.0', GAP_TOPICS, *RT_RATE,
                                        f'recorder.bag_path={tmp_path / "bag"}'], tmp_path)
    run.start_all()
    _wait_for_run(bed, env, tmp_path)
    time.sleep(1.0)
    kill = time.time()
    ctl = run.procs['control']
    # SIGKILL the launcher and its nodes (each node is its own process group)
    pids = [int(p) for p in os.popen(f'pgrep -P {ctl.pid}').read().split()]
    for pid in [ctl.pid, *pids]:
        for child in [int(c) for c in os.popen(f'pgrep -P {pid}').read().split()] + [pid]:
            try:
                os.kill(child, 9)
            except ProcessLookupError:
                pass
    ctl.wait(10)
    time.sleep(1.0)
    restart = time.time()
    run.start('control')
    # the operator stops the run once the restarted nodes have been up a few seconds (a
    # Python start-up takes tens of seconds on a loaded machine: no fixed run length fits)
    end = time.monotonic() + 240
    while time.monotonic() < end and '[controller]' not in run.log('control1'):
        time.sleep(0.5)
    time.sleep(5.0)
    run.stop('rig')
    codes, _ = run.finish(60)
    assert codes['rig'] == 0 and codes['operator'] == 0, (codes, run.log('rig')[-3000:])
    assert codes['control1'] == 0, run.log('control1')[-3000:]
    msgs = read_bag(tmp_path / 'bag')
    plant = _last(msgs.get('/diagnostics', []), '/plant')
    assert int(plant.get('actuation_stale', 0)) > 0, plant
    servo = [t for t, _ in arrivals(tmp_path / 'bag', '/his/servo_command')]
    assert any(t < kill for t in servo) and any(t > restart for t in servo), \
        'the restarted control host must close the loop again'
    state = [t for t, _ in arrivals(tmp_path / 'bag', '/his/vehicle_state')]
    assert any(kill < t < restart for t in state), 'the plant ran on'
    print(f'\nfigures: first servo command {min(t for t in servo if t > restart) - restart:.2f} '
          f's after the restart; plant stale {plant.get("actuation_stale")}')


def test_mismatched_domain_is_diagnosed_in_bounded_time(bed, tmp_path):
    bed.reset()
    good = dds_env(os.environ, domain_for(4), 'multicast')
    wrong = dict(good, ROS_DOMAIN_ID=str((int(good['ROS_DOMAIN_ID']) + 1 - 100) % 100 + 100))
    run = SplitRun(bed, LOCKSTEP, lambda h: wrong if h == 'rig' else good,
                   ['plant.duration_s=0.2', 'plant.lockstep.start_timeout_s=8.0',
                    f'recorder.bag_path={tmp_path / "bag"}'], tmp_path)
    run.start_all()
    # exit code 1 from the plant itself (an endless wait would be stopped by finish()'s
    # guard and end with SIGINT's code instead): the wait was bounded by start_timeout_s
    codes, wall = run.finish(180)
    assert codes['rig'] == 1, (codes, run.log('rig')[-3000:])
    assert 'after start timeout' in run.log('rig'), run.log('rig')[-3000:]
