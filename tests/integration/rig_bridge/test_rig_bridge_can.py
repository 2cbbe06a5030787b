"""CAN driver across processes: the fake rig and the bridge core in separate processes.

python-can's ``virtual`` bus only reaches within one process (the in-process test is
tests/unit/rig/test_can_and_drivers.py). Across processes this test uses, inside a network
namespace it creates with ``unshare -rn`` (so no other test or machine sees the traffic),
either a vcan interface (SocketCAN, where the kernel has the vcan module) or python-can's
``udp_multicast`` interface (which needs the msgpack package). When neither is possible on
this machine the test is skipped and says why.

Run as a script (``--peer``) it is the bridge-side process inside the namespace.
"""

import importlib.util
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

HERE = Path(__file__).resolve()
NETNS_SETUP = 'ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo'


def _unshare_ok():
    if shutil.which('unshare') is None:
        return False, 'unshare not installed'
    r = subprocess.run(['unshare', '-rn', 'sh', '-c', 'ip link set lo up'], capture_output=True,
                       text=True, check=False)
    return r.returncode == 0, r.stderr.strip()


def _transport():
    """(interface, channel, setup shell) that works here, or (None, reason)."""
    ok, why = _unshare_ok()
    if not ok:
        return None, f'cannot create a network namespace (unshare -rn): {why}'
    r = subprocess.run(['unshare', '-rn', 'sh', '-c', 'ip link add dev vcan0 type vcan'],
                       capture_output=True, text=True, check=False)
    if r.returncode == 0:
        return ('socketcan', 'vcan0',
                'ip link set lo up && ip link add dev vcan0 type vcan && ip link set vcan0 up'), ''
    vcan_why = r.stderr.strip() or 'vcan unavailable'
    if importlib.util.find_spec('msgpack') is not None:
        return ('udp_multicast', '239.74.163.2', NETNS_SETUP), ''
    return None, (f'no cross-process CAN on this machine: vcan: {vcan_why!r} (kernel module '
                  f'missing); python-can udp_multicast: needs the msgpack package, which is not '
                  f'installed (add msgpack to requirements.txt to enable this test)')


def test_can_across_processes_in_a_network_namespace(tmp_path):
    transport, why = _transport()
    if transport is None:
        pytest.skip(why)
    interface, channel, setup = transport
    out = tmp_path / 'result.json'
    log = tmp_path / 'rig.jsonl'
    script = (f'{setup} && {sys.executable} {HERE} --peer {interface} {channel} {out} {log}')
    r = subprocess.run(['unshare', '-rn', 'sh', '-c', script], capture_output=True, text=True,
                       timeout=120, check=False)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    res = json.loads(out.read_text())
    assert res['frames'] > 50 and res['state_before_fault'] == 'active'
    assert res['followed'], res
    assert res['state_after_fault'] == 'safe' and res['reason'] in ('crc_burst', 'stale'), res


def _peer(interface, channel, out, log):
    import numpy as np

    from his.rig.bridge import RigBridge
    from his.rig.drivers.can import CanDriver
    from his.rig.frames import MODE_ACTIVE, CommandFrame
    from his.rig.limits import RigLimits
    from his.rig.watchdog import Watchdog
    rig = subprocess.Popen([sys.executable, '-m', 'his.rig.fake_rig', '--transport', 'can',
                            '--can-interface', interface, '--can-channel', channel,
                            '--rate-hz', '200', '--log', log, '--fault', 'crc@2.5',
                            '--duration', '5'])
    drv = CanDriver()
    drv.on_configure({'interface': interface, 'channel': channel})
    br = RigBridge(drv, RigLimits(), Watchdog(period_s=0.2), 0.005, 2000.0)
    br.activate(time.monotonic_ns())
    cmd = CommandFrame(mode=MODE_ACTIVE)
    cmd.post_position = np.array([0.003, 0.003, -0.002, 0.0])
    res = {'frames': 0}
    t0 = time.monotonic()
    while time.monotonic() - t0 < 4.5:
        r = br.cycle(time.monotonic_ns())
        res['frames'] += len(r.frames)
        if time.monotonic() - t0 > 0.5 and br.desired is None and br.state == 'active':
            br.set_command(cmd)
        if 'state_before_fault' not in res and time.monotonic() - t0 > 2.2:
            res['state_before_fault'] = br.state
            pos = br.last_frame.actuator_position if br.last_frame is not None else None
            res['followed'] = pos is not None and bool(
                np.allclose(pos[:4], cmd.post_position, atol=1e-4))
        time.sleep(0.005)
    res['state_after_fault'], res['reason'] = br.state, br.watchdog.tripped
    drv.on_deactivate(0)
    rig.wait(10)
    Path(out).write_text(json.dumps(res))


if __name__ == '__main__' and len(sys.argv) == 6 and sys.argv[1] == '--peer':
    _peer(*sys.argv[2:])
