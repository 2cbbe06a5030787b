"""Three (or more) hosts in network namespaces, joined through :mod:`his.netbed.switch`.

:class:`NetBed` makes, for each host name, a network namespace ``<prefix><host>`` whose
interface ``eth0`` (address ``10.18.0.<i>/24``, a default route, so DDS multicast
discovery works) is a TAP device served by one switch process in the root namespace,
which emulates every link between two hosts (loss, delay, jitter, reordering,
partition: :meth:`NetBed.set_link`). :meth:`NetBed.popen` runs a command on a host
(``ip netns exec``). :meth:`NetBed.close` stops what it started and removes the
namespaces. Needs root, iproute2 and ``/dev/net/tun`` (:func:`available`).

Every process of the bed should run with Fast DDS's shared-memory transport off
(:data:`UDP_ONLY_ENV`): the namespaces share ``/dev/shm`` and the host name, so
Fast DDS would otherwise take them for one machine and bypass the emulated network.
"""

import fcntl
import json
import os
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TUNSETIFF = 0x400454CA
IFF_TAP = 0x0002
IFF_NO_PI = 0x1000
SUBNET = '10.18.0'
#: SCHED_FIFO priority of the switch process (above the stack's 50).
SWITCH_PRIORITY = 60
#: Fast DDS: only the UDPv4 transport (no shared memory between "hosts" of one machine).
UDP_ONLY_ENV = {'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}


def available():
    """``(True, '')`` if a bed can be made here, else ``(False, reason)``."""
    if os.geteuid() != 0:
        return False, 'the network-namespace test bed needs root (CAP_NET_ADMIN)'
    if shutil.which('ip') is None:
        return False, 'no `ip` (iproute2) binary'
    if not os.path.exists('/dev/net/tun'):
        return False, 'no /dev/net/tun (TUN/TAP)'
    name = f'hischk{os.getpid() % 100000}'
    r = subprocess.run(['ip', 'netns', 'add', name], capture_output=True, text=True)
    if r.returncode != 0:
        return False, f'cannot make a network namespace: {r.stderr.strip()}'
    subprocess.run(['ip', 'netns', 'del', name], capture_output=True)
    return True, ''


def _ip(*args, check=True):
    r = subprocess.run(['ip', *args], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise RuntimeError(f'ip {" ".join(args)}: {r.stderr.strip()}')
    return r


def _kill_tree(proc):
    """SIGKILL ``proc``, and its whole process group if it leads one (a launcher started
    in its own session, whose nodes would otherwise outlive it)."""
    try:
        if os.getpgid(proc.pid) == proc.pid:
            os.killpg(proc.pid, signal.SIGKILL)
            return
    except ProcessLookupError:
        return
    proc.kill()


class NetBed:
    """Hosts in namespaces behind an emulated switch.

    Parameters
    ----------
    hosts : sequence of str
        Host names (e.g. ``('rig', 'control', 'operator')``); host i gets 10.18.0.<i+1>.
    prefix : str, optional
        Namespace name prefix (default ``h<pid>``: parallel beds do not collide).
    seed : int
        Seed of the switch's random link decisions.
    """

    def __init__(self, hosts, prefix=None, seed=18):
        self.hosts = list(hosts)
        self.prefix = prefix or f'h{os.getpid() % 100000}'
        self.addr = {h: f'{SUBNET}.{i + 1}' for i, h in enumerate(self.hosts)}
        self.ns = {h: f'{self.prefix}{h}' for h in self.hosts}
        self.tmp = Path(tempfile.mkdtemp(prefix='his_netbed_'))
        self.control = str(self.tmp / 'switch.sock')
        self.procs = []
        self.switch = None
        self._fds = []
        try:
            self._make(seed)
        except BaseException:
            self.close()
            raise

    def _make(self, seed):
        ports = []
        for h in self.hosts:
            ns, tap = self.ns[h], f'{self.prefix}{h}'[:15]
            _ip('netns', 'del', ns, check=False)
            _ip('link', 'del', tap, check=False)
            _ip('netns', 'add', ns)
            _ip('tuntap', 'add', 'dev', tap, 'mode', 'tap')
            fd = os.open('/dev/net/tun', os.O_RDWR)
            fcntl.ioctl(fd, TUNSETIFF, struct.pack('16sH', tap.encode(), IFF_TAP | IFF_NO_PI))
            self._fds.append(fd)
            ports.append(f'{h}={fd}')
            _ip('link', 'set', tap, 'netns', ns)
            _ip('-n', ns, 'link', 'set', tap, 'name', 'eth0')
            _ip('-n', ns, 'addr', 'add', f'{self.addr[h]}/24', 'dev', 'eth0')
            _ip('-n', ns, 'link', 'set', 'eth0', 'up')
            _ip('-n', ns, 'link', 'set', 'lo', 'up')
            _ip('-n', ns, 'route', 'add', 'default', 'dev', 'eth0')
        self.switch = subprocess.Popen(
            [sys.executable, '-m', 'his.netbed.switch', '--control', self.control,
             '--seed', str(seed), *[a for p in ports for a in ('--port', p)]],
            pass_fds=self._fds, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)))
        line = self.switch.stdout.readline()
        if 'switch ready' not in line:
            raise RuntimeError(f'the test-bed switch did not start: {line}'
                               f'{self.switch.stdout.read()}')
        for fd in self._fds:            # the switch holds them now
            os.close(fd)
        self._fds = []
        # The switch is the network: the real-time stack's nodes run SCHED_FIFO 50
        # (config/closed_loop_realtime.yaml) and would starve a normal-priority switch,
        # which a real network is not. Refused (no CAP_SYS_NICE) -> normal priority, noted.
        try:
            os.sched_setscheduler(self.switch.pid, os.SCHED_FIFO,
                                  os.sched_param(SWITCH_PRIORITY))
            self.switch_priority = SWITCH_PRIORITY
        except (OSError, AttributeError):
            self.switch_priority = 0

    # -- links ------------------------------------------------------------------------
    def _ask(self, msg):
        with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as s:
            me = str(self.tmp / f'client{os.getpid()}_{time.monotonic_ns()}.sock')
            s.bind(me)
            s.settimeout(5.0)
            try:
                s.sendto(json.dumps(msg).encode(), self.control)
                reply = json.loads(s.recv(1 << 20))
            finally:
                os.unlink(me)
        if not reply.get('ok'):
            raise ValueError(f'switch refused {msg}: {reply.get("error")}')
        return reply

    def set_link(self, a, b, directed=False, **settings):
        """Change link a <-> b (or only a -> b): loss, delay_s, jitter_s, reorder,
        reorder_gap_s, down, multicast (his.netbed.switch)."""
        return self._ask({'op': 'set', 'a': a, 'b': b, 'directed': directed, **settings})

    def set_all(self, **settings):
        """The same settings on every link."""
        for i, a in enumerate(self.hosts):
            for b in self.hosts[i + 1:]:
                self.set_link(a, b, **settings)

    def partition(self, a, b, down=True):
        """Cut (``down=True``) or rejoin the link a <-> b."""
        return self.set_link(a, b, down=down)

    def reset(self):
        return self._ask({'op': 'reset'})

    def mirror(self, host):
        """Copy every frame between two other hosts to ``host`` too (None = stop)."""
        return self._ask({'op': 'mirror', 'host': host})

    def stats(self):
        """``{'a>b': {'forwarded': n, 'lost': n, 'down': n, ...}}``."""
        return self._ask({'op': 'stats'})['stats']

    # -- processes --------------------------------------------------------------------
    def argv(self, host, argv):
        """``argv`` run on ``host`` (``ip netns exec``)."""
        return ['ip', 'netns', 'exec', self.ns[host], *map(str, argv)]

    def popen(self, host, argv, env=None, log=None, **kw):
        """Start ``argv`` on ``host``; output to the file ``log`` (or discarded)."""
        out = open(log, 'w') if log else subprocess.DEVNULL  # noqa: SIM115
        try:
            proc = subprocess.Popen(self.argv(host, argv), env=env, stdout=out,
                                    stderr=subprocess.STDOUT, **kw)
        finally:
            if log:
                out.close()
        proc.log = Path(log) if log else None
        self.procs.append(proc)
        return proc

    def close(self):
        """Stop every process started here (SIGINT, then SIGKILL), the switch, and remove
        the namespaces."""
        for proc in self.procs:
            if proc.poll() is None:
                proc.send_signal(2)
        end = time.monotonic() + 10
        for proc in self.procs:
            try:
                proc.wait(timeout=max(0.1, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                _kill_tree(proc)
                proc.wait()
        if self.switch is not None and self.switch.poll() is None:
            self.switch.terminate()
            try:
                self.switch.wait(5)
            except subprocess.TimeoutExpired:
                self.switch.kill()
                self.switch.wait()
        for fd in self._fds:
            os.close(fd)
        for h in self.hosts:
            _ip('netns', 'del', self.ns[h], check=False)
        shutil.rmtree(self.tmp, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
