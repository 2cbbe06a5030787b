"""Fuzz: random and mutated frames into the rig protocol decoders (issue 13, deliverable 6).

UDP (his.rig.protocol.decode): a datagram either decodes or raises ProtocolError (the
receiver's drop, with its kind); half of the mutated datagrams get a recomputed CRC and
authentication tag (what a holder of the key could send) so the fuzz reaches the payload
parsing, a quarter only a recomputed CRC (a forger without the key: dropped ``tag``).
A decoded sensor frame never marks a non-finite channel
valid. CAN (his.rig.drivers.can.CanDriver.read over a python-can virtual bus): random
identifiers and payloads are counted as drops, never raised, and never give a non-finite
valid channel. Seeded and bounded.
"""

import random
import time

import numpy as np
import pytest

from his.rig import protocol
from his.rig.auth import LinkKey
from his.rig.frames import MODE_ACTIVE, N_SENSOR, CommandFrame, SensorFrame

SEED = 1713
KEY = LinkKey.from_bytes(bytes(range(32)))
CASES = 3000


def _bases(rng):
    """Valid datagrams of every type, with awkward values (NaN, Inf, 1e300, -0)."""
    awkward = [0.0, -0.0, 1e300, -1e300, np.nan, np.inf, 1e-320, 0.076]
    out = []
    for k in range(8):
        values = np.array([rng.choice(awkward) for _ in range(N_SENSOR)], dtype=float)
        valid = np.array([rng.random() < 0.7 for _ in range(N_SENSOR)])
        out.append(protocol.encode_sensor(key=KEY, frame=SensorFrame(
            seq=k, stamp_ns=k * 1000, values=values, valid=valid, status=rng.getrandbits(16),
            actuator_position=np.array([rng.choice(awkward) for _ in range(6)]))))
        cmd = CommandFrame(mode=MODE_ACTIVE)
        cmd.post_position = np.array([rng.choice(awkward) for _ in range(4)])
        out.append(protocol.encode_command(cmd, k, k * 1000, key=KEY))
        out.append(protocol.encode_heartbeat(protocol.Heartbeat(k, rng.getrandbits(16)), k, 0,
                                             key=KEY))
        out.append(protocol.encode_estop(protocol.EStop(bool(k % 2), k), k, 0, key=KEY))
    return out


def _mutate(data, rng):
    data = bytearray(data)
    kind = rng.randrange(5)
    if kind == 0:
        return bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 200)))
    if kind == 1:
        for _ in range(rng.randrange(1, 6)):
            data[rng.randrange(len(data))] = rng.getrandbits(8)
    elif kind == 2:
        data = data[:rng.randrange(len(data))]
    elif kind == 3:
        pos = rng.randrange(len(data))
        data[pos:pos] = bytes(rng.getrandbits(8) for _ in range(rng.randrange(1, 40)))
    else:                              # payload bytes only: header and framing intact
        for _ in range(rng.randrange(1, 10)):
            data[rng.randrange(32, max(33, len(data) - 36))] = rng.getrandbits(8)
    t = protocol.TRAILER
    r = rng.random()
    if r < 0.75 and len(data) >= t:                    # make the CRC right again
        data[-t:-t + 4] = protocol.CRC.pack(protocol.crc32(bytes(data[:-t])))
        if r < 0.5:                                    # ... and the tag (a key holder)
            data[-32:] = KEY.tag(bytes(data[:-32]))
    return bytes(data)


def test_udp_decode_drops_or_decodes():
    rng = random.Random(SEED)
    bases = _bases(rng)
    kinds, decoded = {}, 0
    for _ in range(CASES):
        data = _mutate(rng.choice(bases), rng)
        try:
            dg = protocol.decode(data, KEY)
        except protocol.ProtocolError as exc:
            kinds[exc.kind] = kinds.get(exc.kind, 0) + 1
            continue
        decoded += 1
        body = dg.body
        if isinstance(body, SensorFrame):
            assert np.isfinite(body.values[body.valid]).all()
    # the fuzz reached every check and also produced decodable frames
    assert decoded > 100, (decoded, kinds)
    assert {'short', 'magic', 'crc', 'length', 'tag'} <= set(kinds), kinds


def test_can_driver_counts_random_frames():
    can = pytest.importorskip('can')
    from his.rig.drivers.can import CanDriver
    channel = f'his_fuzz_{SEED}'
    drv = CanDriver()
    drv.on_configure({'interface': 'virtual', 'channel': channel})
    drv.on_activate(time.monotonic_ns())
    tx = can.Bus(interface='virtual', channel=channel)
    rng = random.Random(SEED)
    ids = sorted(drv.codec.by_id) + [0x7FF, 0x000, 0x123]
    try:
        got = 0
        for _batch in range(40):
            for _ in range(50):
                n = rng.randrange(0, 9)
                tx.send(can.Message(arbitration_id=rng.choice(ids), is_extended_id=False,
                                    data=bytes(rng.getrandbits(8) for _ in range(n))))
            frames = drv.read(time.monotonic_ns())
            for fr in frames:
                got += 1
                assert np.isfinite(fr.values[fr.valid]).all()
        assert sum(drv.drops.values()) > 0, drv.drops
    finally:
        tx.shutdown()
        drv.on_deactivate(0)
