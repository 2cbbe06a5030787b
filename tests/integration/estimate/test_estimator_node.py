"""state_estimator_node as a process over DDS: all channels invalid for longer than
max_invalid_s stops the output with an ERROR on /diagnostics saying why; valid samples
bring it back; a stale stamp is dropped and counted. Clean exit 0 on SIGINT."""

import math
import signal
import subprocess

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from stackutil import spin_until

from his_msgs.msg import SuspensionMeasurement, VehicleState
from his_ros import qos
from his_ros.convert import ns_to_stamp


@pytest.fixture()
def estimator(in_domain):
    proc = subprocess.Popen(
        ['state_estimator_node', '--ros-args', '-r', '__node:=est_test', '-p', 'qos:=lockstep',
         '-p', 'max_invalid_s:=0.02', '-p', 'diagnostics_period_s:=0.2'], env=in_domain,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    yield proc
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


def _meas(k, valid=True):
    m = SuspensionMeasurement()
    m.header.stamp = ns_to_stamp(1_000_000_000 + k * 1_000_000)
    m.sample_index = k
    v = 0.0 if valid else math.nan
    m.deflection = [v] * 4
    m.deflection_valid = [valid] * 4
    m.hub_accel = [v] * 4
    m.hub_accel_valid = [valid] * 4
    m.accel_vertical = m.roll_rate = m.pitch_rate = v
    m.accel_vertical_valid = m.roll_rate_valid = m.pitch_rate_valid = valid
    m.accel_lateral = m.accel_longitudinal = math.nan
    m.circuit_pressure = [math.nan, math.nan]
    return m


def test_all_invalid_stops_output_and_says_why(estimator):
    rclpy.init()
    node = rclpy.create_node('est_tester')
    try:
        pub = node.create_publisher(SuspensionMeasurement, '/his/suspension_measurement',
                                    qos.LOCKSTEP)
        got, diag = {}, {'errors': []}
        node.create_subscription(VehicleState, '/his/vehicle_state',
                                 lambda m: got.__setitem__(m.sample_index, m), qos.LOCKSTEP_READER)

        def on_diag(arr):
            for st in arr.status:
                if st.name == '/est_test':
                    diag.update({kv.key: kv.value for kv in st.values})
                    if st.level in (2, b'\x02'):          # ERROR (a byte field)
                        diag['errors'].append(st.message)
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
        assert spin_until(node, lambda: pub.get_subscription_count() > 0, 90)
        assert spin_until(node, lambda: False, 1.0) is False      # let the reader match
        for k in range(200):
            pub.publish(_meas(k, k < 100))
            rclpy.spin_once(node, timeout_sec=0.002)
        # while the channels stay invalid the node reports ERROR, saying why
        assert spin_until(node, lambda: diag['errors'], 20)
        for k in range(200, 300):
            pub.publish(_meas(k))
            rclpy.spin_once(node, timeout_sec=0.002)
        pub.publish(_meas(50))                                     # stale stamp
        assert spin_until(node, lambda: 299 in got, 90)
        assert spin_until(node, lambda: 'dropped_stale_stamp' in diag, 10)
        # samples 100..120 are inside max_invalid_s (20 ms): published (prediction only);
        # after it, none until the channels come back
        invalid_published = sorted(k for k in got if 100 <= k < 200)
        assert invalid_published and max(invalid_published) <= 121
        assert all(k in got for k in range(200, 300))
        assert all(np.all(np.isfinite(got[k].q)) for k in got)
        assert {m.model_id for m in got.values()} == {'estimate'}
        assert any('every channel invalid' in e and 'not publishing' in e
                   for e in diag['errors'])
        assert int(diag['suppressed']) >= 70
        assert 'every channel invalid' in diag['suppressed_reason']
        assert int(diag['dropped_deflection_1']) == 100
        assert int(diag['dropped_stale_stamp']) == 1
    finally:
        node.destroy_node()
        rclpy.shutdown()
    estimator.send_signal(signal.SIGINT)
    assert estimator.wait(timeout=20) == 0
