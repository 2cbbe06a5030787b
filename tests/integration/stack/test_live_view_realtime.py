"""The live view (issue 19) on the real-time stack: the rate limit on the wall clock.

``his launch stacks/closed_loop_realtime.yaml --view`` runs the 1 kHz closed loop (plant;
control container: controller, mem, supervisor, recorder) with his_ros/live_view_node at
``rate_hz`` = 20 Hz. A protocol client (his.live.client) subscribes to the 1 kHz state and
command, the 100 Hz mode energy (mem decimation 10) and the scene. What must hold however
loaded the machine is (run idle and with a busy loop on every core, stackutil.cpu_hog):

- per topic at most ``rate_hz`` messages in any 1 s of log time (his.live.relay: releases
  are spaced by ``1 / rate_hz`` on the monotonic clock; one extra per second allowed for
  the log time being read just after the release);
- each message is a recorded sample, byte for byte as the bag has it (the raw CDR relayed),
  and the sample indices increase: the latest sample each time, never a queue of old ones;
- the view's own counters add up: every sample it received was relayed, superseded by a
  newer one, or is still waiting in its topic's one slot;
- the stack ends with every node's exit 0: the view never held the loop up.

No rate or latency figure is asserted (those are benches: bench_closed_loop_latency.py
``--view``).
"""

import numpy as np
import pytest
from liveutil import finish, max_per_window, pump_until_closed, start_stack, view_diagnostics
from stackutil import REPO, cpu_hog, read_bag, realtime_scheduling_available

from his.live.client import FoxgloveClient
from his.live.scene import SCENE_TOPIC

STACK = REPO / 'stacks' / 'closed_loop_realtime.yaml'
RATE_HZ = 20.0
DURATION_S = 6.0
STATE, COMMAND, MODE = '/his/vehicle_state', '/his/servo_command', '/his/mode_energy'
INDEXED = (STATE, COMMAND, MODE)          # messages with a sample_index


@pytest.fixture(scope='module', params=['idle', 'cpu_hog'])
def rt_view_run(request, ros_env, tmp_path_factory):
    if request.param == 'cpu_hog':
        ok, why = realtime_scheduling_available()
        if not ok:
            pytest.skip(why)
    tmp = tmp_path_factory.mktemp(f'live_rt_{request.param}')

    def run():
        proc, url, bag, log = start_stack(
            STACK, tmp, ros_env, ['--set', f'plant.duration_s={DURATION_S}',
                                  '--set', f'live_view.rate_hz={RATE_HZ}'])
        client = FoxgloveClient(url)
        client.subscribe([*INDEXED, SCENE_TOPIC], timeout=90)
        pump_until_closed(client, 300)
        finish(proc, log)
        return client, bag
    if request.param == 'idle':
        client, bag = run()
    else:
        with cpu_hog():
            client, bag = run()
    return {'client': client, 'bag': bag, 'data': read_bag(bag)}


def test_each_topic_goes_out_at_most_at_the_rate(rt_view_run):
    client = rt_view_run['client']
    for topic in (*INDEXED, SCENE_TOPIC):
        stamps = [t for top, t, *_ in client.messages if top == topic]
        assert stamps, f'{topic}: nothing relayed'
        assert max_per_window(stamps) <= RATE_HZ + 1, (topic, max_per_window(stamps))


def test_relayed_samples_are_the_recorded_ones_newest_first(rt_view_run):
    client, data = rt_view_run['client'], rt_view_run['data']
    for topic in INDEXED:
        got = client.decoded(topic)
        indices = np.array([m.sample_index for _, m in got])
        assert np.all(np.diff(indices) > 0), f'{topic}: indices must increase'
        recorded = {m.sample_index: m for m in data[topic]}
        common = [m for _, m in got if m.sample_index in recorded]
        assert common, f'{topic}: no relayed sample is in the bag'
        for msg in common:
            want = recorded[msg.sample_index]
            for field in ('q', 'q_dot') if topic == STATE else (
                    ('pressure',) if topic == COMMAND else ('energy', 'ratio')):
                assert np.array_equal(getattr(msg, field), getattr(want, field)), (topic, field)
    # a relay that queued would send consecutive states; the gate sends the newest one
    # per 1 / rate_hz, so the 1 kHz state advances by about 1000 / rate_hz samples each time
    gaps = np.diff([m.sample_index for _, m in client.decoded(STATE)])
    assert np.median(gaps) >= 0.5 * 1000.0 / RATE_HZ, np.median(gaps)


def test_the_views_counters_add_up(rt_view_run):
    diag = view_diagnostics(rt_view_run['bag'])
    received, relayed = int(diag['received']), int(diag['relayed'])
    superseded, topics = int(diag['superseded']), int(diag['topics'])
    assert superseded > 0 and relayed < received, diag
    # offered = released + superseded + waiting (at most one per topic)
    assert 0 <= received - relayed - superseded <= topics, diag
