"""Process supervision for ``his launch``: start, watch and stop the nodes of a stack.

Each node runs as its own OS process (or, with ``container:``, a group of nodes shares
one: :mod:`his.launch.containers`) in its own process group (so a terminal
Ctrl-C reaches only the launcher, which forwards it). Output lines are copied
to the launcher's stdout with a ``[name]`` prefix by one thread per node.

The stack stops when every ``ends_stack`` node has exited with code 0, when
every node has exited, when a node dies (exits non-zero or by a signal before
the shutdown), or when the launcher gets SIGINT/SIGTERM. Stopping goes through
the nodes in list order, one at a time: SIGINT, then SIGTERM after the node's
``stop_timeout_s``, then SIGKILL after 2 s more. A second SIGINT/SIGTERM cuts
the remaining grace times short.
"""

import faulthandler
import os
import shlex
import signal
import subprocess
import sys
import threading
import time

from his.launch.containers import launch_units
from his.launch.stack import KILL_AFTER_TERM_S, apply_overrides

_POLL_S = 0.05
_CLEAN_AFTER_SIGINT = (0, -signal.SIGINT, 128 + signal.SIGINT)


def _describe(code):
    if code is None:
        return 'still running'
    if code < 0:
        try:
            return f'killed by {signal.Signals(-code).name}'
        except ValueError:
            return f'killed by signal {-code}'
    return f'exit code {code}'


class _Node:
    """Bookkeeping for one running node."""

    def __init__(self, spec, argv):
        self.spec = spec
        self.argv = argv
        self.process = None
        self.reader = None
        self.signals_sent = []      # names, in order
        self.returncode = None
        self.failed_to_start = ''
        self.reported = False

    @property
    def status(self):
        if self.failed_to_start:
            return 'failed to start'
        if self.process is None:
            return 'not started'
        return _describe(self.returncode)

    @property
    def running(self):
        return self.process is not None and self.returncode is None

    def poll(self):
        if self.process is not None and self.returncode is None:
            self.returncode = self.process.poll()
        return self.returncode

    @property
    def clean(self):
        if self.failed_to_start:
            return False
        if self.process is None:
            return True  # never started (stop requested before its turn)
        if self.returncode == 0:
            return True
        return self.signals_sent == ['SIGINT'] and self.returncode in _CLEAN_AFTER_SIGINT


class ProcessSupervisor:
    """Run the nodes of a :class:`his.launch.stack.Stack` as supervised processes.

    Parameters
    ----------
    stack : Stack
    prefixes : list of path-like, optional
        Install prefixes searched for executables (default: ``AMENT_PREFIX_PATH``).
    out : file, optional
        Where the prefixed node output and the launcher's own lines go (default stdout).
    env : dict, optional
        Base environment of the nodes (default: the launcher's).

    Raises
    ------
    StackError
        If an executable cannot be found (before any node is started).
    """

    def __init__(self, stack, *, prefixes=None, out=None, env=None):
        self.stack = stack
        self.out = out if out is not None else sys.stdout
        self.env = dict(os.environ if env is None else env)
        self.nodes = [_Node(spec, argv) for spec, argv, _ in launch_units(stack, prefixes)]
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop_signal = None
        self._hurry = False

    # -- output -------------------------------------------------------------------------

    def log(self, text):
        """Write one launcher line (``[launch] text``)."""
        self._emit(f'[launch] {text}\n')

    def _emit(self, line):
        with self._lock:
            self.out.write(line)
            self.out.flush()

    def _pump(self, node):
        prefix = f'[{node.spec.name}] '
        for raw in iter(node.process.stdout.readline, b''):
            self._emit(prefix + raw.decode('utf-8', errors='replace').rstrip('\r\n') + '\n')
        node.process.stdout.close()

    # -- signals ------------------------------------------------------------------------

    def request_stop(self, signum=signal.SIGINT):
        """Ask the supervisor to shut the stack down (what SIGINT/SIGTERM do)."""
        if self._stop_signal is not None:
            self._hurry = True
        else:
            self._stop_signal = signum
        self._wake.set()

    def _on_signal(self, signum, frame):
        self.request_stop(signum)

    # -- start and stop -----------------------------------------------------------------

    def _start(self, node):
        env = dict(self.env)
        env.setdefault('PYTHONUNBUFFERED', '1')
        env.update(node.spec.env)
        self.log(f'starting {node.spec.name}: {shlex.join(node.argv)}')
        try:
            node.process = subprocess.Popen(
                node.argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT, env=env, start_new_session=True)
        except OSError as exc:
            node.failed_to_start = str(exc)
            self.log(f'node {node.spec.name} failed to start: {exc}')
            return False
        node.reader = threading.Thread(
            target=self._pump, args=(node,), name=f'his-launch-{node.spec.name}', daemon=True)
        node.reader.start()
        self.log(f'started {node.spec.name} (pid {node.process.pid})')
        return True

    def _send(self, node, sig):
        node.signals_sent.append(sig.name)
        try:
            os.killpg(node.process.pid, sig)
        except ProcessLookupError:
            pass

    def _wait(self, node, timeout_s, hurry_cuts=True):
        deadline = time.monotonic() + timeout_s
        while node.poll() is None:
            if time.monotonic() >= deadline or (hurry_cuts and self._hurry):
                return False
            time.sleep(_POLL_S)
        return True

    def _stop(self, node):
        if node.poll() is not None:
            return
        spec = node.spec
        self.log(f'stopping {spec.name}: SIGINT')
        self._send(node, signal.SIGINT)
        if not self._wait(node, spec.stop_timeout_s):
            self.log(f'{spec.name} still running {spec.stop_timeout_s:g} s after SIGINT: '
                     f'escalating to SIGTERM')
            self._send(node, signal.SIGTERM)
            if not self._wait(node, KILL_AFTER_TERM_S, hurry_cuts=False):
                self.log(f'{spec.name} still running {KILL_AFTER_TERM_S:g} s after SIGTERM: '
                         f'escalating to SIGKILL')
                self._send(node, signal.SIGKILL)
                node.process.wait()
                node.poll()
        self.log(f'{spec.name} stopped ({_describe(node.returncode)})')

    def _shutdown(self, reason):
        self.log(f'shutting down stack {self.stack.name} ({reason})')
        for node in self.nodes:
            self._stop(node)
        # a stopped node can leave children in its process group: end them too
        for node in self.nodes:
            if node.process is not None:
                try:
                    os.killpg(node.process.pid, signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    pass

    def _check_exits(self, shutting_down):
        """Log new exits; return a node-death description or None."""
        death = None
        for node in self.nodes:
            if node.process is None or node.reported:
                continue
            if node.poll() is not None:
                node.reported = True
                self.log(f'{node.spec.name} exited ({_describe(node.returncode)})')
                if node.returncode != 0 and not shutting_down and death is None:
                    death = f'node {node.spec.name} died ({_describe(node.returncode)})'
        return death

    def _end_reason(self):
        started = [n for n in self.nodes if n.process is not None]
        enders = [n for n in self.nodes if n.spec.ends_stack]
        if enders and all(n.returncode == 0 for n in enders):
            return 'every ends_stack node exited 0'
        if len(started) == len(self.nodes) and all(n.returncode is not None for n in started):
            return 'every node exited'
        return None

    # -- main loop ----------------------------------------------------------------------

    def run(self, install_signal_handlers=True):
        """Start the stack, supervise it, stop it; return the exit code.

        Returns
        -------
        int
            0 if every node exited cleanly (code 0, or -SIGINT/130 after our SIGINT),
            else 1.
        """
        previous = {}
        if install_signal_handlers and threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                previous[sig] = signal.signal(sig, self._on_signal)
            # SIGUSR1 writes every thread's Python stack to stderr, even with the main
            # thread blocked: how a launcher that ignores a stop shows where it is stuck
            faulthandler.register(signal.SIGUSR1, all_threads=True, chain=False)
        try:
            return self._run()
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def _run(self):
        self.log(f'stack {self.stack.name}: {len(self.nodes)} nodes')
        reason, death = None, None
        for node in self.nodes:
            if node.spec.start_delay_s and self._stop_signal is None:
                self._wake.wait(node.spec.start_delay_s)
            if self._stop_signal is not None:
                break
            if not self._start(node):
                death = f'node {node.spec.name} failed to start'
                break
            death = self._check_exits(False)
            if death:
                break
        while reason is None and death is None:
            if self._stop_signal is not None:
                reason = f'received {signal.Signals(self._stop_signal).name}'
                break
            death = self._check_exits(False)
            if death:
                break
            reason = self._end_reason()
            if reason:
                break
            self._wake.wait(_POLL_S)
        if death:
            self.log(death)
        if self._stop_signal is not None and reason is None and death is None:
            reason = f'received {signal.Signals(self._stop_signal).name}'
        self._shutdown(death or reason)
        self._check_exits(True)
        for node in self.nodes:
            if node.reader is not None:
                node.reader.join(timeout=2.0)
        codes = ', '.join(f'{n.spec.name}: {n.status}' for n in self.nodes)
        code = 0 if death is None and all(n.clean for n in self.nodes) else 1
        self.log(f'stack {self.stack.name} finished: {codes} -> exit {code}')
        return code

    def dry_run(self):
        """Print the command line of every node; return 0."""
        for node in self.nodes:
            extra = ' '.join(f'{k}={shlex.quote(v)}' for k, v in node.spec.env.items())
            delay = f' (after {node.spec.start_delay_s:g} s)' if node.spec.start_delay_s else ''
            self._emit(f'[{node.spec.name}]{delay} {extra + " " if extra else ""}'
                       f'{shlex.join(node.argv)}\n')
        return 0


def run_stack(stack, overrides=None, *, prefixes=None, out=None, env=None, dry_run=False,
              install_signal_handlers=True):
    """Run a stack to completion (the code path of ``his launch`` and of the tests).

    Parameters
    ----------
    stack : Stack
        From :func:`his.launch.stack.load_stack`.
    overrides : iterable of str or dict, optional
        Parameter overrides (see :func:`his.launch.stack.apply_overrides`).
    prefixes : list of path-like, optional
        Install prefixes (default: ``AMENT_PREFIX_PATH``).
    out : file, optional
        Output stream (default: stdout).
    env : dict, optional
        Base environment of the nodes.
    dry_run : bool
        Only print the command lines.
    install_signal_handlers : bool
        Handle SIGINT/SIGTERM (main thread only) by shutting the stack down.

    Returns
    -------
    int
        0 if every node exited cleanly, 1 otherwise.

    Raises
    ------
    StackError
        If an override is malformed or an executable cannot be found.
    """
    stack = apply_overrides(stack, overrides)
    supervisor = ProcessSupervisor(stack, prefixes=prefixes, out=out, env=env)
    if dry_run:
        return supervisor.dry_run()
    return supervisor.run(install_signal_handlers=install_signal_handlers)
