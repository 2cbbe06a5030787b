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
