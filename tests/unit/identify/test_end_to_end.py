"""End to end (issue 16 item 7): a vehicle the code has never seen, identified from its
simulated drops, drives `his modes`, the smallest NN training run and `his control
design` like the true file does.

The unseen vehicle is the SUV with its springs 10 % stiffer, dampers 10 % softer and
pitch inertia 10 % larger;
the template handed to the identification is the shipped SUV. Ideal sensors keep the
run deterministic (noise is the benchmark's subject), and the drops are 3 s (the body
modes, 1.2-1.6 Hz, decay within it). The NN step is the smallest training run of the core
(:func:`his.nn.train.train_model` with 8 segments of 2 s, 2 epochs, the function
``his nn train`` calls): what the identified file changes there is the two half-car
planes it trains on, compared with the true file's. The H-infinity
design (two SDPs) is the slowest part left.
"""

import json

import numpy as np
import pytest

from his.cli import main
from his.identify.analysis import identify_modal, public
from his.identify.droptest import run_drop
from his.identify.physical import file_hash, fit, merge_modes, vehicle_yaml
from his.params import load_vehicle
from his.sensors import SensorSet

#: Against a hung run only: the drops, the fit and two SDPs took ~2.5 min at a load of 12 and
#: exceeded the suite's 600 s under a load average of 30 on this shared 2-core machine.
pytestmark = pytest.mark.timeout(2400)


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture(scope='module')
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp('e2e')
    suv = load_vehicle('suv_table3_2')
    truth = suv.with_values(k_s=suv['k_s'] * 1.1, c_s=suv['c_s'] * 0.9, I_yy=suv['I_yy'] * 1.1)
    truth_path = d / 'truth.yaml'
    truth_path.write_text(vehicle_yaml(truth, {'residuals': [], 'values': {},
                                               'standard_errors': {}, 'warnings': []},
                                       [], 'truth', 0.0))
    modal = []
    for k in ('bounce', 'roll', 'pitch'):
        res = public(identify_modal([run_drop(k, vehicle=truth, duration=3.0,
                                              sensors=SensorSet(ideal=True))]))
        p = d / f'{k}.json'
        p.write_text(json.dumps(res, default=str))
        modal.append((p, res))
    M = float(truth['m_s'] + truth['m_u'].sum())
    out = fit(suv, merge_modes([r for _, r in modal]), M)
    ident = d / 'identified.yaml'
    ident.write_text(vehicle_yaml(
        type(out['vehicle'])('identified', 'drop tests', 'full_car', out['vehicle'].values),
        out, [(str(p), file_hash(p)) for p, _ in modal], 'inverse eigenvalue problem', M))
    return truth_path, ident, d


def test_identified_file_loads_and_matches_the_truth(files):
    truth, ident, _ = files
    a, b = load_vehicle(truth), load_vehicle(ident)
    text = ident.read_text()
    for key in ('m_s', 'I_xx', 'I_yy', 'k_s', 'c_s'):
        if f'parameter {key}' in text:        # undetermined: named, left at the template
            assert 'WARNING' in text
            continue
        np.testing.assert_allclose(b[key], a[key], rtol=0.05, err_msg=key)


def test_modes_of_identified_and_true_files_agree(files, capsys):
    truth, ident, _ = files
    t = {m['name']: m for m in _json(capsys, ['modes', '--params', str(truth), '--json'])['modes']}
    i = {m['name']: m for m in _json(capsys, ['modes', '--params', str(ident), '--json'])['modes']}
    for name in ('body_roll', 'body_pitch', 'body_bounce'):
        assert i[name]['frequency_hz'] == pytest.approx(t[name]['frequency_hz'], rel=0.01)
        assert i[name]['damping_ratio'] == pytest.approx(t[name]['damping_ratio'], abs=0.01)


#: The smallest training run: enough samples for both planes, seconds of CPU.
NN_SMALL = {'segments': 8, 'duration_s': 2.0, 'epochs': 2, 'per_bin': 100}


def _plane_modes(vehicle):
    """Undamped natural frequencies (Hz) of the NN's two half-car planes of a full car."""
    from his.models import build_model
    from his.nn.train import half_cars
    out = []
    for half in half_cars(vehicle):
        model = build_model(half)
        w2 = np.linalg.eigvals(np.linalg.solve(model.M, model.K)).real
        out.append(np.sort(np.sqrt(w2)) / (2 * np.pi))
    return out


def test_nn_training_on_the_identified_file(files):
    from his.nn.train import train_model
    truth, ident, _ = files
    a, b = load_vehicle(truth), load_vehicle(ident)
    meta, planes = train_model(b, seed=0, settings=NN_SMALL)
    assert meta['vehicle_digest'] == b.digest() != a.digest()
    for plane in ('pitch', 'roll'):
        net = planes[plane][0]
        assert net.w_hidden.shape[0] > 0 and np.all(np.isfinite(net.w_hidden)), plane
    # what the identified file changes in the NN: the pitch and roll half cars it trains
    # on; their natural frequencies within the 1 % modal target of the true file's
    for fb, fa in zip(_plane_modes(b), _plane_modes(a), strict=True):
        np.testing.assert_allclose(fb, fa, rtol=0.01)


def test_control_design_of_identified_and_true_files_agree(files, capsys):
    truth, ident, d = files
    g = {}
    for name, path in (('truth', truth), ('ident', ident)):
        out = _json(capsys, ['control', 'design', '--arch', 'active_his', '--params',
                             str(path), '--out', str(d / f'{name}_gains.yaml'), '--json'])
        g[name] = out[0]['gamma']
    for mode, gamma in g['truth'].items():
        assert g['ident'][mode] == pytest.approx(gamma, rel=0.05), mode
