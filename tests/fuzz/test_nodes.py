"""Fuzz: random and malformed messages into the nodes (issue 13, deliverable 6).

mem_node, nn_node, hinf_controller_node and valve_supervisor_node run as real processes;
a tester publishes, on every input topic, seeded random messages (random field values
including NaN, Inf, 1e300, -0, huge and tiny numbers, random stamps and indices) and random
or cut CDR payloads. Checks: no node dies or prints a traceback, each stops cleanly on
SIGINT (exit 0), and no field of any output is non-finite. Bounded: a few seconds of input.
"""

import random
import time

import pytest
from stackutil import nonfinite_fields, start_node, stop_node  # on sys.path by conftest.py

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from fuzzgen import payload  # noqa: E402

from his_msgs.msg import (  # noqa: E402
    CircuitConfig,
    ControllerStatus,
    ModeEnergy,
    ModeRatioEstimate,
    ServoCommand,
    SuspensionMeasurement,
    VehicleState,
)
from his_ros import qos  # noqa: E402

SEED = 4242
MESSAGES = 400
NODES = {
    'mem_node': ['-p', 'max_age_s:=0.0'],
    'nn_node': ['-p', 'full_car:=true'],
    'hinf_controller_node': ['-p', 'gains_file:=shipped'],
    'valve_supervisor_node': ['-p', 'update_on:=mode_energy'],
}
INPUTS = {'/his/vehicle_state': VehicleState, '/his/suspension_measurement':
          SuspensionMeasurement, '/his/mode_energy': ModeEnergy,
          '/his/controller_status': ControllerStatus}
OUTPUTS = {'/his/mode_ratio_nn': ModeRatioEstimate, '/his/servo_command': ServoCommand,
           '/his/circuit_config': CircuitConfig}
def test_random_and_malformed_messages_into_every_node(in_domain, tmp_path):
    procs = {exe: start_node([exe, '--ros-args', '-r', f'__node:=fuzz_{exe}', *args],
                             in_domain, tmp_path / f'{exe}.log')
             for exe, args in NODES.items()}
    rclpy.init()
    node = rclpy.create_node('fuzz_tester')
    got = {t: [] for t in OUTPUTS}
    diag = {}
    try:
        for topic, cls in OUTPUTS.items():
            node.create_subscription(cls, topic, got[topic].append, qos.LOCKSTEP_READER)

        def on_diag(arr):
            for st in arr.status:
                diag[st.name] = {kv.key: kv.value for kv in st.values}
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 50)
        pubs = {t: node.create_publisher(cls, t, qos.LOCKSTEP) for t, cls in INPUTS.items()}
        end = time.monotonic() + 150         # node start-up on a loaded machine
        while time.monotonic() < end and not all(p.get_subscription_count() for p in
                                                 pubs.values()):
            rclpy.spin_once(node, timeout_sec=0.1)
        assert all(p.get_subscription_count() for p in pubs.values()), \
            {t: p.get_subscription_count() for t, p in pubs.items()}
        rng = random.Random(SEED)
        for k in range(MESSAGES):
            topic = rng.choice(list(INPUTS))
            pubs[topic].publish(payload(INPUTS[topic], rng, k))
            rclpy.spin_once(node, timeout_sec=0.002)
        end = time.monotonic() + 3
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        for exe, proc in procs.items():
            assert proc.poll() is None, f'{exe} died: {proc.log.read_text()[-3000:]}'
        for topic, msgs in got.items():
            bad = [(m.sample_index, nonfinite_fields(m)) for m in msgs if nonfinite_fields(m)]
            assert not bad, (topic, bad[:5])
        assert got['/his/servo_command'], 'the controller answered nothing'
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        results = {exe: stop_node(proc) for exe, proc in procs.items()}
    for exe, (code, log) in results.items():
        assert code == 0, (exe, log[-3000:])
        assert 'Traceback' not in log, (exe, log[-3000:])
