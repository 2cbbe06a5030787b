"""``can`` rig driver: python-can + cantools with the shipped DBC (src/his/data/rig/his_rig.dbc).

The rig's sensor ECU sends one sample as SENSOR_DEFLECTION, SENSOR_BODY, SENSOR_HUB,
SENSOR_PRESSURE, SENSOR_ACTUATOR and finally SENSOR_STATUS (which carries the validity
mask, the rig status and an 8-bit sample counter, and completes the sample). The bridge
sends a command as CMD_POSTS, CMD_LATERAL_VALVES and CMD_SERVO (with an 8-bit counter,
completing it), plus HEARTBEAT_BRIDGE every ``heartbeat_period_s`` and ESTOP. Signals are
little-endian (Intel) fixed point: positions 0.01 mm, accelerations 0.01 m/s^2 (hubs
0.05 m/s^2), rates 1e-4 rad/s, pressures 500 Pa. Velocity feed-forward is not carried.

Link epoch (DBC version 2.0): each side draws a random non-zero 16-bit epoch at every
start (:func:`new_epoch`) and sends it in every frame that completes or announces
something: the bridge in CMD_SERVO, HEARTBEAT_BRIDGE and ESTOP, the rig in SENSOR_PRESSURE
and HEARTBEAT_RIG. The receiver (:class:`EpochTracker`) takes the first epoch it sees;
a different one later is a restarted peer: its counter history is forgotten (so its
counters, which start again at 0, are not dropped as old) and the restart is counted
(bridge side: ``LinkStats.peer_restarts``, which the watchdog trips on as
``peer_restart``; rig side: a ``('restart', epoch, None)`` item, on which the fake rig
forgets the last command and holds). Frames of an epoch the link has left (the last 8)
are dropped and counted (``stale_epoch``); epoch 0 is malformed (``invalid_epoch``).

Error handling: CAN error frames count as CRC errors (the bus checks the CRC in
hardware), counter jumps as sequence errors (gap: accepted; duplicate or older: dropped),
a sample whose parts did not all arrive since the previous SENSOR_STATUS is dropped and
counted (``incomplete``). A value beyond a signal's range is clipped and counted
(``encode_clipped``), never silently. :class:`CanRigTransport` is the same codec from
the rig's side, used by the fake rig (``python -m his.rig.fake_rig --transport can``).
"""

import secrets
import time
from collections import Counter
from pathlib import Path

import numpy as np

from his.errors import ParameterError
from his.rig.driver import RigDriver
from his.rig.frames import (
    MODE_ACTIVE,
    MODE_SAFE,
    N_SENSOR,
    STATUS_ESTOP,
    CommandFrame,
    SensorFrame,
)
from his.rig.protocol import EStop

DBC_PATH = Path(__file__).resolve().parents[2] / 'data' / 'rig' / 'his_rig.dbc'
COUNTER_MOD = 256
EPOCH_MOD = 1 << 16                 # the CAN link epoch is 16 bits (1..65535)
SENSOR_PARTS = {
    'SENSOR_DEFLECTION': (('DeflFL', 0), ('DeflFR', 1), ('DeflRL', 2), ('DeflRR', 3)),
    'SENSOR_BODY': (('AccelVert', 4), ('AccelLat', 5), ('AccelLong', 6), ('PitchRate', 14)),
    'SENSOR_HUB': (('HubAccelFL', 7), ('HubAccelFR', 8), ('HubAccelRL', 9), ('HubAccelRR', 10)),
    'SENSOR_PRESSURE': (('CircuitPressure1', 11), ('CircuitPressure2', 12), ('RollRate', 13)),
}
POST_POS = ('PostPosFL', 'PostPosFR', 'PostPosRL', 'PostPosRR')
POST_SET = ('PostSetFL', 'PostSetFR', 'PostSetRL', 'PostSetRR')


def _imports():
    try:
        import can
        import cantools
    except ImportError as exc:      # pragma: no cover - both are in requirements.txt
        raise ParameterError(f'can driver needs python-can and cantools: {exc}') from exc
    return can, cantools


def new_epoch():
    """A random non-zero 16-bit link epoch for one run of a CAN sender."""
    return 1 + secrets.randbelow(EPOCH_MOD - 1)


class EpochTracker:
    """The receiving side's view of the peer's link epoch (16-bit, non-zero).

    :meth:`accept` returns ``'first'`` (the first epoch seen), ``'ok'`` (the current one),
    ``'restart'`` (a new epoch: a restarted peer; ``restarts`` counts them), ``'stale'``
    (one of the last 8 epochs this link has left: a late frame of the peer's previous
    run) or ``'invalid'`` (0 or out of range).
    """

    RETIRED = 8

    def __init__(self):
        self.epoch = None
        self.restarts = 0
        self._retired = []

    def accept(self, epoch):
        e = int(epoch)
        if e == self.epoch:
            return 'ok'
        if not 1 <= e < EPOCH_MOD:
            return 'invalid'
        if e in self._retired:
            return 'stale'
        if self.epoch is None:
            self.epoch = e
            return 'first'
        self._retired = (self._retired + [self.epoch])[-self.RETIRED:]
        self.epoch = e
        self.restarts += 1
        return 'restart'


class CanCodec:
    """DBC-based encoding of the rig's frames into python-can messages."""

    def __init__(self, dbc_path=None):
        self.can, cantools = _imports()
        path = Path(dbc_path) if dbc_path else DBC_PATH
        try:
            self.db = cantools.database.load_file(str(path))
        except (OSError, Exception) as exc:  # noqa: BLE001 - cantools raises many types
            raise ParameterError(f'can driver: cannot load DBC {path}: {exc}') from exc
        self.msg = {m.name: m for m in self.db.messages}
        need = set(SENSOR_PARTS) | {'SENSOR_ACTUATOR', 'SENSOR_STATUS', 'CMD_POSTS',
                                    'CMD_LATERAL_VALVES', 'CMD_SERVO', 'ESTOP',
                                    'HEARTBEAT_BRIDGE', 'HEARTBEAT_RIG'}
        missing = sorted(need - set(self.msg))
        if missing:
            raise ParameterError(f'can driver: DBC {path} lacks messages {missing}')
        self.by_id = {m.frame_id: m for m in self.db.messages}
        self.clipped = 0

    def message(self, name, values):
        m = self.msg[name]
        vals = {}
        for sig in m.signals:
            v = float(values.get(sig.name, 0.0))
            if not np.isfinite(v):
                v = 0.0
            lo, hi = sig.minimum, sig.maximum
            if lo is not None and hi is not None and not lo <= v <= hi:
                v = min(max(v, lo), hi)
                self.clipped += 1
            vals[sig.name] = v
        return self.can.Message(arbitration_id=m.frame_id, data=m.encode(vals, strict=False),
                                is_extended_id=False)

    def decode(self, msg):
        """(name, signal dict) or (None, None) for an unknown identifier."""
        m = self.by_id.get(msg.arbitration_id)
        if m is None:
            return None, None
        return m.name, m.decode(bytes(msg.data), decode_choices=False)

    # -- sensor side -----------------------------------------------------------------
    def encode_sensor(self, frame, counter, epoch):
        """The six frames of one sample; ``epoch`` (1..65535) goes into SENSOR_PRESSURE."""
        vals = np.where(frame.valid, frame.values, 0.0)
        out = []
        for name, sigs in SENSOR_PARTS.items():
            fields = {s: vals[i] for s, i in sigs}
            if name == 'SENSOR_PRESSURE':
                fields['Epoch'] = epoch
            out.append(self.message(name, fields))
        pos = frame.actuator_position
        out.append(self.message('SENSOR_ACTUATOR', dict(zip(POST_POS, pos[:4], strict=True))))
        mask = sum(1 << i for i in range(N_SENSOR) if frame.valid[i])
        out.append(self.message('SENSOR_STATUS', {
            'LatPosFront': pos[4], 'LatPosRear': pos[5], 'ValidMask': mask,
            'RigStatus': frame.status & 0xFF, 'SensorCounter': counter % COUNTER_MOD}))
        return out

    # -- command side ----------------------------------------------------------------
    def encode_command(self, cmd, counter, epoch):
        """The three frames of one command; ``epoch`` (1..65535) goes into CMD_SERVO."""
        v = [int(x) for x in cmd.valves]
        return [
            self.message('CMD_POSTS', dict(zip(POST_SET, cmd.post_position, strict=True))),
            self.message('CMD_LATERAL_VALVES', {
                'LatSetFront': cmd.lateral_position[0], 'LatSetRear': cmd.lateral_position[1],
                'Valve0': v[0], 'Valve1': v[1], 'Valve2': v[2], 'Valve3': v[3],
                'Mode': 1 if cmd.mode == MODE_ACTIVE else 0}),
            self.message('CMD_SERVO', {'ServoPressure1': cmd.servo_pressure[0],
                                       'ServoPressure2': cmd.servo_pressure[1],
                                       'CmdCounter': counter % COUNTER_MOD,
                                       'Epoch': epoch}),
        ]


class CounterTracker:
    """8-bit counter classification: d = (c - last) mod 256: 1 ok, 2..127 gap, else drop."""

    def __init__(self):
        self.last = None
        self.unwrapped = 0

    def accept(self, c):
        if self.last is None:
            self.last = c
            return True, 'ok'
        d = (c - self.last) % COUNTER_MOD
        if d == 0:
            return False, 'duplicate'
        if d >= COUNTER_MOD // 2:
            return False, 'old'
        self.last = c
        self.unwrapped += d
        return True, 'ok' if d == 1 else 'gap'


class CanDriver(RigDriver):
    """CAN link to the rig's valve controller and sensor ECU."""

    name = 'can'
    defaults = {
        'interface': 'virtual',          # python-can interface: socketcan, udp_multicast, ...
        'channel': 'his_rig',
        'bitrate': 500000,
        'dbc_path': '',                  # '' = the shipped his_rig.dbc
        'heartbeat_period_s': 0.02,
    }

    def on_configure(self, config, context=None):
        super().on_configure(config, context)
        self.codec = CanCodec(self.config['dbc_path'] or None)
        self.bus = None
        self.parts = {}
        self.counter = CounterTracker()
        self.epoch = new_epoch()          # this bridge run's link epoch
        self.peer = EpochTracker()        # the rig's
        self._stale_sample = ''           # 'stale'/'invalid': the sample being collected
        self.cmd_counter = 0
        self.hb_counter = 0
        self.next_hb = 0
        self.drops = Counter()

    def on_activate(self, now_ns):
        c = self.config
        kw = {'interface': c['interface'], 'channel': c['channel']}
        if c['interface'] not in ('virtual', 'udp_multicast'):
            kw['bitrate'] = int(c['bitrate'])
        try:
            self.bus = self.codec.can.Bus(**kw)
        except Exception as exc:  # noqa: BLE001 - python-can raises many types
            raise ParameterError(f'can driver: cannot open {c["interface"]}:{c["channel"]}: '
                                 f'{exc}') from exc

    def _peer_epoch(self, name, sig):
        """Check the rig's epoch in ``sig``; False = drop the frame."""
        ev = self.peer.accept(sig['Epoch'])
        if ev in ('stale', 'invalid'):
            if name == 'SENSOR_PRESSURE':    # the sample is dropped (and counted) whole
                self._stale_sample = ev
                return False
            self.drops[f'{ev}_epoch'] += 1
            self.stats.malformed += ev == 'invalid'
            return False
        if ev == 'restart':              # the rig restarted: its counters start again
            self.stats.peer_restarts = self.peer.restarts
            self.counter = CounterTracker()
        if name == 'SENSOR_PRESSURE':
            self._stale_sample = ''
        return True

    def _complete(self, sig, rx):
        st = self.stats
        if self._stale_sample:           # a sample of the rig's previous run (or epoch 0)
            self.drops[f'{self._stale_sample}_epoch'] += 1
            self.stats.malformed += self._stale_sample == 'invalid'
            self._stale_sample = ''
            self.parts = {}
            return None
        missing = [n for n in list(SENSOR_PARTS) + ['SENSOR_ACTUATOR'] if n not in self.parts]
        ok, event = self.counter.accept(int(sig['SensorCounter']))
        if event != 'ok':
            st.sequence_errors += 1
            self.drops[f'sequence_{event}'] += 1
        st.last_rx_ns = rx
        parts, self.parts = self.parts, {}
        if not ok:
            return None
        if missing:
            self.drops['incomplete'] += 1
            return None
        values = np.full(N_SENSOR, np.nan)
        for name, sigs in SENSOR_PARTS.items():
            for s, i in sigs:
                values[i] = parts[name][s]
        mask = int(sig['ValidMask'])
        valid = np.array([(mask >> i) & 1 == 1 for i in range(N_SENSOR)])
        pos = [parts['SENSOR_ACTUATOR'][s] for s in POST_POS] + [sig['LatPosFront'],
                                                                  sig['LatPosRear']]
        status = int(sig['RigStatus'])
        st.rig_status = status
        st.rig_estop = bool(status & STATUS_ESTOP)
        st.last_sensor_ns = rx
        st.sensor_frames += 1
        return SensorFrame(seq=self.counter.unwrapped, stamp_ns=rx,
                           values=np.where(valid, values, np.nan), valid=valid, status=status,
                           actuator_position=np.array(pos, dtype=float), rx_ns=rx)

    def read(self, now_ns):
        frames = []
        st = self.stats
        while True:
            msg = self.bus.recv(timeout=0.0)
            if msg is None:
                break
            rx = time.monotonic_ns()
            if msg.is_error_frame:
                st.crc_errors += 1
                self.drops['error_frame'] += 1
                continue
            try:
                name, sig = self.codec.decode(msg)
            except Exception:  # noqa: BLE001 - a frame that does not decode is dropped
                st.malformed += 1
                self.drops['undecodable'] += 1
                continue
            if name is None or not name.startswith(('SENSOR_', 'HEARTBEAT_RIG')):
                if name is None:
                    self.drops['unknown_id'] += 1
                continue
            if name in ('HEARTBEAT_RIG', 'SENSOR_PRESSURE') and not self._peer_epoch(name, sig):
                continue
            if name == 'HEARTBEAT_RIG':
                st.last_rx_ns = rx
                st.rig_status = int(sig['HbStatus'])
                st.rig_estop = bool(st.rig_status & STATUS_ESTOP)
            elif name == 'SENSOR_STATUS':
                frame = self._complete(sig, rx)
                if frame is not None:
                    frames.append(frame)
            else:
                self.parts[name] = sig
        return frames

    def _send(self, msgs):
        for m in msgs:
            try:
                self.bus.send(m)
            except Exception as exc:  # noqa: BLE001 - counted; the watchdog sees the rest
                self.drops[f'send_{exc.__class__.__name__}'] += 1
                return

    def write(self, cmd, now_ns):
        before = self.codec.clipped
        self._send(self.codec.encode_command(cmd, self.cmd_counter, self.epoch))
        if self.codec.clipped != before:
            self.drops['encode_clipped'] += self.codec.clipped - before
        self.cmd_counter = (self.cmd_counter + 1) % COUNTER_MOD
        if now_ns >= self.next_hb:
            self.next_hb = now_ns + int(float(self.config['heartbeat_period_s']) * 1e9)
            self._send([self.codec.message('HEARTBEAT_BRIDGE', {'HbCounter': self.hb_counter,
                                                                'Epoch': self.epoch})])
            self.hb_counter = (self.hb_counter + 1) % COUNTER_MOD

    def estop(self, engaged, now_ns):
        self._send([self.codec.message('ESTOP', {'Engage': int(bool(engaged)), 'Reason': 1,
                                                 'Epoch': self.epoch})] * 3)

    def on_deactivate(self, now_ns):
        if self.bus is not None:
            self.bus.shutdown()
            self.bus = None

    def reset_link(self):
        """Forget the counter history and a half-collected sample (after a re-arm); the
        epochs are kept."""
        self.counter = CounterTracker()
        self.parts = {}
        self._stale_sample = ''


class CanRigTransport:
    """The rig's side of the CAN link (for :mod:`his.rig.fake_rig`)."""

    def __init__(self, interface='virtual', channel='his_rig', dbc_path=None, bus=None):
        self.codec = CanCodec(dbc_path)
        self.bus = bus or self.codec.can.Bus(interface=interface, channel=channel or 'his_rig')
        self.counter = 0
        self.hb = 0
        self.epoch = new_epoch()              # this rig run's link epoch
        self.bridge = EpochTracker()          # the bridge's
        self.cmd_counter = CounterTracker()
        self.parts = {}
        self.errors = {'crc': 0, 'malformed': 0, 'sequence': 0, 'stale_epoch': 0}

    def encode_sensor(self, frame):
        msgs = self.codec.encode_sensor(frame, self.counter, self.epoch)
        self.counter = (self.counter + 1) % COUNTER_MOD
        return msgs

    def corrupt(self, msgs):
        """A corrupted sample shows up on a CAN bus as error frames."""
        return [self.codec.can.Message(is_error_frame=True, arbitration_id=0, data=b'')]

    def heartbeat(self, status, now_ns):
        m = self.codec.message('HEARTBEAT_RIG', {'HbCounter': self.hb, 'HbStatus': status,
                                                 'Epoch': self.epoch})
        self.hb = (self.hb + 1) % COUNTER_MOD
        return [m]

    def send(self, msgs):
        for m in msgs:
            try:
                self.bus.send(m)
            except Exception:  # noqa: BLE001, S110 - a full bus loses the frame, like CAN
                pass

    def _bridge_epoch(self, sig):
        """(keep the frame, restarted bridge) for the bridge's epoch in ``sig``."""
        ev = self.bridge.accept(sig['Epoch'])
        if ev in ('stale', 'invalid'):
            self.errors['stale_epoch' if ev == 'stale' else 'malformed'] += 1
            return False, False
        if ev == 'restart':                   # a new bridge numbers its commands from 0
            self.cmd_counter = CounterTracker()
        return True, ev == 'restart'

    def receive(self):
        """Yield ('command', counter, CommandFrame), ('estop', 0, EStop) and
        ('restart', epoch, None) (a new bridge epoch: a restarted bridge) items."""
        while True:
            msg = self.bus.recv(timeout=0.0)
            if msg is None:
                return
            if msg.is_error_frame:
                self.errors['crc'] += 1
                continue
            try:
                name, sig = self.codec.decode(msg)
            except Exception:  # noqa: BLE001 - e.g. a version-1 frame (shorter): dropped
                self.errors['malformed'] += 1
                continue
            if name in ('ESTOP', 'CMD_SERVO', 'HEARTBEAT_BRIDGE'):
                keep, restarted = self._bridge_epoch(sig)
                if restarted:
                    yield 'restart', self.bridge.epoch, None
                if not keep:
                    if name == 'CMD_SERVO':
                        self.parts = {}
                    continue
            if name == 'ESTOP':
                yield 'estop', 0, EStop(engage=bool(sig['Engage']), reason=int(sig['Reason']))
            elif name in ('CMD_POSTS', 'CMD_LATERAL_VALVES'):
                self.parts[name] = sig
            elif name == 'CMD_SERVO':
                parts, self.parts = self.parts, {}
                ok, _ = self.cmd_counter.accept(int(sig['CmdCounter']))
                if not ok or len(parts) < 2:
                    self.errors['sequence' if not ok else 'malformed'] += 1
                    continue
                lv = parts['CMD_LATERAL_VALVES']
                cmd = CommandFrame(mode=MODE_ACTIVE if int(lv['Mode']) else MODE_SAFE)
                cmd.post_position = np.array([parts['CMD_POSTS'][s] for s in POST_SET])
                cmd.lateral_position = np.array([lv['LatSetFront'], lv['LatSetRear']])
                cmd.valves = np.array([int(lv[f'Valve{i}']) for i in range(4)], dtype=np.uint8)
                cmd.servo_pressure = np.array([sig['ServoPressure1'], sig['ServoPressure2']])
                yield 'command', self.cmd_counter.unwrapped, cmd

    def close(self):
        self.bus.shutdown()
