"""hinf_controller_node + valve_supervisor_node over DDS, fed by a test publisher.

A test node plays the plant and the MEM: it publishes VehicleState and ModeEnergy at
100 Hz (wall-clock stamps, real-time QoS profile 'lockstep' = reliable). Checked:

- the supervisor reaches ROLL for a roll-dominant input above alpha, and the active_his
  command equals -K_roll x of the gains file (independent numpy product);
- the full_active controller's forces equal -(sum_i eta_i K_i) x with eta from the
  ModeEnergy ratios renormalised over the four control modes (eq 5.1);
- stale mode input, a NaN ModeEnergy, a NaN VehicleState (controller fault) and a killed
  controller (lost node) each send the supervisor fail-safe, with the fault in the
  transition reason, and the commands drop to zero;
- every node exits 0 on SIGINT.
"""

import math
import subprocess
import time

import numpy as np
import pytest
import rclpy
from stackutil import REPO, random_gains, read_bag, run_his, start_node, stop_node

from his.control.gains import (
    CONTROL_MODES,
)
from his.mem.modes import mode_index
from his_msgs.msg import (
    CircuitConfig,
    ControllerStatus,
    ModeEnergy,
    ServoCommand,
    SupervisorTransition,
    VehicleState,
)
from his_ros import qos
from his_ros.convert import ns_to_stamp

ALPHA = 20.0
# Timeouts are generous: the machine running the tests may be heavily loaded, and a node
# that lags behind its input queue sees wall-clock-stamped inputs as old.
SUP_ARGS = ['-p', 'update_on:=timer', '-p', 'rate_hz:=100.0', '-p', 'dwell_time_s:=0.1',
            '-p', 'recovery_time_s:=0.3', '-p', 'input_timeout_s:=0.5',
            '-p', 'heartbeat_timeout_s:=1.0', '-p', 'watchdog_s:=0.0',
            '-p', 'failsafe_config:=passive']
CTRL_ARGS = ['-p', 'config_timeout_s:=1.0', '-p', 'eta_timeout_s:=1.0']
PERIOD_S = 0.01  # feeder: 100 Hz


@pytest.fixture()
def nodes(in_domain, tmp_path):
    g_his, f_his = random_gains(tmp_path, 'active_his')
    g_full, f_full = random_gains(tmp_path, 'full_active')
    procs = {
        'supervisor': start_node(['valve_supervisor_node', '--ros-args', *SUP_ARGS], in_domain,
                                 tmp_path / 'supervisor.log'),
        'controller': start_node(['hinf_controller_node', '--ros-args', '-p',
                                  f'gains_file:={f_his}', *CTRL_ARGS], in_domain,
                                 tmp_path / 'controller.log'),
        'full': start_node(['hinf_controller_node', '--ros-args', '-r', '__node:=full_ctrl',
                            '-p', f'gains_file:={f_full}', '-p', 'architecture:=full_active',
                            '-p', 'command_topic:=/test/servo_full', '-p',
                            'status_topic:=/test/status_full', *CTRL_ARGS], in_domain,
                           tmp_path / 'full.log'),
    }
    yield {'active_his': g_his, 'full_active': g_full}, procs
    for proc in procs.values():
        stop_node(proc, timeout=15)


class Feeder:
    """The test's plant + MEM stand-in and the listeners."""

    def __init__(self):
        self.node = rclpy.create_node('controller_nodes_tester')
        n = self.node
        self.state_pub = n.create_publisher(VehicleState, '/his/vehicle_state', qos.LOCKSTEP)
        self.mode_pub = n.create_publisher(ModeEnergy, '/his/mode_energy', qos.LOCKSTEP)
        self.cmds, self.full, self.configs, self.events, self.status = {}, {}, [], [], []
        n.create_subscription(ServoCommand, '/his/servo_command',
                              lambda m: self.cmds.__setitem__(m.sample_index, m),
                              qos.LOCKSTEP_READER)
        n.create_subscription(ServoCommand, '/test/servo_full',
                              lambda m: self.full.__setitem__(m.sample_index, m),
                              qos.LOCKSTEP_READER)
        n.create_subscription(CircuitConfig, '/his/circuit_config', self.configs.append,
                              qos.LOCKSTEP_READER)
        n.create_subscription(SupervisorTransition, '/his/supervisor_transition',
                              self.events.append, qos.LOCKSTEP)  # transient local: all
        n.create_subscription(ControllerStatus, '/his/controller_status', self.status.append,
                              qos.ACK)
        self.index = 0
        self.ratio = np.zeros(7)
        self.ratio[mode_index('body_roll')], self.ratio[mode_index('body_pitch')] = 0.7, 0.2
        self.ratio[mode_index('wheel_bounce')] = 0.1
        self.rng = np.random.default_rng(5)
        self.q = self.rng.normal(size=7) * 0.01
        self.qd = self.rng.normal(size=7) * 0.1
        self.feed_mode = True
        self.nan_state = self.nan_mode = False

    def step(self):
        now = self.node.get_clock().now().nanoseconds
        st = VehicleState()
        st.header.stamp = ns_to_stamp(now)
        st.sample_index = self.index
        st.q, st.q_dot = self.q.copy(), self.qd.copy()
        if self.nan_state:
            st.q[2] = math.nan
            self.nan_state = False
        if self.feed_mode:
            me = ModeEnergy()
            me.header.stamp = st.header.stamp
            me.sample_index = self.index
            me.ratio = self.ratio.copy()
            me.energy = self.ratio * 200.0          # roll 140 J > alpha
            if self.nan_mode:
                me.energy[0] = math.nan
                self.nan_mode = False
            me.total_energy, me.alpha, me.beta = 200.0, ALPHA, 1000.0
            self.mode_pub.publish(me)
        self.state_pub.publish(st)
        self.index += 1
        end = time.monotonic() + PERIOD_S
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=max(0.0, end - time.monotonic()))

    def run_until(self, cond, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.step()
            if cond():
                return True
        return False

    def config(self):
        return self.configs[-1] if self.configs else None

    def failsafe_events(self, since, fault):
        return [e for e in self.events[since:] if e.to_config == CircuitConfig.PASSIVE
                and fault in e.reason]

    def failsafe_with(self, since, fault):
        """A CircuitConfig after index ``since`` holds fail-safe PASSIVE with ``fault``.

        (The transition's reason names the first fault; on a loaded machine a lag-induced
        stale_input can come first, so the active fault list is checked.)
        """
        return any(c.failsafe and c.config == CircuitConfig.PASSIVE
                   and any(fault in x for x in c.faults) for c in self.configs[since:])


def test_commands_transitions_and_failsafe(nodes):
    gains, procs = nodes
    rclpy.init()
    f = Feeder()
    try:
        def in_roll():
            c = f.config()
            return c is not None and c.config == CircuitConfig.ROLL and \
                c.phase == CircuitConfig.PHASE_ACTIVE
        assert f.run_until(in_roll, 60), (f.configs[-1].faults if f.configs else 'no config',
                                          len(f.status), len(f.cmds),
                                          procs['supervisor'].log.read_text()[-2000:])
        # the switch into ROLL was published as a transition (transient local: all events);
        # it travels on its own topic, so on a loaded machine it may arrive after the config
        def switched_to_roll():
            return (CircuitConfig.ROLL, CircuitConfig.PHASE_SWITCHING) in [
                (e.to_config, e.to_phase) for e in f.events]
        assert f.run_until(switched_to_roll, 10), [(e.to_config, e.to_phase) for e in f.events]
        assert all(e.reason for e in f.events)
        c = f.config()
        assert list(c.sign_pattern) == [1, -1, 1, -1] and list(c.directional_valve) == [1, 0, 1]

        # commands: -K x, independent product (ServoCommand pressure is the load pressure)
        x = np.concatenate([f.q, f.qd])
        k0 = f.index

        ref_his = -(gains['active_his'].K['roll'] @ x)[0]
        eta = np.array([0.0, 0.2, 0.7, 0.0]) / 0.9        # bounce, pitch, roll, articulation
        ref_full = -sum(w * gains['full_active'].K[m]
                        for w, m in zip(eta, CONTROL_MODES, strict=True)) @ x

        def have_cmds():
            return (any(i >= k0 and m.enabled and np.allclose(m.pressure, ref_his, rtol=1e-9)
                        for i, m in f.cmds.items())
                    and any(i >= k0 and m.enabled and np.allclose(m.force, ref_full, rtol=1e-9)
                            for i, m in f.full.items()))
        assert f.run_until(have_cmds, 20), (
            k0, f.index, ref_his, ref_full, [(i, m.pressure) for i, m in f.cmds.items()][-2:],
            [(i, m.enabled, list(m.force)) for i, m in f.full.items()][-2:])
        # every enabled command is the eq 5.1 product times the supervisor's scale in [0, 1]
        roll = [m for i, m in f.cmds.items() if i >= k0 and m.enabled
                and m.config == CircuitConfig.ROLL]
        assert roll and all(m.architecture == ServoCommand.ACTIVE_HIS for m in roll)
        scales = np.array([m.pressure / ref_his for m in roll])
        assert np.all((scales > -1e-12) & (scales < 1 + 1e-9)), scales
        for m in (m for i, m in f.full.items() if i >= k0 and m.enabled):
            scale = m.force[0] / ref_full[0]
            assert -1e-12 < scale < 1 + 1e-9
            np.testing.assert_allclose(m.force, scale * ref_full, rtol=1e-9, atol=1e-9)
        assert f.run_until(lambda: any(s.active_controller == 'roll'
                                       and s.config == CircuitConfig.ROLL for s in f.status), 5)

        # fault 1: stale mode input
        n0, c0 = len(f.events), len(f.configs)
        f.feed_mode = False
        assert f.run_until(lambda: f.failsafe_events(n0, 'stale_input'), 20), \
            [e.reason for e in f.events[n0:]]
        k1 = f.index + 5
        assert f.run_until(lambda: any(i >= k1 for i in f.cmds), 10)
        assert all(not m.enabled and m.pressure == 0.0 for i, m in f.cmds.items() if i >= k1)
        f.feed_mode = True
        assert f.run_until(in_roll, 30)

        # fault 2: NaN in the mode input
        n0, c0 = len(f.events), len(f.configs)
        f.nan_mode = True
        assert f.run_until(lambda: f.failsafe_with(c0, 'nan_input'), 20)
        assert f.run_until(in_roll, 30)

        # fault 3: NaN state -> controller fault -> supervisor fail-safe
        n0, c0 = len(f.events), len(f.configs)
        f.nan_state = True
        assert f.run_until(lambda: f.failsafe_with(c0, 'controller_fault'), 20), \
            [e.reason for e in f.events[n0:]]
        # the supervisor's fail-safe event and the controller's status travel separately:
        # the status that caused it may reach this test after the event
        assert f.run_until(lambda: any('non-finite state' in s.fault for s in f.status), 10), \
            sorted({s.fault for s in f.status})
        assert f.run_until(in_roll, 30)

        # fault 4: the controller process dies -> lost node
        n0, c0 = len(f.events), len(f.configs)
        code, log = stop_node(procs['controller'], timeout=15)
        assert code == 0, log[-2000:]
        assert f.run_until(lambda: f.failsafe_with(c0, 'lost_node'), 20), \
            [e.reason for e in f.events[n0:]]
        for name in ('supervisor', 'full'):
            assert procs[name].poll() is None, f'{name} died'
    finally:
        f.node.destroy_node()
        rclpy.try_shutdown()
    for name in ('supervisor', 'full'):
        code, log = stop_node(procs[name], timeout=15)
        assert code == 0, log[-2000:]
        assert 'Traceback' not in log


def test_bad_gains_file_is_a_clear_error(in_domain, tmp_path):
    bad = tmp_path / 'bad.npz'
    bad.write_bytes(b'PK\x03\x04 truncated')
    proc = subprocess.run(['hinf_controller_node', '--ros-args', '-p', f'gains_file:={bad}'],
                          env=in_domain, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert 'not a readable gains file' in proc.stderr and 'Traceback' not in proc.stderr


def test_closed_loop_stack_lockstep_matches_offline(ros_env, tmp_path):
    """stacks/closed_loop.yaml in lock-step: the recorded supervisor and controller outputs
    equal an offline replay of the core (ValveSupervisor on the recorded ModeEnergy; eq 5.1
    on the recorded states with the sample k-1 configuration), sample by sample."""
    import yaml

    from his.control.gains import load_gains, shipped_gains_path, state_feedback
    from his.control.supervisor import CONFIGS, PHASES, SupervisorParams, ValveSupervisor

    bag = tmp_path / 'closed_loop'
    proc = run_his(['launch', str(REPO / 'stacks' / 'closed_loop.yaml'),
                    '--set', 'plant.duration_s=1.5', '--set', f'recorder.bag_path={bag}'],
                   ros_env, timeout=300)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    msgs = read_bag(bag)
    states = {m.sample_index: m for m in msgs['/his/vehicle_state']}
    energies = sorted(msgs['/his/mode_energy'], key=lambda m: m.sample_index)
    configs = {m.sample_index: m for m in msgs['/his/circuit_config']}
    cmds = {m.sample_index: m for m in msgs['/his/servo_command']}
    n = len(states)
    assert n == 1501 and sorted(configs) == sorted(cmds) == list(range(n))

    cfg = yaml.safe_load((REPO / 'config' / 'closed_loop.yaml').read_text())
    sp = cfg['supervisor']['ros__parameters']
    keys = ('dwell_time_s', 'ratio_hysteresis', 'min_ratio', 'release_fraction', 'ramp_down_s',
            'switch_time_s', 'ramp_up_s', 'input_timeout_s', 'heartbeat_timeout_s',
            'pressure_limit_pa', 'recovery_time_s', 'failsafe_config')
    assert not any('lost_node' in f for c in configs.values() for f in c.faults)
    sup = None
    for me in energies:                       # offline replay, heartbeats not needed
        t = me.header.stamp.sec + me.header.stamp.nanosec * 1e-9
        if sup is None:
            sup = ValveSupervisor(SupervisorParams(**{k: sp[k] for k in keys}), t0=t)
        sup.on_mode_energy(t, me.ratio, me.energy, me.alpha)
        out = sup.update(t)
        rec = configs[me.sample_index]
        assert (CONFIGS[rec.config], PHASES[rec.phase]) == (out.config, out.phase), \
            me.sample_index
        assert rec.pressure_scale == pytest.approx(out.pressure_scale, abs=1e-12)
    assert len(msgs['/his/supervisor_transition']) == len(sup.transitions)

    gains = load_gains(shipped_gains_path('active_his'))
    timeout = cfg['controller']['ros__parameters']['config_timeout_s']
    n_active = 0
    for k in range(1, n):
        st, prev, cmd = states[k], configs[k - 1], cmds[k]
        age = (st.header.stamp.sec - prev.header.stamp.sec
               + (st.header.stamp.nanosec - prev.header.stamp.nanosec) * 1e-9)
        mode = CONFIGS[prev.config]
        assert cmd.config == prev.config
        if age > timeout or mode not in gains.K:
            assert not cmd.enabled or cmd.pressure == 0.0
            continue
        eta = np.array([m == mode for m in CONTROL_MODES], dtype=float)
        u, _ = state_feedback(gains, np.r_[st.q, st.q_dot], eta, prev.pressure_scale)
        np.testing.assert_allclose(cmd.pressure, u[0], rtol=1e-12, atol=1e-9)
        n_active += prev.pressure_scale > 0
    assert n_active > 100, 'the scenario should actuate a mode'
