"""Real-time options of the controller nodes, over DDS with a test publisher.

- valve_supervisor_node ``publish: on_change``: a CircuitConfig only when the valve command
  changes (config, target, phase, pressure_scale, switching, faults) and at least every
  ``keepalive_s`` of supervisor time; every transition still reaches the bag topic.
- ``publish: on_change`` with ``lockstep_ack`` is refused (exit 2, clear message).
- hinf_controller_node ``max_age_s``: a state older than that against the node clock gets
  no command and is counted as ``dropped_late`` on /diagnostics; fresh states get one.
"""

import contextlib
import subprocess
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from stackutil import STARTUP_S, random_gains, start_node, stop_node

from his.mem.modes import mode_index
from his_msgs.msg import (
    CircuitConfig,
    ModeEnergy,
    ServoCommand,
    SupervisorTransition,
    VehicleState,
)
from his_ros import qos
from his_ros.convert import ns_to_stamp, stamp_ns

KEEPALIVE_S = 0.05
PERIOD_S = 0.01


def _spin(node, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=max(0.0, end - time.monotonic()))


def _wait_matched(node, pub, n, timeout=STARTUP_S):
    end = time.monotonic() + timeout
    while pub.get_subscription_count() < n and time.monotonic() < end:
        _spin(node, 0.05)
    assert pub.get_subscription_count() >= n, 'node under test did not subscribe'


@contextlib.contextmanager
def _tester(proc, name):
    """A test node named ``name`` beside the node process ``proc``; on exit the process is
    stopped (SIGINT) and must have exited 0 without a traceback."""
    rclpy.init()
    node = rclpy.create_node(name)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        code, log = stop_node(proc, timeout=15)
    assert code == 0 and 'Traceback' not in log, log[-2000:]


def test_supervisor_publishes_on_change_and_keepalive(in_domain, tmp_path):
    sup = start_node(['valve_supervisor_node', '--ros-args', '-p', 'update_on:=mode_energy',
                      '-p', 'publish:=on_change', '-p', f'keepalive_s:={KEEPALIVE_S}',
                      '-p', 'dwell_time_s:=0.1', '-p', 'ramp_down_s:=0.02',
                      '-p', 'switch_time_s:=0.04', '-p', 'ramp_up_s:=0.05',
                      '-p', 'input_timeout_s:=5.0', '-p', 'watchdog_s:=0.0',
                      '-p', "required_heartbeats:=['']"], in_domain, tmp_path / 'sup.log')
    configs, events = [], []
    with _tester(sup, 'supervisor_on_change_tester') as node:
        pub = node.create_publisher(ModeEnergy, '/his/mode_energy', qos.LOCKSTEP)
        node.create_subscription(CircuitConfig, '/his/circuit_config', configs.append,
                                 qos.LOCKSTEP_READER)
        node.create_subscription(SupervisorTransition, '/his/supervisor_transition',
                                 events.append, qos.LOCKSTEP)
        _wait_matched(node, pub, 1)
        ratio = np.zeros(7)
        ratio[mode_index('body_roll')], ratio[mode_index('body_pitch')] = 0.8, 0.2
        n = 150
        t0 = node.get_clock().now().nanoseconds
        for k in range(n):                 # 1.5 s of supervisor time, constant roll input
            me = ModeEnergy()
            me.header.stamp = ns_to_stamp(t0 + round(k * PERIOD_S * 1e9))
            me.sample_index = k
            me.ratio = ratio.copy()
            me.energy = ratio * 200.0      # roll 160 J > alpha
            me.total_energy, me.alpha, me.beta = 200.0, 20.0, 1000.0
            pub.publish(me)
            _spin(node, 0.002)
        _spin(node, 2.0)
    assert configs and configs[-1].config == CircuitConfig.ROLL
    assert configs[-1].phase == CircuitConfig.PHASE_ACTIVE
    # far fewer messages than updates, but every change and at least one per keepalive
    assert len(configs) < n / 2, len(configs)
    t = np.array([stamp_ns(c.header.stamp) for c in configs]) * 1e-9
    assert np.diff(t).max() <= KEEPALIVE_S + PERIOD_S + 1e-5, np.diff(t).max()
    assert t[-1] - t0 * 1e-9 >= (n - 1) * PERIOD_S - KEEPALIVE_S - PERIOD_S - 1e-5
    phases = [c.phase for c in configs]
    for phase in (CircuitConfig.PHASE_SWITCHING, CircuitConfig.PHASE_RAMP_UP,
                  CircuitConfig.PHASE_ACTIVE):
        assert phase in phases, phases
    scales = [c.pressure_scale for c in configs if c.phase == CircuitConfig.PHASE_RAMP_UP]
    assert len(set(scales)) == len(scales) >= 2, scales       # the ramp is published each step
    for a, b in zip(configs, configs[1:], strict=False):      # unchanged only as keepalive
        same = (a.config, a.target, a.phase, a.pressure_scale, list(a.faults)) == \
               (b.config, b.target, b.phase, b.pressure_scale, list(b.faults))
        if same:
            gap = (stamp_ns(b.header.stamp) - stamp_ns(a.header.stamp)) * 1e-9
            assert gap >= KEEPALIVE_S - 1e-5, gap
    assert [(e.to_config, e.to_phase) for e in events].count(
        (CircuitConfig.ROLL, CircuitConfig.PHASE_SWITCHING)) == 1
    assert [c.sequence for c in configs] == list(range(len(configs)))


def test_supervisor_on_change_refused_in_lockstep(in_domain):
    proc = subprocess.run(['valve_supervisor_node', '--ros-args', '-p', 'publish:=on_change',
                           '-p', 'lockstep_ack:=true'], env=in_domain, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert 'on_change cannot serve lock-step' in proc.stderr
    assert 'Traceback' not in proc.stderr


def test_controller_drops_late_states(in_domain, tmp_path):
    _, gains_file = random_gains(tmp_path, 'active_his')
    ctrl = start_node(['hinf_controller_node', '--ros-args', '-p', f'gains_file:={gains_file}',
                       '-p', 'max_age_s:=0.2', '-p', 'config_timeout_s:=1.0'], in_domain,
                      tmp_path / 'ctrl.log')
    cmds, diag = {}, {}

    def on_diag(msg):
        for st in msg.status:
            for kv in st.values:
                if kv.key == 'dropped_late':
                    diag['dropped_late'] = int(kv.value)
    with _tester(ctrl, 'controller_max_age_tester') as node:
        pub = node.create_publisher(VehicleState, '/his/vehicle_state', qos.LOCKSTEP)
        node.create_subscription(ServoCommand, '/his/servo_command',
                                 lambda m: cmds.__setitem__(m.sample_index, m),
                                 qos.LOCKSTEP_READER)
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
        _wait_matched(node, pub, 1)
        rng = np.random.default_rng(2)
        for k in range(40):                # 0..19 one second old, 20..39 fresh
            st = VehicleState()
            age = 1.0 if k < 20 else 0.0
            st.header.stamp = ns_to_stamp(node.get_clock().now().nanoseconds
                                          - round(age * 1e9))
            st.sample_index = k
            st.q, st.q_dot = rng.normal(size=7) * 0.01, rng.normal(size=7) * 0.1
            pub.publish(st)
            _spin(node, PERIOD_S)
        end = time.monotonic() + 10.0
        # until a /diagnostics after the last state: one from within the burst (the node
        # publishes them on a timer) holds a partial count
        while time.monotonic() < end and not (len(cmds) >= 20 and
                                              diag.get('dropped_late', 0) >= 20):
            _spin(node, 0.1)
    assert not any(k < 20 for k in cmds), sorted(cmds)
    assert sorted(cmds) == list(range(20, 40))
    assert diag.get('dropped_late') == 20, diag
