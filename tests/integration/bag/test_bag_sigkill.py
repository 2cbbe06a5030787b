"""A real recorder process SIGKILLed mid-run: its bag stays readable up to the last chunk.

plant + mem + recorder run the bump demo in lock-step (config/bump_demo.yaml) with a long
duration; once the bag holds several chunks the recorder gets SIGKILL (no chance to
close the file). Then:
- ``his bag info`` says the bag is truncated, and ``his bag reindex`` repairs the metadata;
- every message up to the last complete chunk decodes, in order, with no gap
  (sample_index 0..n-1 on each per-sample topic);
- the recovered data are intact, not just decodable: state stamps are exactly k dt,
  measurements pair with the states, and each ModeEnergy is bitwise the offline MEM
  (mem_node's compute_one path) of its recorded state;
- the loss is bounded by one chunk: with ``chunk_size_bytes`` = 32 KiB at most
  32 KiB / (bytes of one VehicleState) + 2 states are lost (the chunk in progress,
  plus the sample the plant published but the recorder had not yet acknowledged).
"""

import json
import re
import signal
import time

import numpy as np
import pytest
import yaml
from stackutil import REPO, run_his, start_node, stop_node

from his.analyze.bag_mem import recompute
from his.bag import BagReader
from his.mem import MotionModeEnergy
from his.models import build_model
from his.params import load_vehicle

CONFIG = REPO / 'config' / 'bump_demo.yaml'
CHUNK_BYTES = 32 * 1024
KILL_AFTER_BYTES = 6 * CHUNK_BYTES  # several complete chunks on disk before the kill
PER_SAMPLE = ('/his/vehicle_state', '/his/suspension_measurement', '/his/mode_energy')


def _node(executable, name, env, logs, *extra):
    """Start a node; its output goes to a file (a full pipe would stall it)."""
    argv = [executable, '--ros-args', '-r', f'__node:={name}', '--params-file', str(CONFIG),
            *extra]
    log = logs / f'{name}.log'
    return start_node(argv, env, log)




def _wait_for_line(proc, text, timeout=60):
    deadline = time.monotonic() + timeout
    while text not in proc.log.read_text():
        assert proc.poll() is None, proc.log.read_text()[-3000:]
        assert time.monotonic() < deadline, f'{proc.log.name}: no {text!r} in {timeout} s'
        time.sleep(0.05)


@pytest.fixture(scope='module')
def killed(ros_env, tmp_path_factory):
    logs = tmp_path_factory.mktemp('sigkill_logs')
    bag = tmp_path_factory.mktemp('sigkill') / 'killed'
    mem = _node('mem_node', 'mem', ros_env, logs)
    rec = _node('recorder', 'recorder', ros_env, logs, '-p', f'bag_path:={bag}',
                '-p', f'chunk_size_bytes:={CHUNK_BYTES}', '-p', 'max_chunk_age_s:=60.0')
    _wait_for_line(mem, 'MEM on')  # peers up before the plant starts stepping
    _wait_for_line(rec, 'recording [')
    plant = _node('plant_node', 'plant', ros_env, logs, '-p', 'duration_s:=60.0',
                  '-p', 'lockstep.ack_timeout_s:=3.0')
    procs = {'plant': plant, 'mem': mem}
    try:
        storage = bag / f'{bag.name}_0.mcap'
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and rec.poll() is None:
            if storage.is_file() and storage.stat().st_size >= KILL_AFTER_BYTES:
                break
            time.sleep(0.05)
        assert rec.poll() is None, rec.log.read_text()[-3000:]
        assert storage.is_file() and storage.stat().st_size >= KILL_AFTER_BYTES, (
            'the recording did not grow in time')
        time.sleep(0.4)  # so the kill falls inside a chunk, not just after one closed
        rec.send_signal(signal.SIGKILL)
        rec.wait(timeout=10)
        assert rec.returncode == -signal.SIGKILL
        # the plant stops on the missing StepAck of the dead recorder (3 s timeout)
        plant.wait(timeout=60)
    finally:
        outs = {name: stop_node(p)[1] for name, p in procs.items()}
    found = re.search(r'run stopped after (\d+) samples', outs['plant'])
    assert found, outs['plant'][-3000:]
    return bag, int(found.group(1)), outs


def _read(bag):
    out = {}
    for topic, _, msg in BagReader(bag).decoded():
        out.setdefault(topic, []).append(msg)
    return out


def test_info_says_truncated(killed, ros_env):
    bag = killed[0]
    proc = run_his(['bag', 'info', str(bag)], ros_env)
    assert proc.returncode == 0, proc.stderr
    assert re.search(r'^Truncated: +yes \(', proc.stdout, re.M), proc.stdout
    assert 'the recording was not closed' in proc.stdout
    summary = json.loads(run_his(['bag', 'info', str(bag), '--json'], ros_env).stdout)
    assert summary['truncated'] is True and summary['storage_truncated'] is True
    assert summary['metadata_status'] == 'provisional'
    counts = {t['name']: t['count'] for t in summary['topics']}
    assert counts['/his/vehicle_state'] > 100


def test_every_message_up_to_the_last_chunk_is_intact_and_in_order(killed):
    bag, plant_samples, logs = killed
    msgs = _read(bag)
    counts = {k: len(v) for k, v in msgs.items()}
    for topic in PER_SAMPLE:
        assert msgs.get(topic), (f'no {topic} recovered; got {counts}\nmem log:\n'
                                 f'{logs["mem"][-2000:]}\nplant log:\n{logs["plant"][-2000:]}')
    n = len(msgs['/his/vehicle_state'])
    for topic in PER_SAMPLE:
        got = [m.sample_index for m in msgs[topic]]
        assert got == list(range(len(got))), topic
        assert abs(len(got) - n) <= 2, topic  # the topics of one sample sit in one chunk
    raw_state = next(BagReader(bag).messages(topics=['/his/vehicle_state']))[3]
    lost = plant_samples - n
    print(f'SIGKILL: plant published {plant_samples} samples, {n} states recovered, '
          f'{lost} lost (chunk {CHUNK_BYTES} B)')
    assert 0 <= lost <= CHUNK_BYTES // len(raw_state) + 2
    # intact: the stamps are the plant's sample times t_k = k dt exactly (lock-step sim
    # time from 0), each measurement belongs to the state of the same index, and each
    # ModeEnergy is bitwise the MEM of its recorded state (so no payload was damaged)
    cfg = yaml.safe_load(CONFIG.read_text())
    plant_cfg, mem_cfg = cfg['plant']['ros__parameters'], cfg['mem']['ros__parameters']
    dt_ns = round(plant_cfg['dt_s'] * 1e9)
    states = msgs['/his/vehicle_state']
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in states]
    assert stamps == [k * dt_ns for k in range(n)]
    meas = msgs['/his/suspension_measurement']
    assert [m.header.stamp.nanosec + m.header.stamp.sec * 10**9 for m in meas] == stamps[
        :len(meas)]
    X = np.array([np.r_[m.q, m.q_dot] for m in states])
    assert np.isfinite(X).all() and np.abs(X).max() > 1e-4  # the bump moved the car
    model = build_model(load_vehicle(mem_cfg['vehicle']))
    energies = msgs['/his/mode_energy']
    mem = MotionModeEnergy(model, alpha=mem_cfg['alpha_J'], beta=mem_cfg['beta_J'])
    zg = np.array([m.z_g for m in msgs['/his/vehicle_state']])
    # mem_node's own code path (compute_one per sample): equal to the bit, for every sample
    # whose state was recovered too (the kill can cut a chunk between the two topics)
    k = min(len(energies), n)
    ref = recompute(mem, X[:k], zg[:k], 'node')
    np.testing.assert_array_equal([e.energy for e in energies[:k]], ref.energy)


def test_reindex_recovers_the_metadata(killed, ros_env, tmp_path):
    import shutil
    bag = killed[0]
    copy = tmp_path / bag.name
    shutil.copytree(bag, copy)
    proc = run_his(['bag', 'reindex', str(copy)], ros_env)
    assert proc.returncode == 0, proc.stderr
    reader = BagReader(copy)
    assert reader.metadata_status == 'ok'
    assert reader.metadata['message_count'] == reader.message_count
    assert reader.truncated  # the storage file itself still ends without its summary
