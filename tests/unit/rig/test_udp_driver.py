"""UDP driver against the fake rig's UDP transport, in one process (loopback sockets)."""

import socket
import threading
import time

import numpy as np
import pytest

from his.errors import ParameterError
from his.rig.bridge import RigBridge
from his.rig.drivers.udp import UdpDriver
from his.rig.fake_rig import FakeRig, UdpTransport, free_udp_ports, parse_fault
from his.rig.frames import MODE_ACTIVE, CommandFrame
from his.rig.limits import RigLimits
from his.rig.watchdog import Watchdog


@pytest.fixture()
def link(request):
    faults = getattr(request, 'param', ())
    rig_port, local_port = free_udp_ports(2)
    rig = FakeRig(UdpTransport(('127.0.0.1', rig_port), ('127.0.0.1', local_port)),
                  rate_hz=200.0, faults=[parse_fault(f) for f in faults])
    stop = []
    th = threading.Thread(target=rig.run, kwargs={'stop': lambda: bool(stop)})
    drv = UdpDriver()
    drv.on_configure({'rig_port': rig_port, 'local_port': local_port})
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
