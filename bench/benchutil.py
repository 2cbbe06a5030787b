"""Helpers shared by the benches (no bench here): child node processes, CPU time, figures.

The benches run as scripts (``python bench/bench_x.py``), so this directory is on
``sys.path`` and they import this module by name.
"""

import os
import signal
import subprocess
from pathlib import Path

import numpy as np


class BenchError(RuntimeError):
    """A phase could not run (child died, no discovery)."""


class Child:
    """A node process: started in its own session, stopped with SIGINT then SIGKILL."""

    def __init__(self, name, cmd, env, logdir, grace_s=10.0):
        self.name, self.cmd, self.grace_s = name, cmd, grace_s
        self.log_path = Path(logdir) / f'{name}.log'
        self._log = open(self.log_path, 'w')
        self.proc = subprocess.Popen(cmd, env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)

    def alive(self):
        return self.proc.poll() is None

    def stop(self):
        """SIGINT, wait up to grace_s, then SIGKILL. Returns the exit code."""
        if self.alive():
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(self.grace_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self._log.close()
        return self.proc.returncode

    def tail(self, n=20):
        try:
            return ''.join(self.log_path.read_text().splitlines(True)[-n:])
        except OSError:
            return ''


def report_values(diag, key, t_from, t_to=float('inf')):
    """``key`` of every /diagnostics report ``(arrival ns, values)`` received in
    [t_from, t_to], as floats: a node's rolling figure once its window holds only measured
    samples."""
    return [float(v[key]) for t, v in diag if key in v and t_from <= t <= t_to]


def cpu_s(pid):
    """User + system CPU seconds of a process so far (Linux /proc)."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return float('nan')
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def percentiles(x):
    if len(x) == 0:
        return {'p50': float('nan'), 'p99': float('nan'), 'max': float('nan'),
                'mean': float('nan')}
    return {'p50': float(np.percentile(x, 50)), 'p99': float(np.percentile(x, 99)),
            'max': float(np.max(x)), 'mean': float(np.mean(x))}


def make_states(n, seed):
    rng = np.random.default_rng(seed)
    q = rng.standard_normal((n, 7)) * [0.05, 0.02, 0.02, 0.01, 0.01, 0.01, 0.01]
    qd = rng.standard_normal((n, 7)) * [0.3, 0.2, 0.2, 0.5, 0.5, 0.5, 0.5]
    zg = rng.standard_normal((n, 4)) * 0.05
    return q, qd, zg


class BackgroundSpin:
    """Spin ``node`` on an events executor in a daemon thread until :meth:`stop`, which
    also takes the node off the executor (the caller destroys it)."""

    def __init__(self, node):
        import threading

        from his_ros.runner import make_executor
        self.node = node
        self.ex = make_executor('events')
        self.ex.add_node(node)
        self._on = threading.Event()
        self._on.set()
        self._th = threading.Thread(target=self._run, daemon=True)
        self._th.start()

    def _run(self):
        while self._on.is_set():
            self.ex.spin_once(timeout_sec=0.05)

    def stop(self, timeout=2.0):
        self._on.clear()
        self._th.join(timeout)
        self.ex.remove_node(self.node)
