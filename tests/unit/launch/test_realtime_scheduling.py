"""his_ros.runner: SCHED_FIFO priority and CPU affinity for every thread of a node.

Run in a child process, so the test runner's own scheduling is never changed. Where the
system grants real-time priority (CAP_SYS_NICE or an rtprio limit) every thread, including
one started afterwards, must be SCHED_FIFO at the requested priority, and priority 0 must
bring every thread back to SCHED_OTHER. Where it is refused, the call must return the
refusal and leave every thread under SCHED_OTHER: never raise.
"""

import json
import subprocess
import sys

import pytest

CHILD = r"""
import json, os, threading
from his_ros.runner import apply_sched_priority

def policies():
    return sorted({(os.sched_getscheduler(int(t)), os.sched_getparam(int(t)).sched_priority)
                   for t in os.listdir('/proc/self/task')})

worker = threading.Thread(target=threading.Event().wait, args=(5,), daemon=True)
worker.start()                                   # a thread that exists before the call
got = apply_sched_priority(PRIO)
late = threading.Thread(target=threading.Event().wait, args=(5,), daemon=True)
late.start()                                     # and one created after it
after = policies()
back = apply_sched_priority(0)
print(json.dumps({'got': got, 'after': after, 'back': back, 'reset': policies(),
                  'fifo': os.SCHED_FIFO, 'other': os.SCHED_OTHER}))
"""


@pytest.mark.parametrize('prio', [7, 99])
def test_fifo_for_every_thread_or_a_clear_refusal(prio):
    proc = subprocess.run([sys.executable, '-c', CHILD.replace('PRIO', str(prio))],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert r['back'] == 'normal'
    assert r['reset'] == [[r['other'], 0]]
    if r['got'].startswith('SCHED_FIFO'):
        assert r['got'] == f'SCHED_FIFO {prio}'
        assert r['after'] == [[r['fifo'], prio]], r['after']     # all threads, incl. the late one
    else:
        assert r['got'].startswith(f'normal (SCHED_FIFO {prio} refused: '), r['got']
        assert r['after'] == [[r['other'], 0]]


def test_priority_parameter_range():
    from his_ros.runner import sched_param
    p = sched_param()
    assert (p.name, p.default, p.min, p.max) == ('sched_priority', 0, 0, 99)


AFFINITY_CHILD = r"""
import json, os, threading
from his_ros.runner import apply_cpu_affinity
from his.errors import ParameterError

worker = threading.Thread(target=threading.Event().wait, args=(5,), daemon=True)
worker.start()
first = sorted(os.sched_getaffinity(0))[0]
got = apply_cpu_affinity([first])
tids = [int(t) for t in os.listdir('/proc/self/task')]
masks = sorted({tuple(sorted(os.sched_getaffinity(t))) for t in tids})
try:
    apply_cpu_affinity([4095])
    bad = 'accepted'
except ParameterError as exc:
    bad = str(exc)
print(json.dumps({'first': first, 'got': got, 'masks': masks, 'bad': bad,
                  'all': apply_cpu_affinity([-1])}))
"""


def test_cpu_affinity_pins_every_thread_and_refuses_a_missing_cpu():
    proc = subprocess.run([sys.executable, '-c', AFFINITY_CHILD], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert r['got'] == str(r['first'])
    assert r['masks'] == [[r['first']]]                 # every thread, the worker too
    assert r['bad'].startswith('cpu_affinity [4095]: ') and 'CPUs' in r['bad']
    assert r['all'] == 'all'                           # [-1]: no restriction


DMA_CHILD = r"""
import json, os, struct
from his_ros.runner import DMA_LATENCY_DEVICE, hold_cpu_dma_latency

def current():
    fd = os.open(DMA_LATENCY_DEVICE, os.O_RDONLY)
    try:
        return struct.unpack('i', os.read(fd, 4))[0]
    finally:
        os.close(fd)

missing = hold_cpu_dma_latency(0, device='/nonexistent/cpu_dma_latency')
fd, held = hold_cpu_dma_latency(US)
during = current() if fd is not None else None
if fd is not None:
    os.close(fd)
print(json.dumps({'missing': [missing[0], missing[1]], 'held': held, 'ok': fd is not None,
                  'during': during}))
"""


def test_cpu_dma_latency_is_held_while_open_or_refused_clearly():
    """Linux PM QoS (Documentation/power/pm_qos_interface.rst): while the descriptor is open
    the device reads back at most the requested latency (the smallest open request wins);
    a missing device is a refusal in the text, never an exception."""
    import os
    us = 3
    proc = subprocess.run([sys.executable, '-c', DMA_CHILD.replace('US', str(us))],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert r['missing'][0] is None and r['missing'][1].startswith(
        'none (/nonexistent/cpu_dma_latency: '), r['missing']
    if not os.access('/dev/cpu_dma_latency', os.W_OK):
        assert not r['ok'] and r['held'].startswith('none (/dev/cpu_dma_latency: ')
        pytest.skip('no write access to /dev/cpu_dma_latency: only the refusal is checked')
    assert r['ok'] and r['held'] == f'{us} us'
    assert r['during'] <= us


def test_cpu_dma_latency_parameter_range():
    from his_ros.runner import dma_latency_param
    p = dma_latency_param()
    assert (p.name, p.default, p.min) == ('cpu_dma_latency_us', -1, -1)
