"""rig_bridge_node with the ``sim`` driver: the simulated plant stands in for the rig.

plant_node (real time, sine road) publishes on /his/sim_rig/suspension_measurement; the
bridge reads it through the sim driver and republishes it as the rig's measurement on
/his/suspension_measurement, and writes its limited commands to /his/sim_rig/command.
"""

import time

import numpy as np
import pytest
import rclpy
from stackutil import start_node, stop_node

from his_msgs.msg import RigCommand, SuspensionMeasurement
from his_ros import qos

SIM_MEAS = '/his/sim_rig/suspension_measurement'


@pytest.fixture()
def sim_stack(in_domain, tmp_path):
    br = start_node(['rig_bridge_node', '--ros-args', '-r', '__node:=rig_sim', '-p', 'driver:=sim',
                     '-p', 'rate_hz:=200.0', '-p', 'watchdog.period_s:=0.3', '-p', 'qos:=sensor',
                     '-p', 'excitation.type:=sine', '-p', 'excitation.mode:=roll',
                     '-p', 'excitation.amplitude_m:=0.01', '-p', 'excitation.frequency_hz:=2.0',
                     '-p', 'excitation.cycles:=100.0'], in_domain, tmp_path / 'bridge.log')
    plant = start_node(['plant_node', '--ros-args', '-r', '__node:=sim_plant',
                        '-p', 'timing:=realtime', '-p', 'duration_s:=0.0',
                        '-p', f'measurement_topic:={SIM_MEAS}', '-p', 'road.type:=sine',
                        '-p', 'road.amplitude_m:=[0.01, 0.0, 0.0, 0.01]',
                        '-p', 'road.frequency_hz:=1.5'], in_domain, tmp_path / 'plant.log')
    yield tmp_path
    assert br.poll() is None, (tmp_path / 'bridge.log').read_text()[-3000:]
    assert stop_node(br)[0] == 0
    stop_node(plant)


def test_sim_driver_end_to_end(sim_stack):
    rclpy.init()
    node = rclpy.create_node('sim_probe')
    plant_meas, rig_meas, cmds = {}, {}, []
    node.create_subscription(SuspensionMeasurement, SIM_MEAS,
                             lambda m: plant_meas.__setitem__(m.sample_index, m), qos.SENSOR)
    node.create_subscription(SuspensionMeasurement, '/his/suspension_measurement',
                             lambda m: rig_meas.__setitem__(m.sample_index, m), qos.SENSOR)
    node.create_subscription(RigCommand, '/his/sim_rig/command', cmds.append, qos.SENSOR)
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and (len(set(plant_meas) & set(rig_meas)) < 200
                                          or len(cmds) < 200):
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_node()
        rclpy.shutdown()
    common = sorted(set(plant_meas) & set(rig_meas))
    assert len(common) >= 200, (sim_stack / 'bridge.log').read_text()[-3000:]
    for i in common[-50:]:
        a, b = plant_meas[i], rig_meas[i]
        np.testing.assert_array_equal(a.deflection, b.deflection)
        np.testing.assert_array_equal(a.hub_accel, b.hub_accel)
        assert a.accel_vertical == b.accel_vertical and a.roll_rate == b.roll_rate
        assert b.source_id == 'rig:six_channel'
    # the excitation (roll sine, 10 mm at 2 Hz) reaches the simulated rig, limited
    active = [c for c in cmds if c.mode == RigCommand.MODE_ACTIVE]
    assert active, 'no active command reached the sim rig'
    pos = np.array([c.post_position for c in active])
    assert np.abs(pos).max() <= 0.076
    assert np.abs(pos).max() > 1e-4
    # roll pattern: FL = -FR, RL = -RR, FL = RL (thesis roll mode, left side up +)
    np.testing.assert_allclose(pos[:, 0], -pos[:, 1], atol=1e-12)
    np.testing.assert_allclose(pos[:, 0], pos[:, 2], atol=1e-12)
