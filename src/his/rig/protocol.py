"""The rig UDP datagram protocol, version 3.0 (specification: docs/rig-udp-protocol.md).

Every datagram is ``header (32 bytes) | payload | CRC-32 (4 bytes) | tag (32 bytes)``,
all fields little-endian. The CRC is zlib's CRC-32 (CRC-32/ISO-HDLC: polynomial
0x04C11DB7 reflected, init 0xFFFFFFFF, final XOR 0xFFFFFFFF) over the header and the
payload; the tag is HMAC-SHA256 (:mod:`his.rig.auth`) with the link key over every byte
before it (header, payload and CRC).

The header is defined once, in ``HEADER_FIELDS`` (name, struct code); :func:`_frame`
packs it and :func:`decode` unpacks it into :class:`Datagram`, so a field is added in one
place (and the major version raised, docs/rig-udp-protocol.md "Versioning").

| off | type | field                                                          |
|-----|------|----------------------------------------------------------------|
| 0   | u8[2]| magic ``b'HR'``                                                |
| 2   | u8   | version major (2)                                              |
| 3   | u8   | version minor (0)                                              |
| 4   | u8   | message type (1 sensor, 2 command, 3 heartbeat, 4 e-stop)      |
| 5   | u8   | flags (0; reserved)                                            |
| 6   | u16  | payload length (bytes)                                         |
| 8   | u32  | link epoch: random, non-zero, drawn at each start of the sender|
| 12  | u32  | sequence number (per sender and type, wraps 2^32 - 1 -> 0)     |
| 16  | u64  | sender timestamp (ns, sender's monotonic clock)                |
| 24  | u32  | peer epoch: the receiver's link epoch as the sender last saw it|
| 28  | u32  | key id of the link key (his.rig.auth.key_id_of)                |
"""

import secrets
import struct
import zlib
from dataclasses import dataclass

import numpy as np

from his.errors import HisError
from his.rig.auth import TAG_BYTES
from his.rig.frames import (
    N_ACTUATORS,
    N_CIRCUITS,
    N_LATERAL,
    N_POSTS,
    N_SENSOR,
    N_VALVES,
    CommandFrame,
    SensorFrame,
)

MAGIC = b'HR'
VERSION_MAJOR = 3
VERSION_MINOR = 0

TYPE_SENSOR = 1
TYPE_COMMAND = 2
TYPE_HEARTBEAT = 3
TYPE_ESTOP = 4
TYPE_NAMES = {TYPE_SENSOR: 'sensor', TYPE_COMMAND: 'command', TYPE_HEARTBEAT: 'heartbeat',
              TYPE_ESTOP: 'estop'}

#: The header, in wire order: (field, struct code). The one place that defines it.
HEADER_FIELDS = (('magic', '2s'), ('version_major', 'B'), ('version_minor', 'B'),
                 ('msg_type', 'B'), ('flags', 'B'), ('payload_length', 'H'),
                 ('epoch', 'I'), ('seq', 'I'), ('stamp_ns', 'Q'), ('peer_epoch', 'I'),
                 ('key_id', 'I'))
HEADER = struct.Struct('<' + ''.join(code for _, code in HEADER_FIELDS))      # 32 bytes
CRC = struct.Struct('<I')                       # 4 bytes
TRAILER = CRC.size + TAG_BYTES                  # 36 bytes: CRC-32, then the HMAC tag
#: cmd_echo u32, valid_mask u16, status u16, 15 channels f64, 6 actuator positions f64
SENSOR = struct.Struct(f'<IHH{N_SENSOR}d{N_ACTUATORS}d')      # 176 bytes
#: mode u8, reserved u8, valves u8[4], reserved u16, servo pressure f64[2],
#: post position f64[4], post velocity f64[4], lateral position f64[2], lateral velocity f64[2]
COMMAND = struct.Struct(f'<BB{N_VALVES}BH{N_CIRCUITS}d{N_POSTS}d{N_POSTS}d{N_LATERAL}d'
                        f'{N_LATERAL}d')                      # 120 bytes
#: last received sequence u32, status u16, reserved u16
HEARTBEAT = struct.Struct('<IHH')                             # 8 bytes
#: engage u8, reserved u8[3], reason code u32
ESTOP = struct.Struct('<B3xI')                                # 8 bytes
PAYLOADS = {TYPE_SENSOR: SENSOR, TYPE_COMMAND: COMMAND, TYPE_HEARTBEAT: HEARTBEAT,
            TYPE_ESTOP: ESTOP}
SEQ_MOD = 1 << 32
#: cmd_echo of a sensor frame before the rig has applied a command of the current epoch.
NO_COMMAND = 0xFFFFFFFF
MAX_DATAGRAM = HEADER.size + max(s.size for s in PAYLOADS.values()) + TRAILER + 1024
#: Drop kinds that are authentication failures (the watchdog's ``auth_burst``).
AUTH_KINDS = ('tag', 'tag_missing', 'key_id')


class ProtocolError(HisError, ValueError):
    """A datagram that must be dropped; ``kind`` names the check that failed.

    Kinds: ``'short'``, ``'magic'``, ``'version'``, ``'type'``, ``'length'``,
    ``'tag_missing'`` (a datagram exactly one tag too short), ``'crc'``, ``'key_id'``
    (bad tag, and the sender names another key), ``'tag'`` (bad tag), ``'payload'``
    (payload shorter than this version defines), ``'epoch'`` (epoch 0).
    """

    def __init__(self, kind, message):
        super().__init__(message)
        self.kind = kind


@dataclass
class Heartbeat:
    last_rx_seq: int = 0
    status: int = 0


@dataclass
class EStop:
    engage: bool = True
    reason: int = 0


@dataclass
class Datagram:
    """A decoded datagram: header fields and the decoded payload object."""

    msg_type: int
    seq: int
    stamp_ns: int
    version: tuple
    body: object
    epoch: int = 0
    peer_epoch: int = 0


def new_epoch():
    """A random non-zero link epoch (u32) for one run of a sender."""
    return 1 + secrets.randbelow(SEQ_MOD - 1)


def crc32(data):
    """CRC-32/ISO-HDLC of ``data`` (zlib.crc32; check value of b'123456789' is 0xCBF43926)."""
    return zlib.crc32(data) & 0xFFFFFFFF


def _frame(msg_type, seq, stamp_ns, payload, epoch, key, peer_epoch):
    fields = {'magic': MAGIC, 'version_major': VERSION_MAJOR, 'version_minor': VERSION_MINOR,
              'msg_type': msg_type, 'flags': 0, 'payload_length': len(payload),
              'epoch': int(epoch) % SEQ_MOD, 'seq': int(seq) % SEQ_MOD,
              'stamp_ns': int(stamp_ns) & 0xFFFFFFFFFFFFFFFF,
              'peer_epoch': int(peer_epoch) % SEQ_MOD, 'key_id': key.key_id}
    head = HEADER.pack(*(fields[name] for name, _ in HEADER_FIELDS))
    body = head + payload
    body += CRC.pack(crc32(body))
    return body + key.tag(body)


def _mask(valid):
    m = 0
    for i, v in enumerate(valid):
        if v:
            m |= 1 << i
    return m


def encode_sensor(frame, epoch=1, *, key, peer_epoch=0):
    """Encode a :class:`SensorFrame` (its ``seq`` and ``stamp_ns`` go into the header).

    Every encoder takes the sender's link ``epoch``, the link ``key``
    (:class:`his.rig.auth.LinkKey`) and ``peer_epoch``, the receiver's epoch as the
    sender last accepted it (0 = none yet), and returns the datagram (bytes).
    """
    values = np.where(frame.valid, frame.values, np.nan).astype(float)
    payload = SENSOR.pack(int(frame.cmd_echo) % SEQ_MOD, _mask(frame.valid),
                          int(frame.status) & 0xFFFF, *values.tolist(),
                          *np.asarray(frame.actuator_position, float).tolist())
    return _frame(TYPE_SENSOR, frame.seq, frame.stamp_ns, payload, epoch, key, peer_epoch)


def encode_command(cmd, seq, stamp_ns, epoch=1, *, key, peer_epoch=0):
    """Encode a :class:`CommandFrame`."""
    valves = [int(v) & 0xFF for v in cmd.valves]
    payload = COMMAND.pack(int(cmd.mode) & 0xFF, 0, *valves, 0,
                           *np.asarray(cmd.servo_pressure, float).tolist(),
                           *np.asarray(cmd.post_position, float).tolist(),
                           *np.asarray(cmd.post_velocity, float).tolist(),
                           *np.asarray(cmd.lateral_position, float).tolist(),
                           *np.asarray(cmd.lateral_velocity, float).tolist())
    return _frame(TYPE_COMMAND, seq, stamp_ns, payload, epoch, key, peer_epoch)


def encode_heartbeat(hb, seq, stamp_ns, epoch=1, *, key, peer_epoch=0):
    return _frame(TYPE_HEARTBEAT, seq, stamp_ns,
                  HEARTBEAT.pack(int(hb.last_rx_seq) % SEQ_MOD, int(hb.status) & 0xFFFF, 0),
                  epoch, key, peer_epoch)


def encode_estop(es, seq, stamp_ns, epoch=1, *, key, peer_epoch=0):
    return _frame(TYPE_ESTOP, seq, stamp_ns, ESTOP.pack(1 if es.engage else 0,
                                                        int(es.reason) & 0xFFFFFFFF),
                  epoch, key, peer_epoch)


def decode(data, key):
    """Decode one datagram; raise :class:`ProtocolError` for anything to be dropped.

    Rules (docs/rig-udp-protocol.md, "Receiver checks"), in order: magic, major version
    == 3 (any minor accepted), length >= 36 bytes, known type, datagram length == 32 +
    payload length + 36 (one tag short: ``'tag_missing'``), CRC, HMAC-SHA256 tag with
    ``key`` (:class:`his.rig.auth.LinkKey`; ``'key_id'`` when the sender names another
    key, else ``'tag'``), payload length >= the length this version defines (extra
    trailing payload bytes from a newer minor version are ignored), epoch != 0. Nothing
    of an unauthenticated datagram but its first 4 bytes is looked at before the tag check
    except the lengths and the CRC.
    """
    data = bytes(data)
    if len(data) < 4:
        raise ProtocolError('short', f'datagram of {len(data)} bytes has no header')
    if data[:2] != MAGIC:
        raise ProtocolError('magic', f'bad magic {data[:2]!r}, expected {MAGIC!r}')
    major, minor = data[2], data[3]
    if major != VERSION_MAJOR:
        raise ProtocolError('version', f'protocol version {major}.{minor} not supported '
                            f'(need major {VERSION_MAJOR}; 2.0 had no authentication tag)')
    if len(data) < HEADER.size + CRC.size:
        raise ProtocolError('short', f'datagram of {len(data)} bytes is shorter than a '
                            f'{HEADER.size + CRC.size}-byte header and CRC')
    head = dict(zip((name for name, _ in HEADER_FIELDS), HEADER.unpack_from(data),
                    strict=True))
    msg_type, plen, seq, stamp = (head['msg_type'], head['payload_length'], head['seq'],
                                  head['stamp_ns'])
    if msg_type not in PAYLOADS:
        raise ProtocolError('type', f'unknown message type {msg_type}')
    want_len = HEADER.size + plen + TRAILER
    if len(data) == want_len - TAG_BYTES:
        raise ProtocolError('tag_missing', f'datagram of {len(data)} bytes carries no '
                            f'authentication tag (a 3.0 datagram is {want_len} bytes)')
    if len(data) != want_len:
        raise ProtocolError('length', f'datagram is {len(data)} bytes but its header announces '
                            f'{want_len}')
    end = HEADER.size + plen
    (want,) = CRC.unpack_from(data, end)
    got = crc32(data[:end])
    if want != got:
        raise ProtocolError('crc', f'CRC mismatch: datagram carries 0x{want:08X}, computed '
                            f'0x{got:08X}')
    if not key.verify(data[:end + CRC.size], data[end + CRC.size:]):
        if head['key_id'] != key.key_id:
            raise ProtocolError('key_id', f'bad authentication tag; the sender names key id '
                                f'0x{head["key_id"]:08X}, this side holds 0x{key.key_id:08X} '
                                f'(another key file?)')
        raise ProtocolError('tag', 'bad authentication tag (HMAC-SHA256): forged or altered')
    spec = PAYLOADS[msg_type]
    if plen < spec.size:
        raise ProtocolError('payload', f'{TYPE_NAMES[msg_type]} payload of {plen} bytes is '
                            f'shorter than the {spec.size} bytes of version 3.0')
    if head['epoch'] == 0:
        raise ProtocolError('epoch', 'link epoch 0 (a sender draws a non-zero epoch)')
    fields = spec.unpack_from(data, HEADER.size)
    if msg_type == TYPE_SENSOR:
        echo, mask, status = fields[:3]
        values = np.array(fields[3:3 + N_SENSOR], dtype=float)
        valid = np.array([(mask >> i) & 1 == 1 for i in range(N_SENSOR)])
        valid &= np.isfinite(values)
        body = SensorFrame(seq=seq, stamp_ns=stamp, values=values, valid=valid, status=status,
                           actuator_position=np.array(fields[3 + N_SENSOR:], dtype=float),
                           cmd_echo=echo)
    elif msg_type == TYPE_COMMAND:
        mode, _r, *rest = fields
        valves = np.array(rest[:N_VALVES], dtype=np.uint8)
        f = np.array(rest[N_VALVES + 1:], dtype=float)
        c, p = N_CIRCUITS, N_POSTS
        body = CommandFrame(mode=mode, valves=valves, servo_pressure=f[:c],
                            post_position=f[c:c + p], post_velocity=f[c + p:c + 2 * p],
                            lateral_position=f[c + 2 * p:c + 2 * p + N_LATERAL],
                            lateral_velocity=f[c + 2 * p + N_LATERAL:])
    elif msg_type == TYPE_HEARTBEAT:
        body = Heartbeat(last_rx_seq=fields[0], status=fields[1])
    else:
        body = EStop(engage=bool(fields[0]), reason=fields[1])
    return Datagram(msg_type=msg_type, seq=seq, stamp_ns=stamp, version=(major, minor),
                    body=body, epoch=head['epoch'], peer_epoch=head['peer_epoch'])


class SequenceTracker:
    """Classify the sequence numbers of one (sender, type) stream: the replay window.

    ``d = (seq - last) mod 2^32``: d == 1 in order; 2 <= d < 2^31 a gap of d - 1 lost
    datagrams (accepted); d == 0 duplicate or d >= 2^31 older than the last (both dropped:
    a replayed datagram of this stream is one of them). The window is one datagram wide:
    a datagram is accepted only if it is newer than every one accepted before. The first
    datagram is accepted whatever its number. :meth:`reset` (a re-arm) only stops the
    next gap from being counted as lost: older datagrams stay refused, so a re-arm does
    not open the stream to replays.
    """

    def __init__(self):
        self.last = None
        self.lost = 0
        self.out_of_order = 0
        self.duplicates = 0
        self._resync = False

    def reset(self):
        self._resync = True

    def forget(self):
        """A new stream (a new epoch of the peer): the next datagram is the first."""
        self.last = None
        self._resync = False

    def accept(self, seq):
        """Return ``(accepted, event)`` with event in {'ok', 'gap', 'duplicate', 'old'}."""
        if self.last is None:
            self.last = seq
            return True, 'ok'
        d = (seq - self.last) % SEQ_MOD
        if d == 1:
            self.last = seq
            self._resync = False
            return True, 'ok'
        if d == 0:
            self.duplicates += 1
            return False, 'duplicate'
        if d < SEQ_MOD // 2:
            self.last = seq
            if self._resync:
                self._resync = False
                return True, 'ok'
            self.lost += d - 1
            return True, 'gap'
        self.out_of_order += 1
        return False, 'old'


class PeerLink:
    """The receiving side's view of one peer: its link epoch and per-type sequences.

    :meth:`accept` applies receiver checks 9-11 of docs/rig-udp-protocol.md to a decoded,
    authenticated datagram:

    - a datagram of an epoch this link has left is dropped (``'stale_epoch'``: a late or
      replayed datagram of the peer's previous run); retired epochs are kept for the
      whole run;
    - ``heard`` is set to the datagram's epoch: the value this side sends back as
      ``peer_epoch`` (:meth:`peer_epoch`);
    - a datagram whose ``peer_epoch`` is not ``own_epoch`` is dropped (``'unbound'``): it
      was not made for this run of the receiver (a peer that has not heard us yet, or a
      replay of an earlier run). Only bound datagrams change the link's state;
    - the first bound datagram, and the first of a new epoch (a restarted peer), is
      accepted whatever its sequence number: every sequence history is forgotten and
      ``restarts`` counts the restart (event ``'restart'``);
    - then the per-type :class:`SequenceTracker` decides.
    """

    def __init__(self, types, own_epoch):
        self.types = tuple(types)
        self.own_epoch = int(own_epoch)
        self.epoch = None
        self.heard = None
        self.restarts = 0
        self._retired = set()
        self.seq = {t: SequenceTracker() for t in self.types}

    def peer_epoch(self):
        """The peer's epoch to put in our datagrams (0 while none was heard)."""
        return self.heard or 0

    def reset(self):
        """Re-arm: the next gap of each stream is not counted as lost (replays stay out)."""
        for tr in self.seq.values():
            tr.reset()

    def accept(self, dg):
        """Return ``(accepted, event)``; event in {'ok', 'gap', 'duplicate', 'old',
        'restart', 'stale_epoch', 'unbound'} ('restart' = first datagram of a new peer
        epoch)."""
        if dg.epoch in self._retired:
            return False, 'stale_epoch'
        self.heard = dg.epoch
        if dg.peer_epoch != self.own_epoch:
            return False, 'unbound'
        event = None
        if dg.epoch != self.epoch:
            if self.epoch is not None:
                self._retired.add(self.epoch)
                self.restarts += 1
                event = 'restart'
            self.epoch = dg.epoch
            for tr in self.seq.values():
                tr.forget()
        ok, seq_event = self.seq[dg.msg_type].accept(dg.seq)
        return ok, event or seq_event
