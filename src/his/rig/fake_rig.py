"""A fake rig PC: a separate process that speaks the rig protocol, with fault injection.

    python -m his.rig.fake_rig --listen 127.0.0.1:47001 --send-to 127.0.0.1:47002 \\
        [--rate-hz 500] [--fault KIND@START[+DURATION][:PARAM] ...] [--log events.jsonl] \\
        --key-file rig.key [--duration S] \\
        [--transport udp|can --can-interface udp_multicast --can-channel CH]

The rig side of docs/rig-udp-protocol.md: it receives command frames, moves six
simulated actuators towards their set-points (at most 0.4 m/s), drives a 7-DOF vehicle
(his.sim.LinearPlant, default thesis Table 3.2 SUV) with the four posts as the road and
sends its sensor frames at ``--rate-hz``, plus heartbeats at 20 Hz. Like the real rig PC
it has its own watchdog: no valid command for ``--rig-timeout-s`` -> hold (safe).
Over UDP every datagram is authenticated (protocol 3.0, HMAC-SHA256 with the key of
``--key-file``, his.rig.auth): a datagram with a bad or missing tag, or one not bound to
this rig's link epoch, never moves the actuators; each is counted in ``rx_errors``.

Faults (START, DURATION in s after the first command received; DURATION omitted = to
the end): ``loss[:p]`` drop sensor frames with probability p (default 1; heartbeats
continue), ``reorder`` swap consecutive sensor frames, ``crc[:p]`` corrupt the CRC of
sensor frames, ``delay[:d]`` delay sensor frames by d s (default 0.2), ``link_down``
send nothing and ignore everything received.

The ``--log`` file gets one JSON object per line: ``start``, ``first_command``,
``fault_start`` / ``fault_end``, ``mode`` (every change of the commanded mode, with the
command's sequence number), ``estop`` and a final ``summary`` (with ``rx_errors`` by kind
and ``max_abs_position_m``, the largest actuator displacement of the run); ``t`` is
``time.monotonic()`` of this machine (s).
"""

import argparse
import heapq
import json
import random
import signal
import socket
import sys
import time
from dataclasses import dataclass

import numpy as np

from his.errors import HisError, ParameterError
from his.models import build_model
from his.params import load_vehicle
from his.params.vehicle import DEFAULT_VEHICLE
from his.rig import protocol as proto
from his.rig.auth import load_key
from his.rig.drivers.can import CanRigTransport
from his.rig.frames import (
    MODE_ACTIVE,
    N_ACTUATORS,
    N_SENSOR,
    STATUS_ESTOP,
    STATUS_HYDRAULICS_ON,
    STATUS_SAFE,
    SensorFrame,
)
from his.sim import LinearPlant

FAULT_KINDS = ('loss', 'reorder', 'crc', 'delay', 'link_down')


def free_udp_ports(n):
    """``n`` UDP ports on 127.0.0.1 free right now (bound, read, released), for a local
    rig link (tests, benches, a fake rig next to the bridge)."""
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    for s in socks:
        s.bind(('127.0.0.1', 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


@dataclass
class Fault:
    kind: str
    start: float
    duration: float = None
    param: float = None

    def active(self, t):
        return t is not None and t >= self.start and (self.duration is None
                                                      or t < self.start + self.duration)


def parse_fault(text):
    """``KIND@START[+DURATION][:PARAM]`` -> :class:`Fault`."""
    try:
        kind, _, rest = text.partition('@')
        rest, _, param = rest.partition(':')
        start, _, dur = rest.partition('+')
        fault = Fault(kind, float(start), float(dur) if dur else None,
                      float(param) if param else None)
    except ValueError:
        raise ParameterError(f'fault {text!r}: expected KIND@START[+DURATION][:PARAM]') from None
    if fault.kind not in FAULT_KINDS:
        raise ParameterError(f'fault kind {fault.kind!r} unknown; expected one of {FAULT_KINDS}')
    return fault


def _addr(text):
    host, _, port = text.rpartition(':')
    return host or '127.0.0.1', int(port)


class UdpTransport:
    """Rig side of the UDP protocol."""

    def __init__(self, listen, send_to, key):
        self.key = key                          # his.rig.auth.LinkKey
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(listen)
        self.sock.setblocking(False)
        self.peer = send_to
        self.seq = {proto.TYPE_SENSOR: 0, proto.TYPE_HEARTBEAT: 0}
        self.epoch = proto.new_epoch()          # this rig run's link epoch
        self.bridge = proto.PeerLink((proto.TYPE_COMMAND, proto.TYPE_ESTOP), self.epoch)
        self.errors = {'crc': 0, 'malformed': 0, 'sequence': 0, 'stale_epoch': 0, 'auth': 0,
                       'unbound': 0}

    def encode_sensor(self, frame):
        frame.seq = self.seq[proto.TYPE_SENSOR]
        self.seq[proto.TYPE_SENSOR] = (frame.seq + 1) % proto.SEQ_MOD
        return proto.encode_sensor(frame, self.epoch, key=self.key,
                                   peer_epoch=self.bridge.peer_epoch())

    def heartbeat(self, status, now_ns):
        s = self.seq[proto.TYPE_HEARTBEAT]
        self.seq[proto.TYPE_HEARTBEAT] = (s + 1) % proto.SEQ_MOD
        last = self.bridge.seq[proto.TYPE_COMMAND].last
        return proto.encode_heartbeat(proto.Heartbeat(proto.NO_COMMAND if last is None else last,
                                                      status), s, now_ns, self.epoch,
                                      key=self.key, peer_epoch=self.bridge.peer_epoch())

    @staticmethod
    def corrupt(data):
        """Invert the CRC bytes (the CRC sits before the 32-byte tag)."""
        end = len(data) - proto.TRAILER
        return data[:end] + bytes(b ^ 0xFF for b in data[end:end + 4]) + data[end + 4:]

    def send(self, data):
        try:
            self.sock.sendto(data, self.peer)
        except OSError:
            pass                        # nobody listening yet: the bridge's watchdog copes

    def receive(self):
        """Yield ('command', seq, CommandFrame), ('estop', seq, EStop) and
        ('restart', epoch, None) (a new bridge epoch: a restarted bridge) items."""
        while True:
            try:
                data = self.sock.recv(proto.MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError, ConnectionError):
                return
            try:
                dg = proto.decode(data, self.key)
            except proto.ProtocolError as exc:
                self.errors['crc' if exc.kind == 'crc' else 'auth' if exc.kind
                            in proto.AUTH_KINDS else 'malformed'] += 1
                continue
            if dg.msg_type not in self.bridge.types:
                self.errors['malformed'] += 1
                continue
            ok, event = self.bridge.accept(dg)
            if event == 'restart':
                yield 'restart', dg.epoch, None
            if not ok:
                self.errors[event if event in ('stale_epoch', 'unbound') else 'sequence'] += 1
                continue
            if dg.msg_type == proto.TYPE_COMMAND:
                yield 'command', dg.seq, dg.body
            else:
                yield 'estop', dg.seq, dg.body

    def close(self):
        self.sock.close()


class FakeRig:
    """Actuators + vehicle + fault injection (see the module docstring)."""

    def __init__(self, transport, rate_hz=500.0, faults=(), log=None, rig_timeout_s=0.1,
                 vehicle=DEFAULT_VEHICLE, seed=1):
        self.tr = transport
        self.dt = 1.0 / rate_hz
        self.faults = list(faults)
        self.log_fh = log
        self.rig_timeout = rig_timeout_s
        self.rng = random.Random(seed)
        self.pos = np.zeros(N_ACTUATORS)
        self.max_abs_pos = 0.0          # m, largest |actuator position| of the run
        self.vel = np.zeros(N_ACTUATORS)
        self.target = np.zeros(N_ACTUATORS)
        self.pressure = np.zeros(2)
        self.mode = None
        self.estop = False
        self.t_first = None
        self.last_cmd = None
        self.last_cmd_seq = proto.NO_COMMAND     # cmd_echo before the first command
        self.commands = 0
        self.sent = 0
        self.dropped = 0
        self.held = None
        self.frames = 0
        self.delayed = []
        self.fault_state = {}
        self._t = None                  # fault time of this cycle (s after first command)
        self.plant = LinearPlant(build_model(load_vehicle(vehicle)), self._road, self.dt)

    def _road(self, t):
        return self.pos[:4].copy(), self.vel[:4].copy()

    def log(self, event, **kw):
        if self.log_fh is not None:
            self.log_fh.write(json.dumps({'t': time.monotonic(), 'event': event, **kw}) + '\n')
            self.log_fh.flush()

    def rel(self):
        return None if self.t_first is None else time.monotonic() - self.t_first

    def _active(self, kind):
        t = self._t
        return next((f for f in self.faults if f.kind == kind and f.active(t)), None)

    def _faults_log(self):
        t = self._t = self.rel()         # one fault time per cycle: log and act agree
        for i, f in enumerate(self.faults):
            now = f.active(t)
            if now != self.fault_state.get(i, False):
                self.fault_state[i] = now
                self.log('fault_start' if now else 'fault_end', kind=f.kind, param=f.param,
                         next_seq=self.frames, wall=time.time())

    def _receive(self):
        for kind, seq, body in self.tr.receive():
            if self._active('link_down'):
                continue
            if kind == 'restart':          # a restarted bridge: hold until it commands
                self.log('peer_restart', epoch=seq)
                self.last_cmd, self.last_cmd_seq = None, proto.NO_COMMAND
                self.target = self.pos.copy()
                continue
            if kind == 'estop':
                if body.engage != self.estop:
                    self.estop = body.engage
                    self.log('estop', engage=body.engage)
                continue
            if self.t_first is None:
                self.t_first = time.monotonic()
                self.log('first_command', seq=seq)
            self.commands += 1
            self.last_cmd, self.last_cmd_seq = time.monotonic(), seq
            if body.mode != self.mode:
                self.mode = body.mode
                self.log('mode', mode=int(body.mode), seq=seq)
            if body.mode == MODE_ACTIVE and not self.estop:
                self.target = np.concatenate([body.post_position, body.lateral_position])
            else:
                self.target = self.pos.copy()
            self.pressure = np.asarray(body.servo_pressure, dtype=float)

    def _move(self):
        safe = (self.last_cmd is None or time.monotonic() - self.last_cmd > self.rig_timeout
                or self.estop or self.mode != MODE_ACTIVE)
        if safe:
            self.target = self.pos.copy()
        step = np.clip(self.target - self.pos, -0.4 * self.dt, 0.4 * self.dt)
        self.vel = step / self.dt
        self.pos = self.pos + step
        self.max_abs_pos = max(self.max_abs_pos, float(np.abs(self.pos).max()))
        return safe

    def _frame(self, safe, now_ns):
        s = self.plant.step()
        m = self.plant.measurement(s)
        values = np.full(N_SENSOR, np.nan)
        values[0:4] = m['deflection']
        values[4] = m['accel_vertical']
        values[7:11] = m['hub_accel']
        values[11:13] = self.pressure
        values[13], values[14] = m['roll_rate'], m['pitch_rate']
        status = STATUS_HYDRAULICS_ON | (STATUS_SAFE if safe else 0) | (
            STATUS_ESTOP if self.estop else 0)
        return SensorFrame(stamp_ns=now_ns, values=values, valid=np.isfinite(values),
                           status=status, actuator_position=self.pos.copy(),
                           cmd_echo=self.last_cmd_seq)

    def _emit(self, data, now):
        """Send one sensor datagram through the active faults."""
        if self._active('link_down'):
            self.dropped += 1
            return
        f = self._active('loss')
        if f and self.rng.random() < (1.0 if f.param is None else f.param):
            self.dropped += 1
            return
        f = self._active('crc')
        if f and self.rng.random() < (1.0 if f.param is None else f.param):
            data = self.tr.corrupt(data)
        f = self._active('delay')
        if f:
            heapq.heappush(self.delayed, (now + (0.2 if f.param is None else f.param),
                                          self.sent, data))
            self.sent += 1
            return
        if self._active('reorder'):
            if self.held is None:
                self.held = data
                return
            data, held, self.held = data, self.held, None
            self.tr.send(data)
            self.tr.send(held)
            self.sent += 2
            return
        if self.held is not None:
            self.tr.send(self.held)
            self.held = None
        self.tr.send(data)
        self.sent += 1

    def run(self, duration=0.0, stop=lambda: False):
        self.log('start', dt=self.dt)
        t0 = t_start = time.monotonic()
        k = 0
        next_hb = t0
        while not stop():
            now = time.monotonic()
            if duration and now - t_start > duration:    # t0 is re-based when behind
                break
            self._receive()
            self._faults_log()
            safe = self._move()
            now_ns = time.monotonic_ns()
            self._emit(self.tr.encode_sensor(self._frame(safe, now_ns)), now)
            self.frames += 1
            while self.delayed and self.delayed[0][0] <= now:
                self.tr.send(heapq.heappop(self.delayed)[2])
            if now >= next_hb:
                next_hb = now + 0.05
                if not self._active('link_down'):
                    status = STATUS_HYDRAULICS_ON | (STATUS_SAFE if safe else 0) | (
                        STATUS_ESTOP if self.estop else 0)
                    self.tr.send(self.tr.heartbeat(status, now_ns))
            k += 1
            delay = t0 + k * self.dt - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -0.5:
                t0, k = time.monotonic(), 0      # fell far behind: re-base, do not burst
        self.log('summary', commands=self.commands, sent=self.sent, dropped=self.dropped,
                 rx_errors=self.tr.errors, samples=self.plant.index,
                 max_abs_position_m=self.max_abs_pos, epoch=getattr(self.tr, 'epoch', None))


def ros_overrides(ros_args, parser):
    """The options among ROS arguments: ``-p NAME:=VALUE`` (what ``his launch`` makes of a
    stack's ``param_overrides`` and of ``--set fake_rig.NAME=VALUE``) for an option
    ``--NAME`` of ``parser`` (``_`` for ``-``: ``key_file`` is ``--key-file``), as command-line
    options that come after the stack's ``args`` and so override them. Every other ROS
    argument (remappings, params files, parameters of no option) is ignored."""
    known = set(vars(parser.parse_args([])))
    out = []
    for flag, value in zip(ros_args, ros_args[1:], strict=False):
        if flag not in ('-p', '--param') or ':=' not in value:
            continue
        name, _, text = value.partition(':=')
        if name in known:
            out += [f'--{name.replace("_", "-")}', text.strip("'\"")]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog='python -m his.rig.fake_rig', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--listen', default='127.0.0.1:47001', help='HOST:PORT for commands')
    ap.add_argument('--send-to', default='127.0.0.1:47002', help='HOST:PORT of the bridge')
    ap.add_argument('--rate-hz', type=float, default=500.0, help='sensor frame rate (Hz)')
    ap.add_argument('--fault', action='append', default=[], help='KIND@START[+DUR][:PARAM]')
    ap.add_argument('--log', help='JSON-lines event log file')
    ap.add_argument('--duration', type=float, default=0.0, help='run time (s); 0 = until SIGINT')
    ap.add_argument('--rig-timeout-s', type=float, default=0.1, help="the rig's own watchdog")
    ap.add_argument('--vehicle', default=DEFAULT_VEHICLE)
    ap.add_argument('--key-file', default='', help='rig-link key file (his.rig.auth; mode '
                    '0600); required with --transport udp')
    ap.add_argument('--transport', choices=('udp', 'can'), default='udp')
    ap.add_argument('--can-interface', default='udp_multicast')
    ap.add_argument('--can-channel', default=None)
    argv = sys.argv[1:] if argv is None else list(argv)
    if '--ros-args' in argv:             # started by `his launch`
        at = argv.index('--ros-args')
        argv = argv[:at] + ros_overrides(argv[at + 1:], ap)
    args = ap.parse_args(argv)
    stopped = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, f: stopped.append(s))
    try:
        if not 1 <= args.rate_hz <= 5000:
            raise ParameterError(f'--rate-hz {args.rate_hz} must be in [1, 5000]')
        faults = [parse_fault(f) for f in args.fault]
        if args.transport == 'udp':
            if not args.key_file:
                raise ParameterError('--key-file is required with --transport udp (protocol '
                                     '3.0 authenticates every datagram; `python -m '
                                     'his.rig.auth keygen PATH` makes a key)')
            tr = UdpTransport(_addr(args.listen), _addr(args.send_to), load_key(args.key_file))
        else:
            tr = CanRigTransport(args.can_interface, args.can_channel)
        log = open(args.log, 'a') if args.log else None  # noqa: SIM115
        try:
            FakeRig(tr, args.rate_hz, faults, log, args.rig_timeout_s, args.vehicle).run(
                args.duration, lambda: bool(stopped))
        finally:
            tr.close()
            if log:
                log.close()
    except (HisError, OSError) as exc:
        print(f'fake_rig: error: {exc}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
