"""Helpers of the live-view integration tests (issue 19): a stack launched with ``--view``
in its own session, stopped as a group, its view's diagnostics from the bag, and the
rate-limit window count."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from stackutil import REPO, read_bag


def start_stack(stack, tmp, env, extra=()):
    """``his launch STACK --view --view-port 0``; returns (process, url, bag, log)."""
    bag, port_file, log = tmp / 'bag', tmp / 'port', tmp / 'launch.log'
    argv = [sys.executable, '-m', 'his.cli', 'launch', str(stack), '--view', '--view-port', '0',
            '--set', f'live_view.port_file={port_file}', '--set', f'recorder.bag_path={bag}',
            *extra]
    with open(log, 'w') as out:
        proc = subprocess.Popen(argv, cwd=REPO, env=env, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)
    end = time.monotonic() + 90
    while not (port_file.exists() and port_file.read_text().strip()):
        if proc.poll() is not None or time.monotonic() > end:
            stop_group(proc)
            pytest.fail(f'live view never served (exit {proc.poll()}):\n{log.read_text()[-3000:]}')
        time.sleep(0.2)
    return proc, f'ws://127.0.0.1:{int(port_file.read_text())}', bag, log


def stop_group(proc, grace_s=20.0):
    """Stop a launcher started in its own session and every node it started: SIGINT to
    the group (the launcher stops its nodes), then SIGKILL to what is left. A launcher
    killed alone leaves its nodes running (a looping bag player publishing into the next
    test module's domain)."""
    for sig, wait_s in ((signal.SIGINT, grace_s), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=wait_s)
        except subprocess.TimeoutExpired:
            pass


def finish(proc, log, timeout=300):
    try:
        code = proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        stop_group(proc)
        pytest.fail(f'stack did not finish:\n{log.read_text()[-3000:]}')
    finally:
        stop_group(proc, grace_s=0.0)     # nothing of the group outlives the test
    assert code == 0, log.read_text()[-4000:]


def view_diagnostics(bag):
    """The last /diagnostics values of the live view node in the bag."""
    values = {}
    for msg in read_bag(bag).get('/diagnostics', []):
        for st in msg.status:
            if st.name.endswith('live_view'):
                values = {kv.key: kv.value for kv in st.values}
    return values


def pump_until_closed(client, deadline_s):
    end = time.monotonic() + deadline_s
    while not client.closed and time.monotonic() < end:
        client.pump(0.1)


def max_per_window(times_ns, window_s=1.0):
    """The most messages within any ``window_s`` of the given times."""
    t = np.sort(np.asarray(times_ns, dtype=np.int64))
    ends = np.searchsorted(t, t + int(window_s * 1e9), side='left')
    return int((ends - np.arange(len(t))).max())
