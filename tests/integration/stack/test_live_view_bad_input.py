"""live_view_node under bad input (found by tests/fuzz/test_live_view_node.py).

Before: a corrupt payload was relayed to the Foxglove clients as received, and theirs was
the decode that failed; a state with a non-finite tyre load (has_planar) or a finite but
absurd angle drew a scene with NaN/Inf arrows and poses. Now a payload that does not
decode is counted (``dropped_corrupt``) and not relayed, and a state outside the physical
ranges of :mod:`his.ranges` is not drawn (``dropped_invalid_state``).
"""

import math
import threading
import time

import numpy as np
import rclpy
from rclpy.serialization import serialize_message
from stackutil import STARTUP_S, spin_until, start_node, stop_node, vehicle_state

from his.live.client import FoxgloveClient
from his.live.scene import SCENE_TOPIC
from his_msgs.msg import VehicleState


def _finite(value):
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, list):
        return all(_finite(v) for v in value)
    return not (isinstance(value, float) and not math.isfinite(value)
                or value in ('NaN', 'Infinity', '-Infinity'))


def test_corrupt_payloads_are_not_relayed_and_absurd_states_not_drawn(in_domain, tmp_path):
    port_file = tmp_path / 'port'
    view = start_node(['live_view_node', '--ros-args', '-r', '__node:=bad_live_view',
                       '-p', 'port:=0', '-p', f'port_file:={port_file}',
                       '-p', 'discovery_period_s:=0.1'], in_domain, tmp_path / 'view.log')
    rclpy.init()
    node = rclpy.create_node('bad_live_view_tester')
    stop = threading.Event()
    client = None
    pump = threading.Thread(target=lambda: [client.pump(0.05)
                                            for _ in iter(stop.is_set, True)])
    try:
        pub = node.create_publisher(VehicleState, '/his/vehicle_state', 10)
        assert spin_until(node, lambda: pub.get_subscription_count() > 0
                          and port_file.exists() and port_file.read_text().strip(),
                          STARTUP_S), view.log.read_text()[-2000:]
        client = FoxgloveClient(f'ws://127.0.0.1:{int(port_file.read_text())}')
        client.subscribe(['/his/vehicle_state', SCENE_TOPIC], timeout=60)
        pump.start()
        rng = np.random.default_rng(5)
        now = time.time_ns()
        good_a, good_d = vehicle_state(1, now, rng), vehicle_state(4, now + 3_000_000, rng)
        tilted = vehicle_state(2, now + 1_000_000, rng)
        tilted.q[1] = 1e300                               # finite, not an angle
        loads = vehicle_state(3, now + 2_000_000, rng)
        loads.has_planar = True
        loads.tyre_normal_load = [4000.0, math.inf, 4000.0, math.nan]
        for msg in (serialize_message(good_a)[:30], good_a, tilted, loads, good_d):
            pub.publish(msg)
            spin_until(node, lambda: False, 0.3)          # each one released at once
        spin_until(node, lambda: False, 1.0)
        assert view.poll() is None, view.log.read_text()[-3000:]
    finally:
        stop.set()
        if client is not None and pump.is_alive():
            pump.join(timeout=5)
        node.destroy_node()
        rclpy.try_shutdown()
        code, log = stop_node(view)
    assert code == 0 and 'Traceback' not in log, log[-3000:]
    assert 'not relayed' in log and 'not drawn' in log, log[-3000:]
    states = [m.sample_index for _, m in client.decoded('/his/vehicle_state')]
    assert states == [1, 2, 3, 4], states               # all that decode, nothing else
    scenes = client.decoded(SCENE_TOPIC)
    drawn = set()
    for _, scene in scenes:
        assert _finite(scene), scene
        ents = {e['id']: e for e in scene['entities']}
        meta = {kv['key']: kv['value'] for kv in ents['tyre_loads']['metadata']}
        drawn.add(int(meta['sample_index']))
    assert drawn == {1, 4}, drawn
