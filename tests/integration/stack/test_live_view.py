"""The Foxglove live view (issue 19) on a running stack, seen by a protocol client.

``his launch STACK --view`` runs the stack with his_ros/live_view_node; a client written
against the Foxglove WebSocket protocol (his.live.client: subprotocol negotiation,
advertise, subscribe, binary message frames) subscribes to /his/mode_energy and to the
scene, decodes the payloads with the advertised schemas and checks them against the bag
recorded in the same run. Bad input: an unknown channel, garbage, a client that vanishes
mid-stream; a slow client that never reads gets its messages dropped and counted while
the stack and a second client carry on.
"""

import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from liveutil import (
    finish,
    max_per_window,
    pump_until_closed,
    start_stack,
    stop_group,
    view_diagnostics,
)
from stackutil import REPO, read_bag

from his.bag import BagReader
from his.errors import HisError
from his.live.client import FoxgloveClient
from his.live.scene import (
    SCENE_TOPIC,
    TRANSFORMS_TOPIC,
    WHEELS,
    CarGeometry,
    CarSnapshot,
    car_pose,
    tyre_loads,
)
from his.live.schemas import check_ros2msg
from his.params.vehicle import load_vehicle

LOCKSTEP = REPO / 'stacks' / 'bump_demo_7dof.yaml'
MAGNIFY = 10.0          # live_view_node scene.magnify default
RATE_HZ = 5.0           # live_view.rate_hz of the lock-step run: below its sample rate


def misbehave(url, report):
    """A client that subscribes to an unknown channel, sends garbage and drops the TCP
    connection without a close handshake in the middle of the stream. ``report`` gets
    ``done``, or the error and how far the client got (for the failure message)."""
    t0 = time.monotonic()
    try:
        c = FoxgloveClient(url)
        c.subscribe(['/his/vehicle_state'], timeout=60)
        report['subscribed_s'] = time.monotonic() - t0
        c.send({'op': 'subscribe', 'subscriptions': [{'id': 77, 'channelId': 987654}]})
        c.send('this is not JSON')
        c.send(b'\x7f\x00garbage')
        c.send({'op': 'subscribe'})                   # no subscriptions field
        try:
            c.wait_for(lambda: sum(t == '/his/vehicle_state' for t, *_ in c.messages) >= 3,
                       60, 'vehicle_state messages')
        finally:
            report['received'] = sum(t == '/his/vehicle_state' for t, *_ in c.messages)
            report['closed_by_server'] = c.closed
        report['statuses'] = [m for m in c.json_messages if m.get('op') == 'status']
        c.ws.socket.shutdown(socket.SHUT_RDWR)        # vanish mid-stream
        c.ws.socket.close()
        report['done'] = True
    except Exception as exc:  # noqa: BLE001 - reported by the test, not lost in the thread
        report['error'] = f'{type(exc).__name__}: {exc} after {time.monotonic() - t0:.1f} s'


@pytest.fixture(scope='module')
def lockstep_run(ros_env, tmp_path_factory):
    tmp = tmp_path_factory.mktemp('live_lockstep')
    proc, url, bag, log = start_stack(LOCKSTEP, tmp, ros_env,
                                      ['--set', 'plant.duration_s=2.0',
                                       '--set', f'live_view.rate_hz={RATE_HZ}'])
    report = {}
    # the misbehaving client starts at once: it must be in the stream before the run ends
    bad = threading.Thread(target=misbehave, args=(url, report), daemon=True)
    bad.start()
    client = FoxgloveClient(url)
    assert client.subprotocol in ('foxglove.websocket.v1', 'foxglove.sdk.v1')
    client.wait_for(lambda: client.server_info is not None, 10, 'serverInfo')
    client.subscribe(['/his/mode_energy', SCENE_TOPIC, TRANSFORMS_TOPIC], timeout=60)
    client.send({'op': 'getParameters', 'parameterNames': ['rate_hz', 'scene.magnify'],
                 'id': 'get'})
    client.send({'op': 'setParameters', 'id': 'set',
                 'parameters': [{'name': 'rate_hz', 'value': 1.0}]})
    pump_until_closed(client, 300)
    finish(proc, log)
    bad.join(timeout=10)
    return {'client': client, 'bag': bag, 'bad': report, 'log': log.read_text()}


def test_client_negotiates_and_sees_ros2_schemas(lockstep_run):
    client, bag = lockstep_run['client'], lockstep_run['bag']
    info = client.server_info
    assert 'parameters' in info['capabilities'] and 'cdr' in info['supportedEncodings']
    ch = client.channels['/his/mode_energy']
    assert (ch['encoding'], ch['schemaEncoding'], ch['schemaName']) == (
        'cdr', 'ros2msg', 'his_msgs/msg/ModeEnergy')
    # the schema is the definition the recorder embedded in the bag, complete for Foxglove
    assert ch['schema'] == BagReader(bag).topics['/his/mode_energy'].msgdef
    check_ros2msg(ch['schemaName'], ch['schema'])
    assert client.channels[SCENE_TOPIC]['schemaName'] == 'foxglove.SceneUpdate'
    assert client.channels[TRANSFORMS_TOPIC]['schemaName'] == 'foxglove.FrameTransforms'


def test_every_bag_channel_has_a_schema_foxglove_can_parse(lockstep_run):
    reader = BagReader(lockstep_run['bag'])
    assert len(reader.topics) >= 4
    for topic, info in reader.topics.items():
        assert info.msgdef, f'{topic}: no schema'
        check_ros2msg(info.msgtype, info.msgdef)


def test_mode_energy_payloads_equal_the_bag(lockstep_run):
    client, bag = lockstep_run['client'], lockstep_run['bag']
    got = client.decoded('/his/mode_energy')
    assert len(got) >= 5, f'only {len(got)} /his/mode_energy messages reached the client'
    recorded = {m.sample_index: m for m in read_bag(bag)['/his/mode_energy']}
    for _, msg in got:
        ref = recorded[msg.sample_index]
        for field in ('kinetic', 'potential', 'energy', 'ratio'):
            assert np.array_equal(getattr(msg, field), getattr(ref, field)), field
        assert (msg.total_energy, msg.dominant_mode, msg.energy_class) == (
            ref.total_energy, ref.dominant_mode, ref.energy_class)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (
            ref.header.stamp.sec, ref.header.stamp.nanosec)


def test_scene_follows_the_recorded_state(lockstep_run):
    client, bag = lockstep_run['client'], lockstep_run['bag']
    states = {m.sample_index: m for m in read_bag(bag)['/his/vehicle_state']}
    geometry = CarGeometry.from_vehicle(load_vehicle('suv_table3_2'))
    transforms = dict(client.decoded(TRANSFORMS_TOPIC))
    scenes = client.decoded(SCENE_TOPIC)
    assert len(scenes) >= 5
    checked = 0
    for log_time, scene in scenes:
        entities = {e['id']: e for e in scene['entities']}
        meta = {kv['key']: kv['value'] for kv in entities['tyre_loads']['metadata']}
        state = states[int(meta['sample_index'])]
        snap = CarSnapshot(stamp_ns=0, sample_index=state.sample_index,
                           q=np.asarray(state.q), z_g=np.asarray(state.z_g))
        loads = tyre_loads(geometry, snap)
        for i, c in enumerate(WHEELS):
            assert float(meta[f'load_{c}_N']) == pytest.approx(loads[i], abs=0.06)
        assert entities['status']['texts'][0]['text'].startswith('mode: ')
        tf = transforms.get(log_time)
        if tf is None:
            continue
        frames = {t['child_frame_id']: t for t in tf['transforms']}
        pose = car_pose(geometry, snap, MAGNIFY)
        t, quat = pose['body']
        body = frames['base_link']
        assert [body['translation'][k] for k in 'xyz'] == pytest.approx(t, abs=1e-9)
        assert [body['rotation'][k] for k in 'xyzw'] == pytest.approx(quat, abs=1e-9)
        for c in WHEELS:
            w = frames[f'wheel_{c}']['translation']
            assert [w[k] for k in 'xyz'] == pytest.approx(pose[f'wheel_{c}'][0], abs=1e-9)
        checked += 1
    assert checked >= 5


def test_parameters_are_read_only(lockstep_run):
    client = lockstep_run['client']
    replies = {m.get('id'): m for m in client.json_messages if m.get('op') == 'parameterValues'}
    got = {p['name']: p['value'] for p in replies['get']['parameters']}
    assert got == {'rate_hz': RATE_HZ, 'scene.magnify': MAGNIFY}
    assert [(p['name'], p['value']) for p in replies['set']['parameters']] == [
        ('rate_hz', RATE_HZ)]


def test_bad_clients_are_diagnosed_and_change_nothing(lockstep_run):
    report, bag = lockstep_run['bad'], lockstep_run['bag']
    assert report.get('done'), (
        f'the misbehaving client did not get its messages: {report}; view diagnostics '
        f'{view_diagnostics(bag)}\n' + lockstep_run['log'][-3000:])
    texts = ' | '.join(s['message'] for s in report['statuses'])
    assert 'Unknown channel' in texts and 'Invalid message' in texts
    diag = view_diagnostics(bag)
    assert int(diag['client_invalid_messages']) >= 3, diag
    assert int(diag['clients_connected']) >= 2 and int(diag['clients_disconnected']) >= 1, diag
    # the well-behaved client kept receiving to the end of the run (checked above) and the
    # lock-step bag is complete: one mode energy per state
    data = read_bag(bag)
    assert len(data['/his/mode_energy']) == len(data['/his/vehicle_state'])


def slow_socket(url):
    """A TCP connection with a tiny receive buffer, for a client that never reads."""
    host, port = url.removeprefix('ws://').split(':')
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 2048)
    sock.connect((host, int(port)))
    return sock


@pytest.fixture(scope='module')
def slow_run(ros_env, tmp_path_factory):
    """The lock-step bump with every sample relayed (rate_hz 1000) and a 32-message outbox:
    one client that reads, one that never does. Lock-step: every node must still get
    every sample, so a view that blocked the stack would stall or break the bag. The SDK
    bounds each client's control queue (advertise, status, time) by the same size and
    disconnects a client whose control queue overflows: with 4, the reading client was
    disconnected 0.9 s after it connected in one fresh-clone run (its reads fell behind
    for a moment on the loaded machine)."""
    tmp = tmp_path_factory.mktemp('live_slow')
    proc, url, bag, log = start_stack(
        LOCKSTEP, tmp, ros_env,
        ['--set', 'plant.duration_s=2.0', '--set', 'live_view.rate_hz=1000.0',
         '--set', 'live_view.message_backlog_size=32'])
    topics = ['/his/vehicle_state', '/his/mode_energy', SCENE_TOPIC, TRANSFORMS_TOPIC]
    slow = FoxgloveClient(url, sock=slow_socket(url))
    slow.subscribe(topics, timeout=60)            # ... and never reads again
    fast = FoxgloveClient(url)
    fast.subscribe(topics, timeout=60)
    pump_until_closed(fast, 300)
    finish(proc, log)
    slow.ws.socket.close()
    return {'fast': fast, 'bag': bag}


def test_1khz_topic_goes_out_at_the_rate_limit(lockstep_run):
    client, bag = lockstep_run['client'], lockstep_run['bag']
    stamps = [t for top, t, *_ in client.messages if top == '/his/mode_energy']
    # at most rate_hz per topic: the gate spaces releases >= 1/rate_hz on the monotonic
    # clock; the log time is read just after, so allow 1 extra per second of jitter
    assert max_per_window(stamps) <= RATE_HZ + 1, max_per_window(stamps)
    scenes = [t for top, t, *_ in client.messages if top == SCENE_TOPIC]
    assert max_per_window(scenes) <= RATE_HZ + 1, max_per_window(scenes)
    indices = [m.sample_index for _, m in client.decoded('/his/mode_energy')]
    assert indices == sorted(indices), 'the latest sample each time, in order'
    assert len(read_bag(bag)['/his/mode_energy']) > 5 * len(indices)


def test_slow_client_is_dropped_and_counted_and_blocks_nothing(slow_run):
    fast, bag = slow_run['fast'], slow_run['bag']
    diag = view_diagnostics(bag)
    assert int(diag.get('slow_client_outbox_full', 0)) >= 1, diag
    # the fast client got the state all along: no stall behind the slow one
    arrivals = np.array([r for top, _, _, r in fast.messages if top == '/his/vehicle_state'])
    assert len(arrivals) >= 100 and np.diff(arrivals).max() < 2.0
    data = read_bag(bag)
    states = [m.sample_index for m in data['/his/vehicle_state']]
    assert states == list(range(len(states))) and len(states) >= 2000   # 2 s at 1 kHz
    assert len(data['/his/mode_energy']) == len(states)


def test_busy_port_and_bad_parameters_exit_2_with_the_reason(ros_env):
    busy = socket.socket()
    busy.bind(('127.0.0.1', 0))
    busy.listen()
    port = busy.getsockname()[1]
    cases = ((['-p', f'port:={port}'], 'cannot serve on 127.0.0.1'),
             (['-p', 'vehicle:=roll_half_car_table4_1'], 'needs a full car'),
             (['-p', 'rate_hz:=0.0'], 'rate_hz'))
    try:
        for args, reason in cases:
            proc = subprocess.run(['live_view_node', '--ros-args', *args], env=ros_env,
                                  capture_output=True, text=True, timeout=120, check=False)
            assert proc.returncode == 2, proc.stdout + proc.stderr
            assert reason in proc.stderr
    finally:
        busy.close()


def test_his_view_serves_a_bag_with_its_passive_reference(lockstep_run, ros_env, tmp_path):
    """``his view BAG --passive BAG --loop``: both bags reach the client as recorded, with
    their recorded timing, and Ctrl-C ends the looping view with exit 0. Looped, so a
    client that comes (or a reader that matches) after the first pass still sees both
    streams: the 2 s bag alone can be over before then on a busy machine."""
    bag, port_file, log = lockstep_run['bag'], tmp_path / 'port', tmp_path / 'view.log'
    argv = [sys.executable, '-m', 'his.cli', 'view', str(bag), '--passive', str(bag),
            '--loop', '--view-port', '0', '--set', f'live_view.port_file={port_file}',
            '--set', 'live_view.rate_hz=1000.0']
    with open(log, 'w') as out:
        proc = subprocess.Popen(argv, cwd=REPO, env=ros_env, stdout=out,
                                stderr=subprocess.STDOUT, start_new_session=True)
    try:
        end = time.monotonic() + 90
        while not (port_file.exists() and port_file.read_text().strip()):
            assert proc.poll() is None and time.monotonic() < end, log.read_text()[-3000:]
            time.sleep(0.2)
        client = FoxgloveClient(f'ws://127.0.0.1:{int(port_file.read_text())}')
        topics = ('/his/vehicle_state', '/passive/his/vehicle_state')
        client.subscribe(list(topics), timeout=60)

        def count(top):
            return sum(t == top for t, *_ in client.messages)
        # seen in 3 of 43 runs: one stream never came, and the view counted one invalid
        # client message. The SDK queues a new channel's advertise before it enters the
        # client's channel map, so a subscription sent at once can be refused as an
        # unknown channel; his.live.client subscribes again on that refusal (retried)
        try:
            client.wait_for(lambda: all(count(top) >= 500 for top in topics), 120,
                            f'both vehicle_state streams (retried {client.retried})')
        except HisError as exc:       # what the server told the client, and the SDK's log
            sdk = [ln for ln in log.read_text().splitlines() if 'foxglove' in ln]
            pytest.fail(f'{exc}; counts { {top: count(top) for top in topics} }; channels '
                        f'{ {t: c["id"] for t, c in client.channels.items()} }; subscriptions '
                        f'{client.subscriptions}; server messages {client.json_messages[-10:]}'
                        '; view log:\n' + '\n'.join(sdk[-40:]))
        proc.send_signal(signal.SIGINT)
        pump_until_closed(client, 30)
        finish(proc, log, timeout=60)
    finally:
        stop_group(proc)
    recorded = {m.sample_index: m for m in read_bag(bag)['/his/vehicle_state']}
    for topic in topics:
        got = client.decoded(topic)
        for _, msg in got:
            assert np.array_equal(msg.q, recorded[msg.sample_index].q)
    # played with the recorded timing: within a pass (the sample index rises) the log
    # times advance as the bag's do, roughly
    stamps = np.array([t for top, t, *_ in client.messages if top == '/his/vehicle_state'])
    indices = np.array([m.sample_index for _, m in client.decoded('/his/vehicle_state')])
    restarts = np.flatnonzero(np.diff(indices) <= 0)
    passes = np.split(np.arange(len(indices)), restarts + 1)
    first = max(passes, key=len)
    assert len(first) >= 100, [len(p) for p in passes]
    assert (stamps[first[-1]] - stamps[first[0]]) * 1e-9 >= (
        0.5 * (indices[first[-1]] - indices[first[0]]) * 1e-3)
