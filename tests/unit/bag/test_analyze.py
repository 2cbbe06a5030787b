"""``his analyze``: the MEM recomputed from a bag and compared with its recorded ModeEnergy.

The bag is written here with the real his_msgs definitions (so the test needs the
sourced workspace, as every his_msgs user does). The states are free vibrations in the
body-pitch mode (``MotionModeEnergy.mode_state``): by modal orthogonality (eqs 3.12-3.16)
the pitch mode then holds all the energy, so it dominates every sample.
"""

import json

import numpy as np
import pytest

from his.analyze import analyze_mem
from his.analyze.bag_mem import recompute
from his.bag import BagWriter, default_qos, full_definition
from his.cli import main
from his.mem import MODE_NAMES
from his.models import build_model
from his.params import load_vehicle

N = 40
DT_NS = 1_000_000
PERTURB_J = 1e-3        # added to one recorded energy: the report must find exactly it
PERTURBED = (7, 1)      # (sample, mode)


def _defs(helpers):
    return helpers.his_definitions('VehicleState', 'ModeEnergy')


@pytest.fixture
def bag(tmp_path, mem, helpers):
    defs = _defs(helpers)
    stores = {t: helpers.make_typestore(d, f'his_msgs/msg/{t}') for t, d in defs.items()}
    X = np.array([mem.mode_state('body_pitch', 0.01, phase=0.2 * k) for k in range(N)])
    zg = np.zeros((N, 4))
    ref = recompute(mem, X, zg, 'node')  # as mem_node computes: compute_one per sample
    path = tmp_path / 'run'
    with BagWriter(path) as writer:
        for t, d in defs.items():
            writer.add_topic(f'/his/{"vehicle_state" if t == "VehicleState" else "mode_energy"}',
                             f'his_msgs/msg/{t}', d, offered_qos_profiles=[default_qos()])
        for k in range(N + 1):
            st = stores['VehicleState']
            ty = st.types
            stamp = ty['builtin_interfaces/msg/Time'](sec=0, nanosec=k * DT_NS)
            header = ty['std_msgs/msg/Header'](stamp=stamp, frame_id='base_link')
            q = X[k] if k < N else np.full(14, np.nan)  # the last state is bad: dropped
            msg = ty['his_msgs/msg/VehicleState'](
                header=header, model_id='7dof', sample_index=k, q=q[:7].copy(),
                q_dot=q[7:].copy(), z_g=np.zeros(4), z_g_dot=np.zeros(4), has_planar=False,
                v_x=0.0, v_y=0.0, yaw_rate=0.0, a_x=0.0, a_y=0.0, steer_angle=0.0,
                tyre_normal_load=np.zeros(4))
            writer.write('/his/vehicle_state', k * DT_NS,
                         st.serialize_cdr(msg, 'his_msgs/msg/VehicleState'))
            if k == N:
                continue
            se = stores['ModeEnergy']
            energy = ref.energy[k].copy()
            if k == PERTURBED[0]:
                energy[PERTURBED[1]] += PERTURB_J
            dominant = 0 if k == 3 else int(ref.dominant[k])  # one wrong dominant mode
            te = se.types
            rec = te['his_msgs/msg/ModeEnergy'](
                header=te['std_msgs/msg/Header'](
                    stamp=te['builtin_interfaces/msg/Time'](sec=0, nanosec=k * DT_NS),
                    frame_id='base_link'),
                model_id='7dof', sample_index=k, kinetic=ref.kinetic[k].copy(),
                potential=ref.potential[k].copy(), energy=energy, ratio=ref.ratio[k].copy(),
                total_energy=float(ref.total[k]), dominant_mode=dominant,
                energy_class=int(ref.energy_class[k]), mode_class=ref.mode_class[k].copy(),
                alpha=20.0, beta=1000.0)
            writer.write('/his/mode_energy', k * DT_NS,
                         se.serialize_cdr(rec, 'his_msgs/msg/ModeEnergy'))
    return path


def test_recomputation_matches_and_finds_the_planted_differences(bag):
    report, data = analyze_mem(bag)
    assert report['samples'] == N
    assert report['dropped_states'] == {'non_finite': 1}
    assert report['vehicle'] == 'suv_table3_2' and report['vehicle_source'] == 'default'
    assert (report['alpha_J'], report['beta_J']) == (20.0, 1000.0)  # as recorded
    assert report['dominant_fraction']['body_pitch'] == 1.0  # pure pitch vibration
    rec = report['recorded_mode_energy']
    assert rec['matched'] == N and rec['unmatched_recorded'] == 0
    diff = rec['max_abs_diff']
    assert diff['energy'] == pytest.approx(PERTURB_J, rel=1e-9)
    # same inputs, same code path as the recording: the other fields agree to the bit
    assert diff['kinetic'] == 0.0 and diff['potential'] == 0.0 and diff['ratio'] == 0.0
    assert rec['dominant_mismatches'] == 1
    assert data['result'].energy.shape == (N, len(MODE_NAMES))
    # the batched path sums in another order: equal to rounding (J; energies here ~1e2 J)
    batch = analyze_mem(bag, method='batch')[0]['recorded_mode_energy']['max_abs_diff']
    assert batch['kinetic'] < 1e-9 and batch['energy'] == pytest.approx(PERTURB_J, rel=1e-6)


def test_cli_writes_report_and_figures(bag, tmp_path, capsys):
    out = tmp_path / 'figs'
    assert main(['analyze', str(bag), '--json', '--out', str(out)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['nn']['available'] is False
    assert 'no /his/suspension_measurement' in report['nn']['reason']
    assert sorted(p.name for p in out.iterdir()) == ['mem_energy.png', 'mem_vs_recorded.png']
    assert main(['analyze', str(bag), '--no-plots', '--vehicle', 'suv_table3_2']) == 0
    text = capsys.readouterr().out
    assert 'suv_table3_2 (from option)' in text
    assert 'dominant-mode mismatches 1' in text


def test_a_bag_without_states_is_a_clear_error(tmp_path, capsys):
    path = tmp_path / 'empty'
    with BagWriter(path) as writer:
        writer.add_topic('/x', 'std_msgs/msg/Int32', 'int32 data\n',
                         offered_qos_profiles=[default_qos()])
    assert main(['analyze', str(path), '--no-plots']) == 2
    assert 'no topic /his/vehicle_state' in capsys.readouterr().err


def test_nn_runs_on_recorded_deflections_or_says_why_not(tmp_path, mem, helpers):
    """Deflections of a pure body-pitch vibration, s = D q (corner_deflection), through
    the NN. The body ratios of his.nn sum to 1 (interpret.combine_energy normalises), and
    the comparison with the MEM body shares covers every sample with >= 1 J."""
    from his.analyze.bag_nn import analyze_nn
    defs = _defs(helpers)
    defs['SuspensionMeasurement'] = full_definition('his_msgs/msg/SuspensionMeasurement')
    store = helpers.make_typestore(defs['SuspensionMeasurement'],
                                   'his_msgs/msg/SuspensionMeasurement')
    ty = store.types
    model = build_model(load_vehicle('suv_table3_2'))
    X = np.array([mem.mode_state('body_pitch', 0.01, phase=0.3 * k) for k in range(N)])
    s = model.corner_deflection(X[:, :7])
    path = tmp_path / 'meas'
    with BagWriter(path) as writer:
        writer.add_topic('/his/suspension_measurement', 'his_msgs/msg/SuspensionMeasurement',
                         defs['SuspensionMeasurement'], offered_qos_profiles=[default_qos()])
        for k in range(N):
            msg = ty['his_msgs/msg/SuspensionMeasurement'](
                header=ty['std_msgs/msg/Header'](
                    stamp=ty['builtin_interfaces/msg/Time'](sec=0, nanosec=k * DT_NS),
                    frame_id='base_link'),
                source_id='test', sample_index=k, deflection=s[k].copy(),
                deflection_valid=np.ones(4, dtype=bool) if k != 4 else np.zeros(4, dtype=bool),
                accel_vertical=0.0, accel_lateral=0.0, accel_longitudinal=0.0,
                accel_vertical_valid=False, accel_lateral_valid=False,
                accel_longitudinal_valid=False, hub_accel=np.zeros(4),
                hub_accel_valid=np.zeros(4, dtype=bool), circuit_pressure=np.zeros(2),
                circuit_pressure_valid=np.zeros(2, dtype=bool), roll_rate=0.0, pitch_rate=0.0,
                roll_rate_valid=False, pitch_rate_valid=False)
            writer.write('/his/suspension_measurement', k * DT_NS,
                         store.serialize_cdr(msg, 'his_msgs/msg/SuspensionMeasurement'))
    from his.analyze.bag_mem import States
    states = States(np.arange(N) * 1e-3, np.arange(N), X, np.zeros((N, 4)))
    mem_data = {'states': states, 'result': recompute(mem, X, np.zeros((N, 4)))}
    report, data = analyze_nn(path, load_vehicle('suv_table3_2'), mem_data=mem_data)
    assert report['samples'] == N - 1 and report['invalid_samples'] == 1
    if not report['available']:
        assert report['reason']  # his.nn or its model missing: said, not guessed
        return
    total = sum(data['ratios'].values())
    np.testing.assert_allclose(total, 1.0, atol=1e-9)
    body_energy = mem_data['result'].energy[:, [2, 1, 0]].sum(axis=1)  # bounce, pitch, roll
    kept = np.delete(body_energy, 4)
    assert report['versus_mem']['compared'] == int(np.sum(kept >= 1.0)) == N - 1  # ~16 J each
