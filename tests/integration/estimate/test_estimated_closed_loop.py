"""The closed loop on estimates over DDS (stacks/closed_loop_estimated.yaml, issue 15).

The plant runs in rig-like mode: SuspensionMeasurement through the default sensor models,
the true state only on /his/truth/vehicle_state. state_estimator_node publishes
/his/vehicle_state (model_id 'estimate') for every measurement and the MEM, NN,
supervisor and controller close the loop on it in lock-step. Checked: every sample of
every topic is there, the control nodes saw only estimates, the measurements carry sensor
noise (they differ from the truth's exact deflections by noise-sized amounts), and the
estimate follows the truth: the RMS errors of the pitch and roll rates are below a third
of the truth's RMS, and the MEM on the estimate (with the estimated road) agrees with the
MEM on the truth on the dominant mode for >= 70 % of the samples above 1 J, ratio RMS
error <= 0.1 (offline, without the servo, bench/bench_estimator.py gives 91 % and 0.039
on this scenario; the absolute angles are not compared: on a road they carry the road's
own slow rotation, which only the gyros see). The second run adds a 20 % dropout on every
channel mid-chain: every sample is still estimated, the dropped channels are counted on
/diagnostics, and the estimate still follows the truth.
"""

import numpy as np
import pytest
from stackutil import REPO, read_bag, run_his

from his.estimate.records import compare_mem
from his.mem import MotionModeEnergy
from his.models import build_model
from his.params import load_vehicle

DURATION_S = 1.0
STACK = REPO / 'stacks' / 'closed_loop_estimated.yaml'


def _launch(bag, env, *sets):
    args = ['launch', str(STACK), '--set', f'plant.duration_s={DURATION_S}',
            '--set', f'recorder.bag_path={bag}']
    for s in sets:
        args += ['--set', s]
    proc = run_his(args, env, timeout=600)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    return read_bag(bag)


@pytest.fixture(scope='module')
def clean(ros_env, tmp_path_factory):
    return _launch(tmp_path_factory.mktemp('est') / 'bag', ros_env)


@pytest.fixture(scope='module')
def dropout(ros_env, tmp_path_factory):
    return _launch(tmp_path_factory.mktemp('est_drop') / 'bag', ros_env,
                   'plant.rig_like.dropout_rate=0.2', 'plant.rig_like.seed=4')


def _by_index(msgs, topic):
    return {m.sample_index: m for m in msgs[topic]}


def _rms(a):
    return np.sqrt(np.mean(a ** 2, axis=0))


def _assert_follows(msgs):
    est, tru = _by_index(msgs, '/his/vehicle_state'), _by_index(msgs, '/his/truth/vehicle_state')
    keys = sorted(set(est) & set(tru))
    arr = {}
    for name, src in (('e', est), ('t', tru)):
        arr[name] = [np.array([getattr(src[k], f) for k in keys]) for f in ('q', 'q_dot', 'z_g')]
    (qe, qde, ze), (qt, qdt, zt) = arr['e'], arr['t']
    err, ref = _rms(qde - qdt)[1:3], _rms(qdt)[1:3]        # pitch and roll rates
    assert np.all(ref > 1e-3), ref
    assert np.all(err < ref / 3), (err, ref)
    mem = MotionModeEnergy(build_model(load_vehicle('suv_table3_2')))
    cmp = compare_mem(mem.compute(np.c_[qe, qde], ze), mem.compute(np.c_[qt, qdt], zt), 1.0)
    assert cmp['compared'] > 100, cmp
    assert cmp['dominant_agreement'] >= 0.7 and cmp['ratio_rms_error'] <= 0.1, cmp


def test_every_sample_is_estimated_and_controlled(clean):
    n = int(round(DURATION_S / 0.001)) + 1
    for topic in ('/his/suspension_measurement', '/his/truth/vehicle_state', '/his/vehicle_state',
                  '/his/mode_energy', '/his/servo_command', '/his/circuit_config'):
        assert sorted(_by_index(clean, topic)) == list(range(n)), topic
    assert {m.model_id for m in clean['/his/vehicle_state']} == {'estimate'}
    assert {m.model_id for m in clean['/his/truth/vehicle_state']} == {'10dof'}
    assert clean['/his/run_status'][-1].state == 2            # FINISHED


def test_measurements_are_noisy_and_estimate_follows_truth(clean):
    lin = build_model(load_vehicle('suv_table3_2'))
    meas = _by_index(clean, '/his/suspension_measurement')
    tru = _by_index(clean, '/his/truth/vehicle_state')
    d = np.array([meas[k].deflection for k in sorted(meas)])
    exact = lin.corner_deflection(np.array([tru[k].q for k in sorted(meas)]))
    diff = np.abs(d - exact)
    # LVDT model: 10 um rms noise, 4.6 um LSB, 200 Hz filter: differs, by well under 1 mm
    assert diff.max() > 1e-6 and np.median(diff) < 1e-3
    _assert_follows(clean)


def test_dropout_mid_chain_is_counted_and_estimate_follows(dropout):
    n = int(round(DURATION_S / 0.001)) + 1
    assert sorted(_by_index(dropout, '/his/vehicle_state')) == list(range(n))
    flags = np.array([m.deflection_valid for m in dropout['/his/suspension_measurement']])
    assert 0.1 < 1 - flags.mean() < 0.3                          # 20 % dropped
    counts = {}
    for arr in dropout['/diagnostics']:
        for st in arr.status:
            if st.name.endswith('estimator'):
                counts.update({kv.key: kv.value for kv in st.values})
    assert int(counts['dropped_deflection_1']) > 0.1 * n * 0.5, counts
    _assert_follows(dropout)
