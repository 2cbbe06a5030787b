"""Modal analysis and shape-based mode labels.

References: thesis Table 3.3 (frequencies, damping ratios, mode shapes of the Table 3.2
SUV); an antisymmetric (roll) sub-model built by hand from eq 3.4 for the roll frequency.
"""

import numpy as np
import pytest

import his.mem.modal
from his.mem import MODE_NAMES, modal_analysis
from his.models import build_model
from his.params import load_vehicle

# Thesis Table 3.3, modes 1..7 (= MODE_NAMES order), printed to the precision below.
TABLE_3_3_HZ = (1.28, 1.37, 1.51, 13.78, 13.88, 13.93, 14.1)
TABLE_3_3_ZETA = (0.2, 0.23, 0.22, 0.37, 0.36, 0.36, 0.35)

# Table 3.3 mode shapes (dof -> value) with theta in the thesis's nose-up sign. Entries the
# OCR'd table prints as 'θ', 'Ω' or blank are zero or unreadable and left out, and so is
# the wheel-roll phi entry '-0.36 + 0.052i' (inconsistent with its own second digit: the
# computed value is -0.036 + 0.052i). Our eigenvectors are the complex conjugates of the
# printed ones (the other eigenvalue of each pair), which is compared below.
TABLE_3_3_SHAPES = {
    'body_roll': {'phi': 1.0, 'z_u1': 0.07 - 0.03j, 'z_u2': -0.07 + 0.03j,
                  'z_u3': 0.08 - 0.03j, 'z_u4': -0.08 + 0.03j},
    'body_pitch': {'z_s': 0.96, 'theta': 1.0, 'z_u1': 0.29 - 0.12j, 'z_u2': 0.29 - 0.12j,
                   'z_u3': -0.06 + 0.05j, 'z_u4': -0.06 + 0.05j},
    'body_bounce': {'z_s': 1.0, 'theta': -0.45 - 0.09j, 'z_u1': 0.04 - 0.04j,
                    'z_u2': 0.04 - 0.04j, 'z_u3': 0.24 - 0.09j, 'z_u4': 0.24 - 0.09j},
    'wheel_bounce': {'z_s': -0.02 + 0.03j, 'theta': -0.01 + 0.02j,
                     'z_u3': 0.07 + 0.03j, 'z_u4': 0.07 + 0.03j},
    'wheel_roll': {'z_u1': 1.0, 'z_u2': -1.0, 'z_u3': 0.53 + 0.12j, 'z_u4': -0.53 - 0.12j},
    'wheel_pitch': {'z_s': -0.014 + 0.025j, 'theta': 0.012 - 0.019j, 'z_u1': -0.07 - 0.03j,
                    'z_u2': -0.07 - 0.03j, 'z_u3': 1.0, 'z_u4': 1.0},
    'articulation': {'phi': 0.01 - 0.02j, 'z_u1': 0.53 + 0.12j, 'z_u2': -0.53 - 0.12j,
                     'z_u3': -1.0, 'z_u4': 1.0},
}


def _decimals(x):
    s = repr(x)
    return len(s.split('.')[1]) if '.' in s else 0


@pytest.fixture(scope='module')
def suv():
    return modal_analysis(build_model(load_vehicle('suv_table3_2')))


def test_table_3_3_names_by_index(suv):
    assert [row['name'] for row in suv.table()] == list(MODE_NAMES)
    assert [row['index'] for row in suv.table()] == list(range(7))
    assert sorted(suv.labels) == list(range(7))


def test_table_3_3_frequencies_and_damping(suv):
    rows = suv.table()
    for row, f, z in zip(rows, TABLE_3_3_HZ, TABLE_3_3_ZETA, strict=True):
        # agree to the printed precision: |value - printed| <= half a unit of the last digit
        assert abs(row['frequency_hz'] - f) <= 0.5 * 10.0 ** -_decimals(f) + 1e-12, row['name']
        zd = max(_decimals(z), 2)  # '0.2' is printed for 0.20
        assert abs(row['damping_ratio'] - z) <= 0.5 * 10.0 ** -zd + 1e-12, row['name']


def test_table_3_3_mode_shapes(suv):
    dofs = suv.model.dof_names
    for name, printed in TABLE_3_3_SHAPES.items():
        shape = suv.shapes[:, suv.column_of(name)].copy()
        shape[dofs.index('theta')] *= -1               # ISO nose-down -> thesis nose-up
        k = np.argmax(np.abs([shape[dofs.index(d)] if d in printed else 0 for d in dofs]))
        shape = shape / shape[k] * np.conj(printed[dofs[k]])  # same normalisation
        for dof, value in printed.items():
            ours = np.conj(shape[dofs.index(dof)])
            tol = 0.5 * 10.0 ** -max(_decimals(abs(value.real)), _decimals(abs(value.imag)),
                                     2) + 1e-3
            assert abs(ours.real - value.real) <= tol, (name, dof, ours, value)
            if isinstance(value, complex) or abs(value) == 1.0:
                # Table 3.3 prints body-pitch z_s as the real 0.96 (computed: 0.957 - 0.170i);
                # for such real entries other than +-1 only the real part is printed.
                assert abs(ours.imag - value.imag) <= tol, (name, dof, ours, value)


def test_body_and_wheel_groups(suv):
    # Table 3.3 text: modes 1-3 body-dominated (1.28-1.51 Hz), modes 4-7 wheel-dominated.
    for col, label in enumerate(suv.labels):
        if label < 3:
            assert suv.body_share[col] > 0.5
        else:
            assert suv.body_share[col] < 0.5


def _kinetic_share(model, ma, col):
    """Share of each DOF in the mode's kinetic energy, |phi_j|^2 M_jj / sum."""
    e = np.abs(ma.shapes[:, col]) ** 2 * np.diag(model.M)
    return dict(zip(model.dof_names, e / e.sum(), strict=True))


BODY_DOF = {'body_roll': 'phi', 'body_pitch': 'theta', 'body_bounce': 'z_s'}

VARIANTS = {
    'table_3_2': {},
    'soft_front_15kN': {'k_s': [15e3, 15e3, 46.5e3, 46.5e3]},
    'stiff_front_150kN': {'k_s': [150e3, 150e3, 46.5e3, 46.5e3]},
    'soft_rear_15kN': {'k_s': [40e3, 40e3, 15e3, 15e3]},
    # lighter roll inertia: body roll (2.1 Hz) above body bounce (1.5 Hz)
    'light_roll_300': {'I_xx': 300.0},
    'heavy_roll_2500': {'I_xx': 2500.0},
    'heavy_pitch_6000': {'I_yy': 6000.0},
}


def _check_labels(model):
    ma = modal_analysis(model)
    assert sorted(ma.labels) == sorted(set(ma.labels))          # each label once
    f = ma.natural_frequency_hz
    body = [c for c, lab in enumerate(ma.labels) if MODE_NAMES[lab] in BODY_DOF]
    wheel = [c for c in range(model.n) if c not in body]
    assert len(body) == model.n_body
    # body group: the low-frequency, body-dominated modes
    assert max(f[body]) < min(f[wheel])
    assert min(ma.body_share[body]) > 0.5 > max(ma.body_share[wheel])
    for col in body:
        name = MODE_NAMES[ma.labels[col]]
        share = _kinetic_share(model, ma, col)
        body_shares = {d: share[d] for d in model.body_dofs}
        assert max(body_shares, key=body_shares.get) == BODY_DOF[name], (name, share)
    # wheel group: left/right in phase for bounce/pitch, in anti-phase for roll/articulation
    n_b, wy = model.n_body, model.wheel_y
    for col in wheel:
        name = MODE_NAMES[ma.labels[col]]
        if np.ptp(wy) > 0:
            left, right = ma.shapes[n_b:][wy > 0, col], ma.shapes[n_b:][wy < 0, col]
            corr = np.real(np.vdot(left, right))
            assert (corr > 0) == (name in ('wheel_bounce', 'wheel_pitch')), name
    return ma


@pytest.mark.parametrize('variant', sorted(VARIANTS))
def test_labels_follow_shapes_when_parameters_change(variant):
    _check_labels(build_model(load_vehicle('suv_table3_2').with_values(**VARIANTS[variant])))


@pytest.mark.parametrize('name', ['pitch_half_car_table4_1', 'roll_half_car_table4_1',
                                  'ford_territory_table7_1'])
def test_half_car_labels(name):
    model = build_model(load_vehicle(name))
    ma = _check_labels(model)
    expected = {'pitch_half_car': {'body_pitch', 'body_bounce', 'wheel_bounce', 'wheel_pitch'},
                'roll_half_car': {'body_roll', 'body_bounce', 'wheel_bounce', 'wheel_roll'}}
    assert set(ma.names) == expected[model.name]


def test_half_car_frequencies_equal_full_car_modes():
    # The pitch half car is the SUV in symmetric motion (see test_models): each labelled
    # mode must carry the frequency of the SUV mode of the same name.
    full = modal_analysis(build_model(load_vehicle('suv_table3_2')))
    half = modal_analysis(build_model(load_vehicle('pitch_half_car_table4_1')))
    for name in half.names:
        assert half.natural_frequency_hz[half.column_of(name)] == pytest.approx(
            full.natural_frequency_hz[full.column_of(name)], rel=1e-9)


def _roll_submodel_hz(p):
    """Lowest natural frequency of the antisymmetric motions (phi, a_f, a_r), by hand.

    z_u1 = -z_u2 = a_f, z_u3 = -z_u4 = a_r; corner stroke of eq 3.4: t phi - a.
    """
    kf, kr = p['k_s'][0], p['k_s'][2]
    cf, cr = p['c_s'][0], p['c_s'][2]
    kt, mu = p['k_t'][0], p['m_u'][0]
    tf, tr = p['t_f'], p['t_r']
    M = np.diag([p['I_xx'], 2 * mu, 2 * mu])

    def mat(a, b, t=(0.0, 0.0)):
        return np.array([[2 * a * tf ** 2 + 2 * b * tr ** 2, -2 * a * tf, -2 * b * tr],
                         [-2 * a * tf, 2 * (a + t[0]), 0.0],
                         [-2 * b * tr, 0.0, 2 * (b + t[1])]])

    K, C = mat(kf, kr, (kt, kt)), mat(cf, cr)
    A = np.block([[np.zeros((3, 3)), np.eye(3)],
                  [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    return np.min(np.abs(np.linalg.eigvals(A))) / (2 * np.pi)


@pytest.mark.parametrize('I_xx', [200.0, 300.0, 780.0, 1500.0, 4000.0])
def test_body_roll_frequency_follows_roll_inertia(I_xx):
    p = load_vehicle('suv_table3_2').with_values(I_xx=I_xx)
    ma = modal_analysis(build_model(p))
    f_roll = ma.natural_frequency_hz[ma.column_of('body_roll')]
    assert f_roll == pytest.approx(_roll_submodel_hz(p), rel=1e-9)


def test_roll_moves_through_the_other_body_modes():
    # I_xx 4000 -> roll below pitch and bounce; I_xx 200 -> roll above both.
    for I_xx, order in ((4000.0, 0), (200.0, 2)):
        ma = modal_analysis(build_model(load_vehicle('suv_table3_2').with_values(I_xx=I_xx)))
        f = {n: ma.natural_frequency_hz[ma.column_of(n)] for n in BODY_DOF}
        assert sorted(f, key=f.get).index('body_roll') == order


@pytest.mark.parametrize('seed', [0, 1, 2, 3])
def test_labels_do_not_depend_on_eigen_solver_order(monkeypatch, seed):
    model = build_model(load_vehicle('suv_table3_2').with_values(I_xx=300.0))
    ref = modal_analysis(model)
    ref_f = {n: ref.natural_frequency_hz[ref.column_of(n)] for n in MODE_NAMES}
    eig = np.linalg.eig
    rng = np.random.default_rng(seed)

    def shuffled(a):
        lam, vec = eig(a)
        idx = rng.permutation(len(lam))
        return lam[idx], vec[:, idx]

    monkeypatch.setattr(his.mem.modal.np.linalg, 'eig', shuffled)
    ma = modal_analysis(model)
    monkeypatch.undo()
    assert ma.labels != ref.labels or seed == 0  # the order really changed (seed 0 aside)
    for n in MODE_NAMES:
        assert ma.natural_frequency_hz[ma.column_of(n)] == pytest.approx(ref_f[n], rel=1e-12)


def test_undamped_model_is_oscillatory_with_zero_damping():
    ma = modal_analysis(build_model(load_vehicle('suv_table3_2').with_values(c_s=[0.0] * 4)))
    np.testing.assert_allclose(ma.damping_ratio, 0.0, atol=1e-9)
    assert sorted(ma.labels) == list(range(7))
