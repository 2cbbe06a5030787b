"""The active-HIS closed loop over DDS in lock-step equals the offline closed loop.

stacks/closed_loop.yaml (config/closed_loop.yaml, ``plant.actuation.enabled: true``) runs the
plant (10-DOF, brake + steer at 80 km/h), mem_node, valve_supervisor_node,
hinf_controller_node and the recorder, each a separate process. The plant applies the
ServoCommand / CircuitConfig of sample k over the step from k to k+1 through
his.hydraulics.actuator.ActuatorModel (eq 7.15 servo, directional valves).

The reference is :func:`his.sim.closed_loop.closed_loop`: the same core pieces in one
process (the plant's Car10Plant, MotionModeEnergy.compute_one, ValveSupervisor, eq 5.1
``state_feedback`` with the configuration of sample k-1, the same ActuatorModel). Lock-step
makes the ROS run deterministic, so the recorded states and commands must equal it to
floating-point noise (same operations in the same order: 1e-12 m, 1e-6 Pa on ~1e5 Pa).
"""


import numpy as np
import pytest
import yaml
from stackutil import REPO, launch_and_read, read_bag, run_his

DURATION_S = 1.5
STACK = REPO / 'stacks' / 'closed_loop.yaml'
CONFIG = REPO / 'config' / 'closed_loop.yaml'


@pytest.fixture(scope='module')
def msgs(ros_env, tmp_path_factory):
    bag = tmp_path_factory.mktemp('closed_loop') / 'bag'
    return launch_and_read(STACK, bag, ros_env, DURATION_S, timeout=300)[0]


@pytest.fixture(scope='module')
def offline():
    from his.sim.closed_loop import closed_loop
    cfg = yaml.safe_load(CONFIG.read_text())
    assert cfg['plant']['ros__parameters']['actuation']['enabled'] is True
    return (closed_loop(cfg, duration=DURATION_S),
            closed_loop(cfg, duration=DURATION_S, actuation=False))


def by_index(msgs, topic):
    return {m.sample_index: m for m in msgs[topic]}


def test_every_sample_state_command_and_config_is_recorded(msgs):
    n = int(round(DURATION_S / 0.001)) + 1
    for topic in ('/his/vehicle_state', '/his/servo_command', '/his/circuit_config',
                  '/his/mode_energy', '/his/suspension_measurement'):
        assert sorted(by_index(msgs, topic)) == list(range(n)), topic
    assert msgs['/his/run_status'][-1].state == 2            # FINISHED


def test_no_message_of_a_clean_run_is_dropped_as_corrupt(msgs):
    """Nothing in this run is corrupt, so no node may count a drop as such, and every
    ControllerStatus (one per ``status_every`` = 10 commands) is in the bag. (Here every
    node has its own process and DDS pads payloads to 4 bytes; the in-process case, where
    a short last string was once refused, is test_realtime_stack's.)"""
    n = int(round(DURATION_S / 0.001)) + 1
    last = {}
    for arr in msgs['/diagnostics']:
        for st in arr.status:
            last[st.name] = {kv.key: kv.value for kv in st.values}
    assert {'/recorder', '/controller', '/supervisor'} <= set(last), sorted(last)
    for name, values in last.items():
        assert int(values.get('dropped_corrupt', 0)) == 0, (name, values)
    assert len(msgs['/his/controller_status']) >= n // 10, len(msgs['/his/controller_status'])


def test_recorded_loop_equals_the_offline_closed_loop(msgs, offline):
    ref, passive = offline
    states = by_index(msgs, '/his/vehicle_state')
    cmds = by_index(msgs, '/his/servo_command')
    configs = by_index(msgs, '/his/circuit_config')
    n = len(ref['t'])
    q = np.array([states[k].q for k in range(n)])
    qd = np.array([states[k].q_dot for k in range(n)])
    np.testing.assert_allclose(q, ref['q'], rtol=0, atol=1e-12)
    np.testing.assert_allclose(qd, ref['q_dot'], rtol=0, atol=1e-10)
    np.testing.assert_allclose([states[k].tyre_normal_load for k in range(n)], ref['fz'],
                               rtol=1e-12, atol=1e-6)
    # commands 1..n-1 (sample 0's uses whatever configuration arrived first: disabled anyway)
    np.testing.assert_allclose([cmds[k].pressure for k in range(1, n)], ref['pressure'][1:],
                               rtol=1e-12, atol=1e-6)
    assert [cmds[k].enabled for k in range(1, n)] == list(ref['enabled'][1:])
    assert not cmds[0].enabled and cmds[0].pressure == 0.0
    assert [configs[k].config for k in range(n)] == list(ref['config'])
    np.testing.assert_allclose([configs[k].pressure_scale for k in range(n)],
                               ref['pressure_scale'], atol=1e-12)
    # the loop is closed: the servo acted (a mode was configured and pressurised) and moved
    # the car away from the passive run of the same scenario
    assert ref['enabled'].sum() > 100 and np.abs(ref['dp']).max() > 1e4       # Pa
    assert np.abs(ref['q'] - passive['q']).max() > 1e-5                       # m or rad
    np.testing.assert_array_equal(passive['f_servo'], 0.0)


def test_circuit_pressures_carry_the_simulated_servo_pressure(msgs, offline):
    """SuspensionMeasurement.circuit_pressure = (+dp/2, -dp/2) without a passive HIS
    (suspension spring_damper), dp the servo load pressure applied from that sample on."""
    ref, _ = offline
    meas = by_index(msgs, '/his/suspension_measurement')
    n = len(ref['t'])
    assert all(all(meas[k].circuit_pressure_valid) for k in range(n))
    p = np.array([meas[k].circuit_pressure for k in range(n)])
    # sample k is published after the step that used dp(t_{k-1}); sample 0 before any
    np.testing.assert_allclose(p[1:, 0] - p[1:, 1], ref['dp'][:-1], rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(p[:, 0], -p[:, 1], atol=1e-9)
    np.testing.assert_array_equal(p[0], [0.0, 0.0])


def test_demo_servo_replay_recovers_the_applied_servo_force(msgs, offline):
    """`his demo` recomputes the servo force from the recorded CircuitConfig + ServoCommand
    through the plant's ActuatorModel: it must equal the force the loop applied."""
    from his.cli.demo import servo_replay
    ref, _ = offline
    act = yaml.safe_load(CONFIG.read_text())['plant']['ros__parameters']['actuation']
    f, dp = servo_replay(msgs['/his/circuit_config'], msgs['/his/servo_command'], act)
    np.testing.assert_allclose(f, ref['f_servo'], rtol=1e-12, atol=1e-6)       # N
    np.testing.assert_allclose(dp, ref['dp'], rtol=1e-12, atol=1e-6)           # Pa
    assert np.abs(f).max() > 10.0


def test_demo_stack_with_passive_his_and_nn_equals_the_offline_loop(ros_env, tmp_path):
    """stacks/closed_loop_demo.yaml (make demo: passive HIS under the servo, nn_node as a
    sixth process, supervisor reading the simulated circuit pressures) for 1 s: states and
    circuit pressures (p0 + / - dp/2, p0 the passive HIS accumulators, ~20 bar) equal the
    offline loop of the same config."""
    from his.sim.closed_loop import closed_loop
    duration = 1.0
    bag = tmp_path / 'demo'
    proc = run_his(['launch', str(REPO / 'stacks' / 'closed_loop_demo.yaml'),
                    '--set', f'plant.duration_s={duration}', '--set', f'recorder.bag_path={bag}'],
                   ros_env, timeout=300)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    out = read_bag(bag)
    cfg = yaml.safe_load((REPO / 'config' / 'closed_loop_demo.yaml').read_text())
    assert cfg['plant']['ros__parameters']['suspension'] == 'passive_his'
    ref = closed_loop(cfg, duration=duration)
    n = len(ref['t'])
    states = by_index(out, '/his/vehicle_state')
    meas = by_index(out, '/his/suspension_measurement')
    assert sorted(states) == list(range(n))
    assert sorted(by_index(out, '/his/mode_ratio_nn')) == list(range(n))
    np.testing.assert_allclose([states[k].q for k in range(n)], ref['q'], rtol=0, atol=1e-12)
    p = np.array([meas[k].circuit_pressure for k in range(n)])
    np.testing.assert_allclose(p, ref['circuit_pressure'], rtol=1e-12, atol=1e-6)
    assert 1.5e6 < p.min() and p.max() < 2.5e6             # Pa: about the 20 bar working
    assert ref['enabled'].sum() > 100
    assert not any(f.startswith('pressure_limit') for m in out['/his/circuit_config']
                   for f in m.faults)
