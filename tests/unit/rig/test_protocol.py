"""UDP protocol codec (docs/rig-udp-protocol.md): layout, CRC, tag, worked examples, checks."""

import re
import struct
from pathlib import Path

import numpy as np
import pytest
from crccheck.crc import Crc32

from his.rig import protocol as p
from his.rig import protocol_examples as ex
from his.rig.auth import LinkKey
from his.rig.frames import N_SENSOR, SensorFrame

DOC = Path(__file__).resolve().parents[3] / 'docs' / 'rig-udp-protocol.md'
EPOCH = ex.EPOCH            # the link epoch of the worked examples
KEY = ex.EXAMPLE_KEY
K = {'key': KEY}


def _doc_hex(tag):
    text = DOC.read_text()
    m = re.search(rf'<!-- worked-example:{tag} -->\s*```\n(.*?)```', text, re.S)
    assert m, f'worked example {tag} missing from {DOC}'
    return bytes.fromhex(' '.join(line[6:] for line in m.group(1).strip().splitlines()))


def _example_command():
    return ex.example_command()


def test_crc_is_crc32_iso_hdlc():
    # check value of CRC-32/ISO-HDLC (Greg Cook's CRC catalogue): 0xCBF43926
    assert p.crc32(b'123456789') == 0xCBF43926
    assert Crc32.calc(b'123456789') == 0xCBF43926


def test_worked_examples_in_the_doc_are_the_codec_output():
    """The document's dumps are generated (python -m his.rig.protocol_examples --write)."""
    dumps = ex.doc_dumps(DOC.read_text())
    for name, data in ex.examples().items():
        assert dumps[name] == ex.hexdump(data), f'{name}: rerun protocol_examples --write'
        assert _doc_hex(name) == data


def test_worked_example_command_matches_doc_byte_for_byte():
    data = p.encode_command(_example_command(), seq=0x01020304, stamp_ns=1_000_000_000,
                            epoch=EPOCH, key=KEY, peer_epoch=ex.PEER_EPOCH)
    assert data == _doc_hex('command')
    assert len(data) == 32 + 120 + 4 + 32
    # CRC over header + payload by an independent implementation (crccheck)
    end = 32 + 120
    assert struct.unpack('<I', data[end:end + 4])[0] == Crc32.calc(data[:end]) == 0x3F1C1835
    # the tag: HMAC-SHA256 of everything before it, by hashlib's HMAC built by hand (RFC 2104:
    # H((K ^ opad) || H((K ^ ipad) || m)), K zero-padded to the 64-byte block)
    import hashlib
    k = KEY.secret.ljust(64, b'\0')
    inner = hashlib.sha256(bytes(b ^ 0x36 for b in k) + data[:end + 4]).digest()
    assert data[end + 4:] == hashlib.sha256(bytes(b ^ 0x5C for b in k) + inner).digest()
    # a few documented offsets (datagram offset = 32 + payload offset)
    assert data[0:2] == b'HR' and data[2] == 3 and data[4] == p.TYPE_COMMAND
    assert struct.unpack_from('<H', data, 6)[0] == 120
    assert struct.unpack_from('<I', data, 8)[0] == EPOCH
    assert struct.unpack_from('<I', data, 12)[0] == 0x01020304
    assert struct.unpack_from('<Q', data, 16)[0] == 1_000_000_000
    assert struct.unpack_from('<I', data, 24)[0] == ex.PEER_EPOCH
    assert struct.unpack_from('<I', data, 28)[0] == KEY.key_id == 0xF4D04617
    assert struct.unpack_from('<d', data, 32 + 8)[0] == 2.0e6
    assert struct.unpack_from('<4d', data, 32 + 24) == (0.01, 0.01, -0.005, -0.005)
    assert struct.unpack_from('<2d', data, 32 + 88) == (0.002, -0.002)


def test_worked_example_heartbeat_matches_doc():
    data = p.encode_heartbeat(p.Heartbeat(last_rx_seq=41, status=1), seq=7, stamp_ns=123456789,
                              epoch=EPOCH, key=KEY, peer_epoch=ex.PEER_EPOCH)
    assert data == _doc_hex('heartbeat')
    dg = p.decode(data, KEY)
    assert (dg.body.last_rx_seq, dg.body.status, dg.seq, dg.epoch, dg.peer_epoch) == (
        41, 1, 7, EPOCH, ex.PEER_EPOCH)
    assert struct.unpack('<I', data[40:44])[0] == Crc32.calc(data[:40])


def test_worked_example_sensor_matches_doc():
    fr = ex.example_sensor()
    vals = fr.values.copy()
    data = p.encode_sensor(fr, EPOCH, key=KEY, peer_epoch=ex.PEER_EPOCH)
    assert data == _doc_hex('sensor')
    assert len(data) == 32 + 176 + 4 + 32
    assert struct.unpack_from('<H', data, 32 + 4)[0] == 0x7F9F     # valid_mask
    assert struct.unpack('<I', data[208:212])[0] == Crc32.calc(data[:208])
    out = p.decode(data, KEY).body
    np.testing.assert_array_equal(out.values[out.valid], vals[np.isfinite(vals)])


def test_command_roundtrip():
    cmd = _example_command()
    dg = p.decode(p.encode_command(cmd, seq=5, stamp_ns=99, **K), KEY)
    assert dg.msg_type == p.TYPE_COMMAND and dg.seq == 5 and dg.stamp_ns == 99
    for f in ('valves', 'servo_pressure', 'post_position', 'post_velocity', 'lateral_position',
              'lateral_velocity'):
        np.testing.assert_array_equal(getattr(dg.body, f), getattr(cmd, f))
    assert dg.body.mode == 1


def test_sensor_roundtrip_and_validity():
    rng = np.random.default_rng(3)
    values = rng.normal(size=N_SENSOR)
    valid = np.ones(N_SENSOR, dtype=bool)
    valid[[5, 6]] = False
    fr = SensorFrame(seq=2**32 - 1, stamp_ns=2**63, values=values, valid=valid, status=5,
                     actuator_position=rng.normal(size=6), cmd_echo=17)
    data = p.encode_sensor(fr, **K)
    assert len(data) == 32 + 176 + 36
    out = p.decode(data, KEY).body
    np.testing.assert_array_equal(out.valid, valid)
    np.testing.assert_array_equal(out.values[valid], values[valid])
    assert np.isnan(out.values[5])            # invalid channels are sent as NaN
    np.testing.assert_array_equal(out.actuator_position, fr.actuator_position)
    assert (out.seq, out.stamp_ns, out.status, out.cmd_echo) == (2**32 - 1, 2**63, 5, 17)


def test_valid_bit_with_nan_value_is_invalid():
    fr = SensorFrame(values=np.full(N_SENSOR, np.nan), valid=np.ones(N_SENSOR, dtype=bool))
    assert not p.decode(p.encode_sensor(fr, **K), KEY).body.valid.any()


OTHER = LinkKey.from_bytes(bytes(range(1, 33)))     # another key (another key id)


def _retag(d, key=KEY):
    """Recompute CRC and tag of an altered datagram (what a key holder could send)."""
    end = len(d) - p.TRAILER
    body = d[:end] + p.CRC.pack(p.crc32(d[:end]))
    return body + key.tag(body)


@pytest.mark.parametrize('mutate, kind', [
    (lambda d: d[:2], 'short'),
    (lambda d: d[:35], 'short'),
    (lambda d: b'XX' + d[2:], 'magic'),
    (lambda d: d[:2] + b'\x02' + d[3:], 'version'),         # version 2.0: no tag
    (lambda d: d[:2] + b'\x01' + d[3:], 'version'),         # version 1.0: no epoch
    (lambda d: d[:4] + b'\x09' + d[5:], 'type'),
    (lambda d: d + b'\x00', 'length'),
    (lambda d: d[:-32], 'tag_missing'),                      # truncated: the tag stripped
    (lambda d: d[:-31], 'length'),
    (lambda d: d[:40] + bytes([d[40] ^ 1]) + d[41:], 'crc'),  # line noise in the payload
    # forged: payload changed, CRC recomputed (anyone can), tag kept
    (lambda d: (lambda x: x[:-36] + p.CRC.pack(p.crc32(x[:-36])) + x[-32:])(
        d[:32] + bytes([d[32] ^ 1]) + d[33:]), 'tag'),
    (lambda d: d[:-1] + bytes([d[-1] ^ 0x80]), 'tag'),       # tag altered
    (lambda d: d[:-32] + bytes(32), 'tag'),                  # zero tag
    (lambda d: _retag(d[:28] + struct.pack('<I', OTHER.key_id) + d[32:], OTHER), 'key_id'),
])
def test_receiver_checks(mutate, kind):
    data = p.encode_heartbeat(p.Heartbeat(1, 0), 1, 1, **K)
    assert p.decode(data, KEY).body.last_rx_seq == 1
    with pytest.raises(p.ProtocolError) as err:
        p.decode(mutate(data), KEY)
    assert err.value.kind == kind
    assert (kind in p.AUTH_KINDS) == (kind in ('tag', 'tag_missing', 'key_id'))


def test_another_key_is_diagnosed_with_both_key_ids():
    data = p.encode_heartbeat(p.Heartbeat(1, 0), 1, 1, key=OTHER)
    with pytest.raises(p.ProtocolError, match=f'0x{OTHER.key_id:08X}.*0x{KEY.key_id:08X}'):
        p.decode(data, KEY)


def _reframe(msg_type, payload, minor=0, epoch=1):
    head = p.HEADER.pack(p.MAGIC, 3, minor, msg_type, 0, len(payload), epoch, 1, 1, 0,
                         KEY.key_id)
    return _retag(head + payload + bytes(p.TRAILER))


def test_newer_minor_with_longer_payload_is_accepted_and_short_payload_rejected():
    payload = p.HEARTBEAT.pack(3, 1, 0)
    dg = p.decode(_reframe(p.TYPE_HEARTBEAT, payload + b'\x01\x02\x03\x04', minor=7), KEY)
    assert dg.version == (3, 7) and dg.body.last_rx_seq == 3
    with pytest.raises(p.ProtocolError) as err:
        p.decode(_reframe(p.TYPE_HEARTBEAT, payload[:6]), KEY)
    assert err.value.kind == 'payload'


def test_sequence_tracker_wrap_gap_duplicate_old():
    tr = p.SequenceTracker()
    assert tr.accept(2**32 - 2) == (True, 'ok')
    assert tr.accept(2**32 - 1) == (True, 'ok')
    assert tr.accept(0) == (True, 'ok')              # wrap 2^32 - 1 -> 0 is in order
    assert tr.accept(3) == (True, 'gap') and tr.lost == 2
    assert tr.accept(3) == (False, 'duplicate')
    assert tr.accept(2) == (False, 'old')
    assert tr.accept(2**32 - 5) == (False, 'old')   # d >= 2^31: older
    assert tr.accept(4) == (True, 'ok')


def test_sequence_reset_after_rearm_keeps_replays_out():
    """A re-arm does not count the next gap as lost, but an older datagram (a replay)
    stays refused (receiver check 11)."""
    tr = p.SequenceTracker()
    for k in (10, 11):
        assert tr.accept(k) == (True, 'ok')
    tr.reset()
    assert tr.accept(5) == (False, 'old')          # replayed
    assert tr.accept(11) == (False, 'duplicate')   # replayed
    assert tr.accept(20) == (True, 'ok') and tr.lost == 0
    assert tr.accept(22) == (True, 'gap') and tr.lost == 1


def test_epoch_zero_is_dropped():
    with pytest.raises(p.ProtocolError) as err:
        p.decode(_reframe(p.TYPE_HEARTBEAT, p.HEARTBEAT.pack(3, 1, 0), epoch=0), KEY)
    assert err.value.kind == 'epoch'
    assert all(p.new_epoch() != 0 for _ in range(1000))


OWN = 0x0A0A0A0A            # the receiver's own link epoch in the PeerLink tests


def _hb(seq, epoch, peer_epoch=OWN):
    return p.decode(p.encode_heartbeat(p.Heartbeat(0, 0), seq, 0, epoch, key=KEY,
                                       peer_epoch=peer_epoch), KEY)


def test_peer_link_resynchronises_on_a_new_epoch_and_drops_the_old_one():
    """Receiver checks 9-12: a restarted peer numbering from 0 again is accepted at once
    (a receiver without the epoch dropped its datagrams as reordered for ~12 s)."""
    link = p.PeerLink((p.TYPE_HEARTBEAT, p.TYPE_SENSOR), OWN)
    assert link.accept(_hb(5000, 11)) == (True, 'ok')
    assert link.accept(_hb(5001, 11)) == (True, 'ok')
    assert link.accept(_hb(0, 22)) == (True, 'restart') and link.restarts == 1
    assert link.accept(_hb(1, 22)) == (True, 'ok')
    assert link.accept(_hb(5002, 11)) == (False, 'stale_epoch')     # the old run, late
    assert link.accept(_hb(1, 22)) == (False, 'duplicate')
    plain = p.SequenceTracker()                   # what check 11 alone would do
    plain.accept(5001)
    assert plain.accept(0) == (False, 'old')


def test_peer_link_binding_refuses_datagrams_of_another_run_of_the_receiver():
    """Check 10: a valid-tag datagram made for an earlier run of this receiver (a replay of
    a recording) is 'unbound' and changes nothing; its epoch is only noted as heard."""
    link = p.PeerLink((p.TYPE_HEARTBEAT,), OWN)
    assert link.peer_epoch() == 0
    assert link.accept(_hb(7, 33, peer_epoch=0)) == (False, 'unbound')   # not heard us yet
    assert link.peer_epoch() == 33 and link.epoch is None               # handshake
    assert link.accept(_hb(8, 33)) == (True, 'ok') and link.epoch == 33
    # a replay recorded during an earlier run of this receiver (own epoch then 0x0B0B0B0B)
    assert link.accept(_hb(9, 44, peer_epoch=0x0B0B0B0B)) == (False, 'unbound')
    assert link.epoch == 33 and link.restarts == 0
    assert link.accept(_hb(9, 33)) == (True, 'ok')
    # retired epochs stay retired however many restarts follow (not only the last 8)
    for e in range(100, 120):
        assert link.accept(_hb(0, e))[1] == 'restart'
    assert link.accept(_hb(10, 33)) == (False, 'stale_epoch')


def test_header_is_defined_once():
    names = [n for n, _ in p.HEADER_FIELDS]
    assert names == ['magic', 'version_major', 'version_minor', 'msg_type', 'flags',
                     'payload_length', 'epoch', 'seq', 'stamp_ns', 'peer_epoch', 'key_id']
    assert p.HEADER.size == 32 and p.TRAILER == 36
