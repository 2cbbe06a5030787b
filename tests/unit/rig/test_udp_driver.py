"""UDP driver against the fake rig's UDP transport, in one process (loopback sockets).

Also the authenticated link (protocol 3.0): a third party on the network sends forged,
replayed, stale and truncated datagrams to both sides; the rig never moves on them and the
bridge publishes none of them, every one is counted, and a burst trips the watchdog.
"""

import socket
import threading
import time

import numpy as np
import pytest

from his.errors import ConfigError, ParameterError
from his.rig import protocol as proto
from his.rig.auth import LinkKey, write_key
from his.rig.bridge import RigBridge
from his.rig.drivers.udp import UdpDriver
from his.rig.fake_rig import FakeRig, UdpTransport, free_udp_ports, parse_fault
from his.rig.frames import MODE_ACTIVE, CommandFrame, SensorFrame
from his.rig.limits import RigLimits
from his.rig.watchdog import Watchdog


@pytest.fixture()
def link(request, tmp_path):
    faults = getattr(request, 'param', ())
    rig_port, local_port = free_udp_ports(2)
    key = write_key(tmp_path / 'rig.key')
    rig = FakeRig(UdpTransport(('127.0.0.1', rig_port), ('127.0.0.1', local_port), key),
                  rate_hz=200.0, faults=[parse_fault(f) for f in faults])
    stop = []
    th = threading.Thread(target=rig.run, kwargs={'stop': lambda: bool(stop)})
    drv = UdpDriver()
    drv.on_configure({'rig_port': rig_port, 'local_port': local_port,
                      'key_file': str(tmp_path / 'rig.key')})
    drv.rig_port = rig_port
    br = RigBridge(drv, RigLimits(), Watchdog(period_s=0.1), 0.005, 2000.0)
    br.activate(time.monotonic_ns())
    th.start()
    yield rig, drv, br, local_port
    stop.append(1)
    th.join(5)
    br.deactivate(time.monotonic_ns())
    rig.tr.close()


def _run(br, seconds):
    end = time.monotonic() + seconds
    n = 0
    while time.monotonic() < end:
        n += len(br.cycle(time.monotonic_ns()).frames)
        time.sleep(0.005)
    return n


def test_link_follows_commands_and_counts_malformed(link):
    rig, drv, br, local_port = link
    assert _run(br, 0.4) > 20 and br.state == 'active'
    cmd = CommandFrame(mode=MODE_ACTIVE)
    cmd.post_position = np.array([0.003, 0.0, 0.0, -0.003])
    br.set_command(cmd)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(b'not a rig datagram at all, but long enough', ('127.0.0.1', local_port))
    _run(br, 0.4)
    np.testing.assert_allclose(rig.pos[:4], cmd.post_position, atol=1e-12)
    np.testing.assert_allclose(br.last_frame.actuator_position[:4], cmd.post_position,
                               atol=1e-12)
    assert drv.drops['magic'] == 1 and drv.stats.malformed == 1
    assert br.state == 'active' and drv.stats.lost == 0
    assert rig.last_cmd_seq > 0 and br.last_frame.cmd_echo > 0


@pytest.mark.parametrize('link', [('delay@0.5:0.3',)], indirect=True)
def test_delay_detected(link):
    rig, drv, br, _ = link
    _run(br, 1.5)
    assert br.state == 'safe' and br.watchdog.tripped in ('stale', 'delayed')


@pytest.mark.parametrize('link', [('reorder@0.4',)], indirect=True)
def test_reorder_detected(link):
    rig, drv, br, _ = link
    _run(br, 1.0)
    assert br.watchdog.tripped == 'sequence_burst'
    assert drv.drops['sequence_old'] > 0


def test_bad_fault_spec():
    with pytest.raises(ParameterError, match='unknown'):
        parse_fault('flood@1')
    with pytest.raises(ParameterError, match='KIND@START'):
        parse_fault('loss@soon')
    f = parse_fault('delay@1.5+2:0.25')
    assert (f.kind, f.start, f.duration, f.param) == ('delay', 1.5, 2.0, 0.25)
    assert f.active(2.0) and not f.active(3.6) and not f.active(None)


def test_driver_refuses_to_start_without_a_usable_key(tmp_path):
    drv = UdpDriver()
    with pytest.raises(ParameterError, match='key_file is required'):
        drv.on_configure({})
    with pytest.raises(ConfigError, match='does not exist'):
        drv.on_configure({'key_file': str(tmp_path / 'missing.key')})
    write_key(tmp_path / 'k')
    (tmp_path / 'k').chmod(0o644)
    with pytest.raises(ConfigError, match='chmod 600'):
        drv.on_configure({'key_file': str(tmp_path / 'k')})


class Sniffer:
    """A third party that captured authenticated datagrams (from a port mirror)."""

    def __init__(self, rig_port, local_port):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.rig = ('127.0.0.1', rig_port)
        self.bridge = ('127.0.0.1', local_port)

    def send(self, data, to):
        self.sock.sendto(data, to)


def test_forged_replayed_stale_and_truncated_datagrams_never_move_the_rig(link):
    """Receiver checks 5, 7, 9-11: the rig (fake rig) holds its position and the bridge
    publishes nothing false, while a third party injects datagrams of every kind."""
    rig, drv, br, local_port = link
    assert _run(br, 0.4) > 20 and br.state == 'active'
    key = drv.key
    thief = LinkKey.from_bytes(bytes(32))               # a key the attacker guessed
    hold = rig.pos.copy()
    evil = CommandFrame(mode=MODE_ACTIVE)
    evil.post_position = np.array([0.05, 0.05, 0.05, 0.05])
    rig_epoch = drv.peer.epoch
    att = Sniffer(drv.rig_port, local_port)
    # a genuine command captured from this run, to be replayed later (seq 1: long gone)
    captured = proto.encode_command(evil, 1, 0, drv.epoch, key=key, peer_epoch=rig_epoch)
    # a genuine command of an earlier run of the rig (another rig epoch, same bridge)
    other_run = proto.encode_command(evil, drv.seq[proto.TYPE_COMMAND] + 50, 0, drv.epoch,
                                     key=key, peer_epoch=rig_epoch ^ 0x5A5A5A5A)
    good = proto.encode_command(evil, 10**6, 0, drv.epoch, key=key, peer_epoch=rig_epoch)
    forged = [
        proto.encode_command(evil, 10**6, 0, drv.epoch, key=thief, peer_epoch=rig_epoch),
        good[:-32],                                          # tag stripped (truncated)
        good[:-32] + bytes(32),                              # zero tag
        good[:-33] + bytes([good[-33] ^ 1]) + good[-32:],    # altered CRC byte
        good[:40] + bytes([good[40] ^ 4]) + good[41:-36]
        + proto.CRC.pack(proto.crc32(good[:40] + bytes([good[40] ^ 4]) + good[41:-36]))
        + good[-32:],                                        # payload altered, CRC fixed
    ]
    before = dict(rig.tr.errors)
    for _ in range(3):
        for d in forged + [captured, other_run]:
            att.send(d, att.rig)
    # and towards the bridge: a forged sensor frame claiming the rig sits at +50 mm
    fake = SensorFrame(seq=10**6, stamp_ns=time.monotonic_ns(), status=1,
                       actuator_position=np.full(6, 0.05))
    att.send(proto.encode_sensor(fake, rig_epoch, key=thief, peer_epoch=drv.epoch), att.bridge)
    frames = []
    end = time.monotonic() + 0.4
    while time.monotonic() < end:
        frames += br.cycle(time.monotonic_ns()).frames
        time.sleep(0.005)
    np.testing.assert_allclose(rig.pos, hold, atol=1e-12)     # the rig never moved
    assert all(np.abs(f.actuator_position).max() < 0.01 for f in frames)
    err = {k: rig.tr.errors[k] - before.get(k, 0) for k in rig.tr.errors}
    assert err['auth'] == 3 * 4 and err['crc'] == 3                 # forged, truncated
    assert err['sequence'] >= 3 and err['unbound'] >= 3              # replayed, other run
    assert drv.drops['key_id'] == 1 and drv.stats.auth_errors == 1
    assert 'key id' in drv.last_auth_error


def test_a_burst_of_bad_tags_trips_the_watchdog(link):
    """burst_count datagrams with a bad tag within burst_window_s -> auth_burst, safe."""
    rig, drv, br, local_port = link
    assert _run(br, 0.3) > 10 and br.state == 'active'
    att = Sniffer(drv.rig_port, local_port)
    thief = LinkKey.from_bytes(bytes(32))
    for k in range(br.watchdog.burst_count):
        att.send(proto.encode_heartbeat(proto.Heartbeat(0, 0), k, 0, drv.peer.epoch,
                                        key=thief, peer_epoch=drv.epoch), att.bridge)
    _run(br, 0.05)
    assert br.state == 'safe' and br.watchdog.tripped == 'auth_burst'
    assert drv.drops['key_id'] == br.watchdog.burst_count
