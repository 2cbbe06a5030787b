"""CAN driver + DBC (python-can virtual bus, in one process), driver discovery, nidaqmx."""

import sys
import threading
import time

import numpy as np
import pytest

from his.errors import ParameterError
from his.rig.bridge import RigBridge
from his.rig.driver import BUILTIN, RigDriver, available, load_driver
from his.rig.drivers.can import (
    DBC_PATH,
    EPOCH_MOD,
    CanCodec,
    CanDriver,
    CanRigTransport,
    EpochTracker,
    new_epoch,
)
from his.rig.fake_rig import FakeRig, parse_fault
from his.rig.frames import MODE_ACTIVE, N_SENSOR, STATUS_FAULT, CommandFrame, SensorFrame
from his.rig.limits import RigLimits
from his.rig.watchdog import Watchdog


def test_dbc_shipped_and_scaled():
    codec = CanCodec()
    assert DBC_PATH.is_file()
    sig = {s.name: s for s in codec.msg['CMD_POSTS'].signals}
    assert sig['PostSetFL'].scale == 1e-5 and sig['PostSetFL'].is_signed
    # the +/-76 mm stroke (Table 6.2) fits the 16-bit signal with room to spare
    assert sig['PostSetFL'].maximum > 0.076
    assert codec.msg['ESTOP'].frame_id < min(m.frame_id for m in codec.db.messages
                                             if m.name != 'ESTOP')     # highest priority


def test_codec_sensor_and_command_roundtrip():
    codec = CanCodec()
    rng = np.random.default_rng(0)
    values = rng.normal(size=N_SENSOR) * 0.01
    values[11:13] = [2.0e6, 1.5e6]
    fr = SensorFrame(values=values, valid=np.ones(N_SENSOR, bool), status=1,
                     actuator_position=np.array([0.01, -0.02, 0.03, 0, 0.005, -0.005]))
    decoded = {codec.decode(m)[0]: codec.decode(m)[1] for m in codec.encode_sensor(fr, 7, 4321)}
    assert decoded['SENSOR_DEFLECTION']['DeflFL'] == pytest.approx(values[0], abs=0.5e-5)
    assert decoded['SENSOR_PRESSURE']['CircuitPressure1'] == pytest.approx(2.0e6, abs=250)
    assert decoded['SENSOR_STATUS']['SensorCounter'] == 7
    assert decoded['SENSOR_STATUS']['ValidMask'] == (1 << N_SENSOR) - 1
    assert decoded['SENSOR_PRESSURE']['Epoch'] == 4321
    cmd = CommandFrame(mode=MODE_ACTIVE, valves=np.array([1, 2, 3, 0], dtype=np.uint8),
                       servo_pressure=np.array([1e6, 2e6]),
                       post_position=np.array([0.076, -0.076, 0.001, 0]),
                       lateral_position=np.array([0.002, -0.003]))
    d = {codec.decode(m)[0]: codec.decode(m)[1] for m in codec.encode_command(cmd, 300, 65535)}
    assert d['CMD_POSTS']['PostSetFR'] == pytest.approx(-0.076, abs=1e-9)
    assert [d['CMD_LATERAL_VALVES'][f'Valve{i}'] for i in range(4)] == [1, 2, 3, 0]
    assert d['CMD_SERVO']['CmdCounter'] == 300 % 256
    assert d['CMD_SERVO']['Epoch'] == 65535
    # out-of-range values are clipped and counted, not silently wrapped
    cmd.post_position[0] = 1.0
    codec.encode_command(cmd, 0, 1)
    assert codec.clipped == 1


class _Loop:
    """Fake rig (CAN transport) in a thread; the driver on another bus of the same channel."""

    def __init__(self, channel, faults=()):
        self.rig = FakeRig(CanRigTransport('virtual', channel), rate_hz=200.0,
                           faults=[parse_fault(f) for f in faults])
        self.stop = False
        self.th = threading.Thread(target=self.rig.run, kwargs={'stop': lambda: self.stop})
        self.th.start()

    def close(self):
        self.stop = True
        self.th.join(5)
        self.rig.tr.close()


def _bridge(channel):
    drv = CanDriver()
    drv.on_configure({'interface': 'virtual', 'channel': channel})
    br = RigBridge(drv, RigLimits(), Watchdog(period_s=0.2, burst_count=5), 0.005, 2000.0)
    br.activate(time.monotonic_ns())
    return drv, br


def _run(br, seconds, dt=0.005):
    frames = 0
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        frames += len(br.cycle(time.monotonic_ns()).frames)
        time.sleep(dt)
    return frames


def test_can_driver_against_fake_rig_on_virtual_bus():
    loop = _Loop('his_rig_t1')
    drv, br = _bridge('his_rig_t1')
    try:
        assert _run(br, 0.5) > 20
        assert br.state == 'active', br.watchdog.message
        cmd = CommandFrame(mode=MODE_ACTIVE)
        cmd.post_position = np.array([0.004, -0.004, 0.002, 0.0])
        cmd.lateral_position = np.array([0.001, 0.0])
        br.set_command(cmd)
        _run(br, 0.6)
        # the rig followed the limited set-points (0.01 mm resolution on CAN)
        np.testing.assert_allclose(loop.rig.pos, [0.004, -0.004, 0.002, 0, 0.001, 0],
                                   atol=2e-5)
        np.testing.assert_allclose(br.last_frame.actuator_position, loop.rig.pos, atol=2e-3)
        assert drv.stats.crc_errors == 0 and br.state == 'active'
    finally:
        drv.on_deactivate(0)
        loop.close()


def test_can_error_frames_trip_crc_burst():
    loop = _Loop('his_rig_t2', faults=['crc@0.5'])
    drv, br = _bridge('his_rig_t2')
    try:
        _run(br, 1.2)
        assert br.state == 'safe' and br.watchdog.tripped in ('crc_burst', 'stale')
        assert drv.stats.crc_errors >= 5
        assert drv.drops['error_frame'] >= 5
    finally:
        drv.on_deactivate(0)
        loop.close()


def test_driver_discovery_and_clear_error():
    names = set(available())
    assert {'sim', 'udp', 'can', 'nidaqmx'} <= names
    assert set(BUILTIN) <= names
    assert issubclass(load_driver('udp'), RigDriver)
    with pytest.raises(ParameterError, match='available drivers: can, nidaqmx, sim, udp'):
        load_driver('profibus')


def test_driver_parameters_checked():
    drv = load_driver('udp')()
    with pytest.raises(ParameterError, match='unknown parameters'):
        drv.on_configure({'rig_prot': 1})
    with pytest.raises(ParameterError, match='port'):
        drv.on_configure({'rig_port': 70000})


def test_nidaqmx_is_isolated_and_labelled_untested():
    cls = load_driver('nidaqmx')
    assert cls.tested is False and 'UNTESTED' in cls.__doc__
    assert 'UNTESTED' in sys.modules[cls.__module__].__doc__
    drv = cls()
    drv.on_configure({})
    try:
        import nidaqmx  # noqa: F401
    except ImportError:
        with pytest.raises(ParameterError, match='UNTESTED'):
            drv.on_activate(0)


def test_builtin_registry_when_entry_points_are_missing(monkeypatch):
    import his.rig.driver as d

    def broken(**kw):
        raise RuntimeError('no metadata')
    monkeypatch.setattr(d, 'entry_points', broken)
    found = d.available()
    assert {n: src for n, (_, src) in found.items()} == {n: 'built-in' for n in d.BUILTIN}
    assert d.load_driver('can') is CanDriver


# -- the CAN link epoch (DBC 2.0): a restarted bridge or rig is recognised ------------------

def test_epoch_tracker_first_restart_stale_invalid():
    tr = EpochTracker()
    assert tr.accept(7) == 'first' and tr.accept(7) == 'ok'
    assert tr.accept(9) == 'restart' and tr.restarts == 1
    assert tr.accept(7) == 'stale' and tr.epoch == 9          # a late frame of the old run
    assert tr.accept(0) == 'invalid' and tr.accept(EPOCH_MOD) == 'invalid'
    assert all(1 <= new_epoch() < EPOCH_MOD for _ in range(1000))


def _cmd(x):
    cmd = CommandFrame(mode=MODE_ACTIVE)
    cmd.post_position = np.full(4, x)
    return cmd


def _driver(channel):
    drv = CanDriver()
    drv.on_configure({'interface': 'virtual', 'channel': channel})
    drv.on_activate(0)
    return drv


def _drain(rig):
    time.sleep(0.05)                     # the virtual bus delivers from a queue
    return list(rig.receive())


def test_restarted_bridge_is_a_new_link_for_the_rig():
    """Issue 13, 5: a bridge numbers its frames from 0 at every start. Without the epoch a
    rig whose last counter was 1..128 drops the new bridge's commands as old (8-bit:
    (0 - 49) mod 256 = 207 >= 128); with it the rig resets its counter history, forgets
    the old command (a 'restart' item) and drops the old run's late frames."""
    rig = CanRigTransport('virtual', 'his_rig_e1')
    old = _driver('his_rig_e1')
    try:
        for _ in range(50):
            old.write(_cmd(0.004), 0)
        items = _drain(rig)
        assert [k for k, _, _ in items] == ['command'] * 50
        old_frames = old.codec.encode_command(_cmd(0.004), old.cmd_counter, old.epoch)
        old.on_deactivate(0)
        new = _driver('his_rig_e1')
        new.epoch = old.epoch % (EPOCH_MOD - 1) + 1          # surely another epoch
        for _ in range(3):
            new.write(_cmd(0.001), 0)
        items = _drain(rig)
        assert [k for k, _, _ in items] == ['restart', 'command', 'command', 'command']
        assert items[0][1] == new.epoch and rig.bridge.restarts == 1
        assert rig.errors['sequence'] == 0, rig.errors          # none dropped as old
        np.testing.assert_allclose(items[-1][2].post_position, 0.001, atol=1e-5)
        new.bus.send(old_frames[0])                          # a late frame of the old run
        new.bus.send(old_frames[1])
        new.bus.send(old_frames[2])
        assert _drain(rig) == [] and rig.errors['stale_epoch'] == 1
        new.on_deactivate(0)
    finally:
        rig.close()


def _sensor_frame():
    return SensorFrame(values=np.zeros(N_SENSOR), valid=np.ones(N_SENSOR, bool), status=1,
                       actuator_position=np.zeros(6))


def test_restarted_rig_trips_peer_restart_and_its_frames_are_accepted():
    """The bridge side: a new rig epoch is counted as a peer restart (watchdog trip
    ``peer_restart``, as on UDP), the new rig's counters from 0 are accepted, and a late
    sample of the old rig is dropped as ``stale_epoch``."""
    drv = _driver('his_rig_e2')
    wd = Watchdog(period_s=10.0)
    old = CanRigTransport('virtual', 'his_rig_e2')
    new = None
    try:
        for _ in range(60):
            old.send(old.encode_sensor(_sensor_frame()))
        time.sleep(0.05)
        assert len(drv.read(0)) == 60
        wd.update(drv.stats, 0)
        late = old.encode_sensor(_sensor_frame())
        old.close()
        new = CanRigTransport('virtual', 'his_rig_e2')
        new.epoch = old.epoch % (EPOCH_MOD - 1) + 1
        for _ in range(3):
            new.send(new.encode_sensor(_sensor_frame()))
        new.send(late)
        time.sleep(0.05)
        frames = drv.read(0)
        assert len(frames) == 3                                 # the late one dropped
        assert drv.stats.peer_restarts == 1 and drv.stats.sequence_errors == 0
        assert drv.drops['stale_epoch'] == 1
        assert wd.update(drv.stats, 1) == (True, 'peer_restart')
    finally:
        drv.on_deactivate(0)
        if new is not None:
            new.close()


def test_can_rig_fault_and_interlock_bits_trip():
    """Status bits 3/4 of SENSOR_STATUS reach the watchdog on CAN too (rig_fault)."""
    drv = _driver('his_rig_e3')
    rig = CanRigTransport('virtual', 'his_rig_e3')
    try:
        fr = _sensor_frame()
        fr.status = 1 | STATUS_FAULT
        rig.send(rig.encode_sensor(fr))
        time.sleep(0.05)
        assert len(drv.read(0)) == 1 and drv.stats.rig_status & STATUS_FAULT
        assert Watchdog(period_s=10.0).update(drv.stats, 0) == (True, 'rig_fault')
    finally:
        drv.on_deactivate(0)
        rig.close()


def test_bridge_restart_mid_run_on_can_does_not_move_the_rig():
    """Bridge + fake rig (CAN, virtual bus): restart the bridge while the rig holds a set
    point; the rig logs the new link, holds, and the new bridge starts from where the rig
    is (no jump back to 0 or elsewhere)."""
    loop = _Loop('his_rig_e4')
    drv, br = _bridge('his_rig_e4')
    try:
        _run(br, 0.4)
        br.set_command(_cmd(0.004))
        _run(br, 0.5)
        np.testing.assert_allclose(loop.rig.pos[:4], 0.004, atol=2e-5)
        br.deactivate(time.monotonic_ns())
        drv2, br2 = _bridge('his_rig_e4')
        drv2.epoch = drv.epoch % (EPOCH_MOD - 1) + 1
        track = []
        end = time.monotonic() + 0.6
        while time.monotonic() < end:
            br2.cycle(time.monotonic_ns())
            track.append(loop.rig.pos[:4].copy())
            time.sleep(0.005)
        assert br2.state == 'active', br2.watchdog.message
        assert loop.rig.tr.bridge.restarts == 1
        assert loop.rig.tr.errors['sequence'] == 0, loop.rig.tr.errors
        np.testing.assert_allclose(np.array(track), 0.004, atol=2e-5)   # never moved
        drv2.on_deactivate(0)
    finally:
        loop.close()
