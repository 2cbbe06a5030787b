"""The test bed's switch: forwards Ethernet frames between TAP devices through emulated links.

    python -m his.netbed.switch --port rig=TAPFD ... --control /run/his-bed/ctl.sock

(started by :class:`his.netbed.bed.NetBed`, which opens the TAP devices and passes their
file descriptors). A learning switch: a frame to a known MAC address goes to that port, a
broadcast, multicast or unknown-destination frame to every other port. Every frame from
host A to host B passes the directed link (A, B), which may

- ``loss``: drop it with probability p (0..1), independently per frame and link;
- ``delay_s`` / ``jitter_s``: hold it ``delay_s + U(-jitter_s, +jitter_s)`` s (>= 0);
  with a jitter larger than the frame spacing later frames overtake earlier ones, as
  with netem;
- ``reorder``: hold it ``reorder_gap_s`` (default 2 ms) longer with probability p, so
  the frames behind it overtake it;
- ``down``: drop everything (a partition);
- ``multicast``: false = drop multicast and broadcast frames except ARP (a network
  without multicast; discovery then needs static peers).

The control socket (a Unix datagram socket) takes one JSON object per datagram and
answers one: ``{"op": "set", "a": "rig", "b": "control", "loss": 0.05, ...}`` (both
directions unless ``"directed": true``; unnamed settings keep their value),
``{"op": "reset"}`` (every link back to perfect), ``{"op": "stats"}`` (per-link
counters: forwarded, lost, down, delayed, reordered), ``{"op": "mirror", "host": "h"}``
(a copy of every frame between two other hosts also goes to host h, as a switch's
monitor port does; ``"host": null`` stops it), ``{"op": "quit"}``. Seeded
(``--seed``): the same frames meet the same fate.
"""

import argparse
import heapq
import json
import os
import random
import select
import signal
import socket
import sys
import time
from collections import Counter
from dataclasses import asdict, dataclass

ETH_P_ARP = b'\x08\x06'


@dataclass
class Link:
    """Impairments of one directed link (SI units)."""

    loss: float = 0.0
    delay_s: float = 0.0
    jitter_s: float = 0.0
    reorder: float = 0.0
    reorder_gap_s: float = 0.002
    down: bool = False
    multicast: bool = True

    def update(self, **kw):
        for key, value in kw.items():
            if key not in self.__dataclass_fields__:
                raise ValueError(f'unknown link setting {key!r}; expected one of '
                                 f'{list(self.__dataclass_fields__)}')
            if key in ('down', 'multicast'):
                value = bool(value)
            else:
                value = float(value)
                if value < 0 or (key in ('loss', 'reorder') and value > 1):
                    raise ValueError(f'link setting {key} = {value} out of range')
            setattr(self, key, value)


class Switch:
    """The forwarding loop (see the module docstring)."""

    def __init__(self, ports, control_path, seed=18):
        self.ports = dict(ports)                 # host -> TAP file descriptor
        self.host_of = {fd: h for h, fd in self.ports.items()}
        self.links = {(a, b): Link() for a in self.ports for b in self.ports if a != b}
        self.stats = {k: Counter() for k in self.links}
        self.mac = {}                            # MAC -> host
        self.rng = random.Random(seed)
        self.queue = []                          # (release time, n, dst host, frame, src)
        self.n = 0
        self.mirror = None                       # host that gets a copy of every frame
        for fd in self.ports.values():
            os.set_blocking(fd, False)
        self.ctl = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        if os.path.exists(control_path):
            os.unlink(control_path)
        self.ctl.bind(control_path)
        self.ctl.setblocking(False)
        self.running = True

    # -- control ----------------------------------------------------------------------
    def _command(self, msg):
        op = msg.get('op')
        if op == 'set':
            a, b = msg.get('a'), msg.get('b')
            if (a, b) not in self.links:
                raise ValueError(f'no link {a!r} -> {b!r}; hosts: {list(self.ports)}')
            kw = {k: v for k, v in msg.items() if k not in ('op', 'a', 'b', 'directed')}
            pairs = [(a, b)] if msg.get('directed') else [(a, b), (b, a)]
            for pair in pairs:
                self.links[pair].update(**kw)
            return {'ok': True, 'links': {f'{x}>{y}': asdict(self.links[(x, y)])
                                          for x, y in pairs}}
        if op == 'reset':
            for key in self.links:
                self.links[key] = Link()
            return {'ok': True}
        if op == 'stats':
            return {'ok': True, 'stats': {f'{a}>{b}': dict(c) for (a, b), c in
                                          self.stats.items()}}
        if op == 'mirror':
            host = msg.get('host')
            if host is not None and host not in self.ports:
                raise ValueError(f'no host {host!r}; hosts: {list(self.ports)}')
            self.mirror = host
            return {'ok': True}
        if op == 'quit':
            self.running = False
            return {'ok': True}
        raise ValueError(f'unknown op {op!r}; expected set, reset, stats or quit')

    def _control(self):
        while True:
            try:
                data, addr = self.ctl.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return
            try:
                reply = self._command(json.loads(data))
            except (ValueError, TypeError) as exc:
                reply = {'ok': False, 'error': str(exc)}
            if addr:
                try:
                    self.ctl.sendto(json.dumps(reply).encode(), addr)
                except OSError:
                    pass

    # -- forwarding -------------------------------------------------------------------
    def _offer(self, src, dst, frame, now, group):
        link = self.links[(src, dst)]
        st = self.stats[(src, dst)]
        if link.down:
            st['down'] += 1
            return
        if group and not link.multicast and frame[12:14] != ETH_P_ARP:
            st['multicast_blocked'] += 1
            return
        if link.loss and self.rng.random() < link.loss:
            st['lost'] += 1
            return
        hold = link.delay_s
        if link.jitter_s:
            hold += self.rng.uniform(-link.jitter_s, link.jitter_s)
        if link.reorder and self.rng.random() < link.reorder:
            hold += link.reorder_gap_s
            st['reordered'] += 1
        hold = max(0.0, hold)
        if hold == 0.0 and not self.queue:
            self._write(self.ports[dst], frame, st)
            return
        st['delayed'] += 1
        self.n += 1
        heapq.heappush(self.queue, (now + hold, self.n, dst, frame, src))

    def _write(self, fd, frame, st):
        try:
            os.write(fd, frame)
            st['forwarded'] += 1
        except OSError:
            st['write_error'] += 1

    def _read(self, fd, now):
        src = self.host_of[fd]
        while True:
            try:
                frame = os.read(fd, 65536)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            if len(frame) < 14:
                continue
            self.mac[frame[6:12]] = src
            group = bool(frame[0] & 1)
            dst = None if group else self.mac.get(frame[0:6])
            if self.mirror and src != self.mirror and dst not in (None, self.mirror):
                try:
                    os.write(self.ports[self.mirror], frame)
                except OSError:
                    pass
            if dst is not None and dst != src:
                self._offer(src, dst, frame, now, group)
            elif dst is None:
                for host in self.ports:
                    if host != src:
                        self._offer(src, host, frame, now, group)

    def run(self):
        fds = list(self.ports.values()) + [self.ctl.fileno()]
        while self.running:
            now = time.monotonic()
            while self.queue and self.queue[0][0] <= now:
                _, _, dst, frame, src = heapq.heappop(self.queue)
                self._write(self.ports[dst], frame, self.stats[(src, dst)])
            timeout = max(0.0, self.queue[0][0] - now) if self.queue else 0.2
            try:
                ready, _, _ = select.select(fds, [], [], timeout)
            except InterruptedError:
                continue
            now = time.monotonic()
            for fd in ready:
                if fd == self.ctl.fileno():
                    self._control()
                else:
                    self._read(fd, now)


def main(argv=None):
    ap = argparse.ArgumentParser(prog='python -m his.netbed.switch', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--port', action='append', required=True, metavar='HOST=FD',
                    help='a host and the file descriptor of its TAP device (inherited)')
    ap.add_argument('--control', required=True, help='Unix datagram socket path')
    ap.add_argument('--seed', type=int, default=18)
    args = ap.parse_args(argv)
    ports = {}
    for spec in args.port:
        host, _, fd = spec.partition('=')
        ports[host] = int(fd)
    sw = Switch(ports, args.control, args.seed)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, f: setattr(sw, 'running', False))
    print('switch ready', flush=True)
    sw.run()
    return 0


if __name__ == '__main__':
    sys.exit(main())
