"""``his sweep --scheduler`` on a cluster of separate processes, one worker killed mid-study.

A ``dask scheduler`` and two ``dask worker`` processes (the distributed CLIs, as on a
cluster), then ``his sweep STUDY --scheduler tcp://...`` as a third process. Once the first
rows are in the table, one worker is killed (SIGKILL). Dask reruns its cases on the other
worker: every case is in the table exactly once and none failed.

Behaviour, not timing: every wait ends as soon as a process it waits on has died (with
that process's log), and the time limits are only there to end a hung run; the processes
run at the machine's normal priority, so other load slows them but does not starve them.
"""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]     # tests/integration/sweep/<this>


def _env():
    env = dict(os.environ)
    extra = [str(REPO / 'src'), str(REPO / 'his_ros'), str(REPO / 'his_plant_node')]
    env['PYTHONPATH'] = os.pathsep.join(extra + [p for p in env.get('PYTHONPATH', '').split(
        os.pathsep) if p])
    env['PYTHONUNBUFFERED'] = '1'
    return env


def _start(args, log):
    return subprocess.Popen([sys.executable, '-m', *args],
                            stdout=log, stderr=subprocess.STDOUT, env=_env(), cwd=REPO,
                            start_new_session=True)


def _wait_for(pred, timeout, what, alive=None):
    """Poll ``pred``; fail at once if a process of ``alive`` (name -> (Popen, log path))
    has exited, else after ``timeout`` s (a hung run)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return
        for name, (proc, log) in (alive or {}).items():
            if proc.poll() is not None:
                raise AssertionError(f'{name} exited with {proc.returncode} while waiting '
                                     f'for {what}:\n{Path(log).read_text()[-3000:]}')
        time.sleep(0.2)
    raise AssertionError(f'timed out after {timeout} s waiting for {what}')


@pytest.mark.timeout(1500)
def test_worker_killed_mid_study_loses_and_duplicates_nothing(tmp_path):
    from his.sweep.engine import read_table
    study = tmp_path / 'study.yaml'
    study.write_text('name: cluster\nduration_s: 0.25\n'
                     'scenarios: [pothole_shallow_100kmh, bump_30kmh, bump_50kmh]\n'
                     'architectures: [passive, active_his]\n'
                     'perturbations: [{}, {mass_pct: 10}]\n'
                     'metrics: [heave_acc_peak, tyre_load_peak]\n')
    out = tmp_path / 'out'
    logs = {n: open(tmp_path / f'{n}.log', 'w') for n in ('scheduler', 'w1', 'w2', 'sweep')}
    procs = {}
    try:
        sfile = tmp_path / 'scheduler.json'
        procs['scheduler'] = _start(['distributed.cli.dask_scheduler', '--host', '127.0.0.1',
                                     '--port', '0', '--dashboard-address', ':0',
                                     '--scheduler-file', str(sfile)], logs['scheduler'])
        pattern = re.compile(r'"address": "([^"]+)"')
        _wait_for(lambda: sfile.exists() and pattern.search(sfile.read_text()), 300,
                  'the scheduler file', {'scheduler': (procs['scheduler'],
                                                       tmp_path / 'scheduler.log')})
        address = pattern.search(sfile.read_text()).group(1)
        for n in ('w1', 'w2'):
            procs[n] = _start(['distributed.cli.dask_worker', address, '--nthreads', '1',
                               '--nworkers', '1', '--no-nanny', '--name', n], logs[n])
        procs['sweep'] = _start(['his.cli', 'sweep', str(study), '--scheduler', address,
                                 '--out', str(out), '--no-progress', '--flush-every', '1'],
                                logs['sweep'])
        results = out / 'results'
        watched = {n: (procs[n], tmp_path / f'{n}.log') for n in procs}
        _wait_for(lambda: results.is_dir() and any(results.glob('part-*.parquet')), 600,
                  'the first rows of the table', watched)
        procs['w1'].send_signal(signal.SIGKILL)
        procs['w1'].wait(10)
        code = procs['sweep'].wait(800)
        text = (tmp_path / 'sweep.log').read_text()
        assert code == 0, text
        rows = read_table(out).to_pylist()
        keys = [r['key'] for r in rows]
        assert len(keys) == 12 and len(set(keys)) == 12, text        # none lost, none twice
        assert all(r['status'] == 'ok' for r in rows), [r['error'] for r in rows]
        sched = (tmp_path / 'scheduler.log').read_text()
        assert re.search(r'Remove worker .*w1', sched), sched[-2000:]
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs.values():
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()
        for f in logs.values():
            f.close()
