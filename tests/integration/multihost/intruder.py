"""A host on the rig network without the key: captures the rig link, then attacks it.

    python intruder.py --rig HOST:PORT --bridge HOST:PORT --capture-s 1.5 --attack-s 1.5 \
        --out result.json [--replay-from capture.bin] [--save capture.bin]

Run in its own network namespace of the test bed, whose switch mirrors the rig link to it
(his.netbed.bed.NetBed.mirror). It listens on a raw packet socket (AF_PACKET) for
``--capture-s`` s and keeps every UDP payload of the rig link (genuine, authenticated
datagrams), then for ``--attack-s`` s sends, in turn, to the rig and to the bridge:

- forged: command frames moving every post to +50 mm (sensor frames claiming +50 mm
  towards the bridge) made with a guessed key, with the sequence numbers and link
  epochs it saw;
- altered: a captured datagram with a set-point changed and the CRC fixed (the tag kept);
- truncated: captured datagrams with the tag cut off;
- replayed: captured datagrams, unchanged;
- stale (``--replay-from``): datagrams captured during an earlier run of the rig.

It writes what it sent, by kind, to ``--out`` (JSON).
"""

import argparse
import json
import socket
import struct
import time

import numpy as np

from his.rig import protocol as proto
from his.rig.auth import TAG_BYTES, LinkKey
from his.rig.frames import MODE_ACTIVE, CommandFrame, SensorFrame

ETH_P_ALL = 0x0003
GUESS = LinkKey.from_bytes(b'0123456789abcdef0123456789abcdef')   # not the key


def _addr(text):
    host, _, port = text.rpartition(':')
    return host, int(port)


def capture(seconds, ports):
    """UDP payloads to any of ``ports`` seen on eth0 for ``seconds``: [(dst port, bytes)]."""
    s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
    s.bind(('eth0', 0))
    s.settimeout(0.1)
    out = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            frame = s.recv(65536)
        except TimeoutError:
            continue
        if len(frame) < 42 or frame[12:14] != b'\x08\x00' or frame[23] != 17:   # IPv4/UDP
            continue
        ihl = (frame[14] & 0x0F) * 4
        udp = 14 + ihl
        dport = struct.unpack_from('!H', frame, udp + 2)[0]
        if dport in ports:
            out.append((dport, bytes(frame[udp + 8:])))
    s.close()
    return out


def forgeries(captured, rig_port):
    """Datagrams a sender without the key can make from what it saw."""
    evil = CommandFrame(mode=MODE_ACTIVE)
    evil.post_position = np.full(4, 0.05)
    out = []
    seen = {}
    for port, data in captured:
        try:
            head = proto.HEADER.unpack_from(data)
        except struct.error:
            continue
        names = [n for n, _ in proto.HEADER_FIELDS]
        seen[port] = dict(zip(names, head, strict=True))
    for port, h in seen.items():
        for k in range(1, 20):
            if port == rig_port:
                out.append(('forged', port, proto.encode_command(
                    evil, h['seq'] + 1000 * k, h['stamp_ns'], h['epoch'], key=GUESS,
                    peer_epoch=h['peer_epoch'])))
            else:
                fr = SensorFrame(seq=h['seq'] + 1000 * k, stamp_ns=h['stamp_ns'], status=1,
                                 actuator_position=np.full(6, 0.05))
                out.append(('forged', port, proto.encode_sensor(
                    fr, h['epoch'], key=GUESS, peer_epoch=h['peer_epoch'])))
    for port, data in captured[-200:]:
        if len(data) < 100:
            continue
        end = len(data) - proto.TRAILER
        body = bytearray(data[:end])
        body[40] ^= 0x10                                   # a set-point byte
        out.append(('altered', port, bytes(body) + proto.CRC.pack(proto.crc32(bytes(body)))
                    + data[end + 4:]))
        out.append(('truncated', port, data[:-TAG_BYTES]))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument('--rig', required=True, help='HOST:PORT the rig listens on')
    ap.add_argument('--bridge', required=True, help='HOST:PORT the bridge listens on')
    ap.add_argument('--capture-s', type=float, default=1.5)
    ap.add_argument('--attack-s', type=float, default=1.5)
    ap.add_argument('--replay-from', help='a capture of an earlier run (stale datagrams)')
    ap.add_argument('--save', help='write the capture here')
    ap.add_argument('--out', required=True)
    args = ap.parse_args(argv)
    rig, bridge = _addr(args.rig), _addr(args.bridge)
    to = {rig[1]: rig, bridge[1]: bridge}
    sent = {'forged': 0, 'altered': 0, 'truncated': 0, 'replayed': 0, 'stale': 0}
    captured = capture(args.capture_s, set(to)) if args.capture_s > 0 else []
    if args.save:
        with open(args.save, 'w') as fh:
            json.dump([(p, d.hex()) for p, d in captured], fh)
    attack = forgeries(captured, rig[1]) + [('replayed', p, d) for p, d in captured]
    if args.replay_from:
        with open(args.replay_from) as fh:
            attack += [('stale', p, bytes.fromhex(d)) for p, d in json.load(fh)]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    end = time.monotonic() + args.attack_s
    i = 0
    while attack and time.monotonic() < end:
        kind, port, data = attack[i % len(attack)]
        try:
            sock.sendto(data, to[port])
            sent[kind] += 1
        except OSError:
            pass
        i += 1
        if i % 20 == 0:
            time.sleep(0.002)
    with open(args.out, 'w') as fh:
        json.dump({'captured': len(captured), 'sent': sent}, fh)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
