"""The closed loop split over the hosts of a :class:`his.netbed.bed.NetBed`.

:func:`dds_env` is the DDS environment of one host (domain, discovery, UDP only);
:class:`SplitRun` starts ``his launch STACK --host H`` on every host of the bed, waits for
the rig host's part (the plant ends the run), then stops the others with SIGINT, as an
operator would; :func:`arrivals` reads when each message of a topic reached the recorder.
Used by tests/integration/multihost/ and bench/bench_multihost_latency.py.
"""

import contextlib
import os
import signal
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

from his.bag.reader import BagReader
from his.netbed.bed import UDP_ONLY_ENV

#: The repository (the stacks, config/dds and the ``his`` CLI's working directory).
REPO = Path(__file__).resolve().parents[3]
HOSTS = ('rig', 'control', 'operator')
#: The Fast DDS profile of docs/deployment.md: UDPv4 only, 10 ms heartbeats.
PROFILE = REPO / 'config' / 'dds' / 'fastdds_multihost.xml'
#: The Fast DDS discovery server's default UDP port.
DISCOVERY_PORT = 11811


def dds_env(base, domain, discovery='multicast', peers=(), profile=True):
    """Environment of a host's processes.

    ``discovery``: ``'multicast'`` (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, the default of a
    real network), ``'static'`` (LOCALHOST + ROS_STATIC_PEERS = ``peers``: unicast
    discovery, for networks without multicast) or ``'server'`` (ROS_DISCOVERY_SERVER =
    ``peers``, ``'ADDRESS:PORT'`` of the Fast DDS discovery servers, server id 0 first:
    every participant is a discovery client of them and needs no multicast; the range
    stays SUBNET, under which rmw_fastrtps leaves Fast DDS's own reading of
    ROS_DISCOVERY_SERVER in force; ROS_SUPER_CLIENT=TRUE, because a plain client learns
    only the endpoints of its own topics and the plant's start check asks about topics it
    has none on). Shared memory is off: with ``profile``
    through :data:`PROFILE` (FASTRTPS_DEFAULT_PROFILES_FILE), else through
    FASTDDS_BUILTIN_TRANSPORTS=UDPv4 (Fast DDS's 3 s heartbeats).
    """
    env = dict(base)
    if profile:
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(PROFILE)
        env.pop('FASTDDS_BUILTIN_TRANSPORTS', None)
    else:
        env.update(UDP_ONLY_ENV)
    env['ROS_DOMAIN_ID'] = str(domain)
    env.pop('ROS_STATIC_PEERS', None)
    env.pop('ROS_DISCOVERY_SERVER', None)
    env.pop('ROS_SUPER_CLIENT', None)
    if discovery == 'multicast':
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
    elif discovery == 'static':
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        env['ROS_STATIC_PEERS'] = ';'.join(peers)
    elif discovery == 'server':
        if not peers:
            raise ValueError("discovery 'server' needs the servers' 'ADDRESS:PORT'")
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
        env['ROS_DISCOVERY_SERVER'] = ';'.join(peers)
        env['ROS_SUPER_CLIENT'] = 'TRUE'
    else:
        raise ValueError(f'discovery {discovery!r}: expected multicast, static or server')
    env['PYTHONUNBUFFERED'] = '1'
    return env


class SplitRun:
    """``his launch STACK --host H`` on each host of ``bed``.

    Parameters
    ----------
    bed : NetBed
    stack : path-like
    env : dict or callable
        The environment of every host, or ``env(host) -> dict``.
    sets : sequence of str
        ``NODE.PARAM=VALUE`` overrides, the same on every host.
    logdir : path-like
    """

    def __init__(self, bed, stack, env, sets, logdir):
        self.bed, self.stack, self.sets = bed, str(stack), list(sets)
        self.env = env if callable(env) else (lambda h: env)
        self.logdir = Path(logdir)
        self.procs = {}
        self.t_start = None

    def start(self, host, order=None):
        argv = [sys.executable, '-m', 'his.cli', 'launch', self.stack, '--host', host]
        for s in self.sets:
            argv += ['--set', s]
        n = sum(1 for k in self.procs if k.startswith(host))
        log = self.logdir / f'{host}{n or ""}.log'
        # its own session: a launcher killed after a hang takes its nodes with it (killpg)
        self.procs[f'{host}{n or ""}'] = p = self.bed.popen(host, argv, env=self.env(host),
                                                            log=log, cwd=REPO,
                                                            start_new_session=True)
        return p

    def start_all(self, order=('operator', 'control', 'rig')):
        self.t_start = time.monotonic()
        for host in order:
            self.start(host)

    def stop(self, key, timeout=30):
        """SIGINT to a host's launcher; its exit code, or None if it had to be killed
        after ``timeout`` s (then its process tree's states go into its log first, to say
        where it hung)."""
        p = self.procs[key]
        if p.poll() is None:
            p.send_signal(2)
        try:
            return p.wait(timeout)
        except Exception:  # noqa: BLE001 - report what happened
            self._note_hang(key, p, timeout)
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)     # the launcher and the nodes it started
            p.wait()
            return None

    def _note_hang(self, key, proc, timeout):
        with contextlib.suppress(ProcessLookupError):
            os.kill(proc.pid, signal.SIGUSR1)     # his launch: every thread's stack
        time.sleep(1.0)
        pgid = str(os.getpgid(proc.pid))
        lines = subprocess.run(['ps', '-e', '-ww', '--forest', '-o',
                                'pgid,pid,ppid,stat,wchan:24,etime,args'],
                               capture_output=True, text=True, check=False).stdout.splitlines()
        ps = '\n'.join(ln for ln in lines[1:] if ln.split(None, 1)[0] == pgid)
        with open(self.procs[key].log, 'a', encoding='utf-8') as out:
            out.write(f'\n[split] {key}: no exit {timeout} s after SIGINT; process group:\n{ps}\n')

    def finish(self, timeout=240):
        """Wait for the rig host's launcher (the plant ends the stack); stop the others.
        Returns ``{key: exit code}`` and the wall time of the run (s)."""
        rig = self.procs['rig']
        try:
            rig.wait(timeout)
        except Exception:  # noqa: BLE001
            rig.send_signal(2)
            rig.wait(30)
        wall = time.monotonic() - self.t_start
        codes = {'rig': rig.returncode}
        for key in self.procs:
            if key != 'rig':
                codes[key] = self.stop(key)
        return codes, wall

    def log(self, key):
        return self.procs[key].log.read_text()


def discovery_server(address, port=DISCOVERY_PORT, server_id=0):
    """``(argv, env)`` of the Fast DDS discovery server listening on ``address:port``.

    The binary comes with the Fast DDS wheel (``<venv>/bin/fast-discovery-server``), whose
    shared libraries are not on its run path: ``env`` adds the venv's ``lib`` and the
    wheel's vendored ``ros_fastrtps.libs`` to LD_LIBRARY_PATH (merge it into the host's
    environment). Raises FileNotFoundError if the binary is missing.
    """
    exe = Path(sys.prefix) / 'bin' / 'fast-discovery-server'
    if not exe.exists():
        raise FileNotFoundError(f'{exe}: no Fast DDS discovery server in this environment')
    libs = [Path(sys.prefix) / 'lib', Path(sysconfig.get_paths()['purelib']) / 'ros_fastrtps.libs']
    path = os.pathsep.join([str(d) for d in libs] + [os.environ.get('LD_LIBRARY_PATH', '')])
    argv = [str(exe), '-i', str(server_id), '-l', str(address), '-p', str(port)]
    return argv, {'LD_LIBRARY_PATH': path.rstrip(os.pathsep)}


def start_discovery_server(bed, host, log, timeout_s=30.0):
    """The discovery server (:func:`discovery_server`) on ``host`` of ``bed``, once it
    runs; returns ``(process, peers)``, ``peers`` the ``ADDRESS:PORT`` list for
    ``dds_env(..., 'server', peers)``. Raises RuntimeError, with its log, if it does not
    start within ``timeout_s``."""
    argv, extra = discovery_server(bed.addr[host])
    proc = bed.popen(host, argv, env={**os.environ, **extra}, log=log)
    end = time.monotonic() + timeout_s
    while 'Server is running' not in Path(log).read_text():
        if proc.poll() is not None or time.monotonic() > end:
            raise RuntimeError(f'discovery server on {host} did not start:\n'
                               f'{Path(log).read_text()[-2000:]}')
        time.sleep(0.1)
    return proc, [f'{bed.addr[host]}:{DISCOVERY_PORT}']


def domain_for(seed):
    """A DDS domain id of 100..199 (outside the single-host tests' 30..99)."""
    return 100 + (os.getpid() + seed) % 100


def arrivals(bag, topic):
    """``[(t_s, sample_index)]`` of every message of ``topic`` in ``bag``, in log-time order.

    ``t_s`` is the log time (s): the recorder's receive time when it ran with
    ``use_sim_time`` false (the wall clock), not the sample stamp, which lags the wall clock
    when a loaded machine slows the real-time plant.
    """
    with BagReader(bag) as reader:
        return [(t * 1e-9, msg.sample_index) for _, t, msg in reader.decoded([topic])]
