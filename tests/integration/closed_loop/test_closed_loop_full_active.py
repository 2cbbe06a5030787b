"""The full-active closed loop over DDS in lock-step equals the offline closed loop.

stacks/closed_loop_full_active.yaml (config/closed_loop_full_active.yaml) runs the plant
(10-DOF, brake + steer at 80 km/h, four ideal force actuators: ``actuation.architecture
full_active``), mem_node, valve_supervisor_node, hinf_controller_node (``architecture
full_active``, ``use_supervisor: false``) and the recorder, each a separate process.

The controller applies the soft switching of thesis eq 5.1, u = -(sum_i eta_i K_i) x with eta
the MEM ratios of the four control modes renormalised to sum 1 (``control_mode_ratios``),
saturated at the gains file's u_max, the shipped gains_full_active_suv_table3_2.npz. In
lock-step command k uses state k and the ModeEnergy of sample k-1; the plant applies its
forces over the step from k to k+1. The reference is :func:`his.sim.closed_loop.
closed_loop` (same core pieces, same order), so the recorded states and forces must equal
it to floating-point noise (1e-12 m; 1e-9 N on ~400 N).
"""


import numpy as np
import pytest
import yaml
from stackutil import REPO, launch_and_read, read_bag, run_his

DURATION_S = 1.5
STACK = REPO / 'stacks' / 'closed_loop_full_active.yaml'
CONFIG = REPO / 'config' / 'closed_loop_full_active.yaml'


@pytest.fixture(scope='module')
def msgs(ros_env, tmp_path_factory):
    bag = tmp_path_factory.mktemp('closed_loop_full_active') / 'bag'
    return launch_and_read(STACK, bag, ros_env, DURATION_S, timeout=300)[0]


@pytest.fixture(scope='module')
def cfg():
    cfg = yaml.safe_load(CONFIG.read_text())
    assert cfg['plant']['ros__parameters']['actuation']['architecture'] == 'full_active'
    assert cfg['controller']['ros__parameters']['architecture'] == 'full_active'
    return cfg


@pytest.fixture(scope='module')
def offline(cfg):
    from his.sim.closed_loop import closed_loop
    return (closed_loop(cfg, duration=DURATION_S),
            closed_loop(cfg, duration=DURATION_S, actuation=False))


def by_index(msgs, topic):
    return {m.sample_index: m for m in msgs[topic]}


def test_recorded_full_active_loop_equals_the_offline_closed_loop(msgs, offline):
    from his_msgs.msg import ServoCommand
    ref, _ = offline
    n = len(ref['t'])
    states = by_index(msgs, '/his/vehicle_state')
    cmds = by_index(msgs, '/his/servo_command')
    assert sorted(states) == list(range(n)) and sorted(cmds) == list(range(n))
    assert msgs['/his/run_status'][-1].state == 2                      # FINISHED
    np.testing.assert_allclose([states[k].q for k in range(n)], ref['q'], rtol=0, atol=1e-12)
    np.testing.assert_allclose([states[k].q_dot for k in range(n)], ref['q_dot'], rtol=0,
                               atol=1e-10)
    np.testing.assert_allclose([states[k].tyre_normal_load for k in range(n)], ref['fz'],
                               rtol=1e-12, atol=1e-6)
    assert all(cmds[k].architecture == ServoCommand.FULL_ACTIVE for k in range(n))
    # lock-step command 0 has no sample -1 inputs: disabled, as offline
    assert not cmds[0].enabled and not ref['enabled'][0]
    np.testing.assert_array_equal(cmds[0].force, 0.0)
    force = np.array([cmds[k].force for k in range(1, n)])
    np.testing.assert_allclose(force, ref['force'][1:], rtol=1e-12, atol=1e-9)     # N
    assert [cmds[k].enabled for k in range(n)] == list(ref['enabled'])
    assert [cmds[k].saturated for k in range(1, n)] == list(ref['saturated'][1:])
    assert all(cmds[k].pressure == 0.0 for k in range(n))
    # the plant applied the command's forces (ideal actuators): f_servo = force
    np.testing.assert_array_equal(ref['f_servo'], ref['force'])


def test_controller_status_reports_the_mem_blend_of_the_previous_sample(msgs, offline):
    """ControllerStatus (every status_every = 10 commands) carries the eta that the command
    used: the four control-mode MEM ratios of sample k-1, renormalised (eq 5.1: sum 1)."""
    ref, _ = offline
    stat = [s for s in msgs['/his/controller_status'] if s.active_controller == 'blend']
    assert len(stat) >= 100
    t_index = {round(t * 1e3): k for k, t in enumerate(ref['t'])}
    for s in stat:
        k = t_index[round((s.header.stamp.sec + s.header.stamp.nanosec * 1e-9) * 1e3)]
        np.testing.assert_allclose(s.eta, ref['eta'][k], rtol=0, atol=1e-12)
        assert abs(sum(s.eta) - 1.0) < 1e-12 and s.eta_source == 'mem'
        np.testing.assert_allclose(s.eta_age, 1e-3, atol=1e-9)        # s: sample k-1


def test_full_active_control_reduces_the_brake_pitch_within_the_force_limit(offline):
    """Physical check against the passive run of the same scenario (same springs/dampers, no
    forces): braking pitches the car (eta dominated by pitch, then bounce) and the controller
    lowers peak pitch and the RMS pitch and heave accelerations, with forces that are
    nonzero and within u_max (gains file; state_feedback clips to it)."""
    from his.control.gains import CONTROL_MODES, load_gains, shipped_gains_path
    ref, passive = offline
    gains = load_gains(shipped_gains_path('full_active'))
    assert np.all(np.abs(ref['force']) <= gains.u_max + 1e-9)
    assert np.abs(ref['force']).max() > 100.0                              # N
    np.testing.assert_array_equal(passive['f_servo'], 0.0)
    eta = ref['eta'][ref['enabled']].mean(axis=0)
    assert CONTROL_MODES[int(np.argmax(eta))] == 'pitch'
    peak = np.abs(ref['q'][:, 1]).max()
    peak_passive = np.abs(passive['q'][:, 1]).max()
    assert peak < 0.95 * peak_passive, (peak, peak_passive)                 # rad
    acc, acc_p = (np.diff(r['q_dot'][:, :2], axis=0) / 1e-3 for r in (ref, passive))
    rms, rms_p = np.sqrt((acc ** 2).mean(axis=0)), np.sqrt((acc_p ** 2).mean(axis=0))
    assert np.all(rms < 0.6 * rms_p), (rms, rms_p)                # heave m/s^2, pitch rad/s^2


def test_full_active_with_the_supervisor_scale_equals_the_offline_loop(ros_env, tmp_path, cfg):
    """``controller.use_supervisor: true``: the blend is also scaled by the CircuitConfig
    pressure_scale of sample k-1 and disabled while the valves switch or the supervisor is
    passive (scale 0 in VIBRATION). Over 1 s the brake's pitch makes the supervisor switch
    to a mode and ramp up: the ROS run equals the offline one through it."""
    from his.sim.closed_loop import closed_loop
    duration = 1.0
    bag = tmp_path / 'bag'
    proc = run_his(['launch', str(STACK), '--set', f'plant.duration_s={duration}',
                    '--set', f'recorder.bag_path={bag}',
                    '--set', 'controller.use_supervisor=true'], ros_env, timeout=300)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    out = read_bag(bag)
    cfg = {k: {'ros__parameters': dict(v['ros__parameters'])} for k, v in cfg.items()}
    cfg['controller']['ros__parameters']['use_supervisor'] = True
    ref = closed_loop(cfg, duration=duration)
    n = len(ref['t'])
    states, cmds = by_index(out, '/his/vehicle_state'), by_index(out, '/his/servo_command')
    configs = by_index(out, '/his/circuit_config')
    np.testing.assert_allclose([states[k].q for k in range(n)], ref['q'], rtol=0, atol=1e-12)
    np.testing.assert_allclose([cmds[k].force for k in range(1, n)], ref['force'][1:],
                               rtol=1e-12, atol=1e-9)
    assert [cmds[k].enabled for k in range(1, n)] == list(ref['enabled'][1:])
    np.testing.assert_allclose([configs[k].pressure_scale for k in range(n)],
                               ref['pressure_scale'], atol=1e-12)
    # command k is disabled exactly while the configuration of sample k-1 is switching
    # (the 40 ms valve move), and zero while its scale is 0 (passive, before the first switch)
    switching = np.array([configs[k].switching for k in range(n)])
    assert 10 < switching.sum() < n // 2
    np.testing.assert_array_equal(ref['enabled'][1:], ~switching[:-1])
    scale = ref['pressure_scale']
    np.testing.assert_array_equal(ref['force'][1:][scale[:-1] == 0], 0.0)
    assert (scale == 1).any() and np.abs(ref['force']).max() > 100.0           # N
