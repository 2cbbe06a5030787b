"""Linear vehicle models: M, C, K of thesis eq 3.6 and their invariants.

References: thesis eqs 3.4-3.6 (7-DOF car, built by hand below, with the ISO 8855 pitch
sign theta = -theta_thesis), eq 3.8 (state space); the half cars of eq 4.1 and eq 7.5
are compared with the 7-DOF car on its symmetric / antisymmetric motions.
"""

import numpy as np
import pytest

from his.errors import DimensionError, ParameterError
from his.models import build_model
from his.params import load_vehicle

SHIPPED = ('suv_table3_2', 'pitch_half_car_table4_1', 'roll_half_car_table4_1',
           'ford_territory_table7_1')


@pytest.fixture(scope='module', params=SHIPPED)
def model(request):
    return build_model(load_vehicle(request.param))


def test_model_names_and_sizes():
    sizes = {'suv_table3_2': ('7dof', 7), 'pitch_half_car_table4_1': ('pitch_half_car', 4),
             'roll_half_car_table4_1': ('roll_half_car', 4),
             'ford_territory_table7_1': ('roll_half_car', 4)}
    for name, (kind, n) in sizes.items():
        m = build_model(load_vehicle(name))
        assert (m.name, m.n) == (kind, n)
        assert m.M.shape == m.C.shape == m.K.shape == (n, n)
        assert m.F_road.shape == (n, m.n_wheels)


def test_build_model_rejects_non_params():
    with pytest.raises(ParameterError):
        build_model({'m_s': 1800.0})


def test_matrices_symmetric(model):
    # to round-off: L K_s L^T is summed in a different order above and below the diagonal
    for mat in (model.M, model.C, model.K):
        np.testing.assert_allclose(mat, mat.T, rtol=0, atol=1e-14 * np.abs(mat).max())


def test_mass_and_stiffness_positive_definite(model):
    assert np.linalg.eigvalsh(model.M).min() > 0
    assert np.linalg.eigvalsh(model.K).min() > 0


def test_damping_psd_with_rigid_null_space(model):
    # C only holds the corner dampers (eq 3.6): PSD with rank n_w, its null space is the
    # motions with no damper stroke.
    w = np.linalg.eigvalsh(model.C)
    assert w.min() > -1e-9 * w.max()
    assert np.linalg.matrix_rank(model.C) == model.n_wheels


def _k_eq_3_6(p):
    """K of eq 3.6 from the corner geometry of eq 3.4, written out by hand."""
    lf, lr, tf, tr = p['l_f'], p['l_r'], p['t_f'], p['t_r']
    # eq 3.4, nose-up pitch, corners FL FR RL RR: z_i = z_s + (lf, lf, -lr, -lr) theta_thesis
    # + (tf, -tf, tr, -tr) phi.
    L_thesis = np.array([[1.0, 1.0, 1.0, 1.0],
                         [lf, lf, -lr, -lr],
                         [tf, -tf, tr, -tr]])
    Ks, Kt = np.diag(p['k_s']), np.diag(p['k_t'])
    K = np.block([[L_thesis @ Ks @ L_thesis.T, -L_thesis @ Ks],
                  [-Ks @ L_thesis.T, Ks + Kt]])
    flip = np.diag([1.0, -1.0, 1, 1, 1, 1, 1])   # theta_ISO = -theta_thesis
    return flip @ K @ flip


def test_full_car_K_is_eq_3_6():
    p = load_vehicle('suv_table3_2').with_values(t_r=0.6, k_s=[40e3, 41e3, 46.5e3, 47e3])
    m = build_model(p)
    np.testing.assert_allclose(m.K, _k_eq_3_6(p), rtol=1e-14, atol=0)
    # one entry by hand: K[theta, theta] = sum k_s x_i^2 (N m/rad)
    assert m.K[1, 1] == pytest.approx(40e3 * 1.36 ** 2 + 41e3 * 1.36 ** 2
                                      + 46.5e3 * 1.43 ** 2 + 47e3 * 1.43 ** 2, rel=1e-14)


def test_pitch_sign_is_iso_nose_down():
    # ISO 8855: positive theta lowers the front corners by l_f theta, raises the rear.
    m = build_model(load_vehicle('suv_table3_2'))
    q = np.zeros(7)
    q[1] = 0.01
    np.testing.assert_allclose(m.L.T @ q[:3], [-0.0136, -0.0136, 0.0143, 0.0143], atol=1e-15)
    q = np.zeros(7)
    q[2] = 0.01  # roll, left side up
    np.testing.assert_allclose(m.L.T @ q[:3], [0.00575, -0.00575, 0.00575, -0.00575],
                               atol=1e-15)


def test_mass_matrix_is_diag_of_table():
    p = load_vehicle('suv_table3_2')
    np.testing.assert_array_equal(np.diag(build_model(p).M), [1800, 3800, 780, 40, 40, 40, 40])


def test_state_space_is_eq_3_8(model):
    A, B = model.state_space()
    n = model.n
    rng = np.random.default_rng(1)
    q, qd, xg = rng.normal(size=n), rng.normal(size=n), rng.normal(size=model.n_wheels)
    Xd = A @ np.r_[q, qd] + B @ xg
    np.testing.assert_allclose(Xd[:n], qd, rtol=0, atol=0)
    np.testing.assert_allclose(model.M @ Xd[n:], model.F_road @ xg - model.C @ qd - model.K @ q,
                               rtol=1e-10, atol=1e-9)


def test_potential_energy_is_quadratic_form_of_K(model):
    # 0.5 q^T K q = suspension + tyre spring energy for a level road (eq 3.13 with y_g = 0).
    if model.params.get('k_tr', 0.0):
        pytest.skip('k_tr covered separately')
    rng = np.random.default_rng(2)
    q = rng.normal(scale=0.01, size=(20, model.n))
    X = np.hstack([q, np.zeros_like(q)])
    _, pot = model.mechanical_energy(X)
    np.testing.assert_allclose(pot, 0.5 * np.einsum('ki,ij,kj->k', q, model.K, q), rtol=1e-12)


def _rigid_motions(model):
    """Rigid motions of car + ground: (q, x_g) pairs with every spring unstretched."""
    out = []
    for dof in model.body_dofs:
        xm = np.array([0.02 if d == dof else 0.0 for d in model.body_dofs])
        xg = model.L.T @ xm                      # the ground moves with the body corners
        out.append((np.r_[xm, xg], xg))
    return out


def test_uniform_road_gives_rigid_heave(model):
    # A level road raised by 1 m: the whole car rises 1 m (z_s and every wheel), no rotation.
    G = model.static_road_response()
    q = G @ np.ones(model.n_wheels)
    expected = np.r_[[1.0 if d == 'z_s' else 0.0 for d in model.body_dofs],
                     np.ones(model.n_wheels)]
    np.testing.assert_allclose(q, expected, atol=1e-12)
    np.testing.assert_allclose(model.corner_deflection(q), 0.0, atol=1e-12)


def test_planar_road_gives_rigid_motion(model):
    if model.params.get('k_tr', 0.0):
        pytest.skip('k_tr > 0: see test_banked_road_with_anti_roll_stiffness')
    G = model.static_road_response()
    for q_rigid, xg in _rigid_motions(model):
        np.testing.assert_allclose(G @ xg, q_rigid, atol=1e-12)
        # and the rigid displacement stores no spring energy
        _, pot = model.mechanical_energy(np.r_[q_rigid, np.zeros(model.n)], xg)
        assert pot == pytest.approx(0.0, abs=1e-15)
        np.testing.assert_allclose(model.K @ q_rigid, model.F_road @ xg, atol=1e-9)


def test_banked_road_with_anti_roll_stiffness():
    # Table 7.5: anti-roll bar 16.5 kN m/rad. A rigidly banked road and car must leave the
    # anti-roll spring, like every other spring, unstretched.
    m = build_model(load_vehicle('ford_territory_table7_1').with_values(k_tr=16500.0))
    for q_rigid, xg in _rigid_motions(m):
        np.testing.assert_allclose(m.static_road_response() @ xg, q_rigid, atol=1e-12)


def test_mechanical_energy_includes_anti_roll_stiffness():
    m = build_model(load_vehicle('ford_territory_table7_1').with_values(k_tr=16500.0))
    q = np.array([0.0, 0.01, 0.0, 0.0])
    _, pot = m.mechanical_energy(np.r_[q, np.zeros(4)])
    assert pot == pytest.approx(0.5 * q @ m.K @ q, rel=1e-12)


def _mirror(model):
    """Left-right mirror: phi -> -phi, left and right wheels swapped."""
    n_b = model.n_body
    S = np.zeros((model.n, model.n))
    for i, d in enumerate(model.body_dofs):
        S[i, i] = -1.0 if d == 'phi' else 1.0
    Sw = np.zeros((model.n_wheels, model.n_wheels))
    for i, (x, y) in enumerate(zip(model.wheel_x, model.wheel_y, strict=True)):
        j = int(np.flatnonzero(np.isclose(model.wheel_x, x) & np.isclose(model.wheel_y, -y))[0])
        Sw[j, i] = 1.0
    S[n_b:, n_b:] = Sw
    return S, Sw


def test_left_right_mirror_symmetry(model):
    S, Sw = _mirror(model)
    np.testing.assert_array_equal(S @ S, np.eye(model.n))
    for mat in (model.M, model.C, model.K):
        np.testing.assert_allclose(S @ mat, mat @ S, rtol=0, atol=1e-9)
    np.testing.assert_allclose(S @ model.F_road, model.F_road @ Sw, atol=0)


def test_mirror_check_detects_asymmetry():
    m = build_model(load_vehicle('suv_table3_2').with_values(k_s=[40e3, 41e3, 46.5e3, 46.5e3]))
    S, _ = _mirror(m)
    assert not np.allclose(S @ m.K, m.K @ S)


def _eigs(model):
    A, _ = model.state_space()
    lam = np.linalg.eigvals(A)
    return lam[lam.imag > 0]


def _assert_subset(sub, full, rtol=1e-9):
    for lam in sub:
        assert np.min(np.abs(full - lam)) <= rtol * abs(lam), lam


def test_pitch_half_car_is_symmetric_part_of_full_car():
    # The pitch half car (half the SUV's m_s and I_yy, one wheel per axle) is the SUV moving
    # symmetrically (z_u1 = z_u2, z_u3 = z_u4, phi = 0): its 4 eigenvalues are among the 7.
    full = build_model(load_vehicle('suv_table3_2'))
    half = build_model(load_vehicle('pitch_half_car_table4_1'))
    _assert_subset(_eigs(half), _eigs(full))


def test_roll_half_car_is_part_of_balanced_full_car():
    # Roll half car: I_xx = 780/2, k_s = mean of Table 3.2. A full car with that k_s at all
    # corners and the CG mid-wheelbase has decoupled bounce, pitch and roll; its
    # bounce/roll motions with front = rear are the roll half car.
    half = build_model(load_vehicle('roll_half_car_table4_1'))
    full = build_model(load_vehicle('suv_table3_2').with_values(
        k_s=[43250.0] * 4, l_f=1.395, l_r=1.395))
    _assert_subset(_eigs(half), _eigs(full))


def test_half_car_subset_check_can_fail():
    half = build_model(load_vehicle('pitch_half_car_table4_1').with_values(I_yy=1800.0))
    full = build_model(load_vehicle('suv_table3_2'))
    with pytest.raises(AssertionError):
        _assert_subset(_eigs(half), _eigs(full))


def test_corner_deflection_shapes(model):
    q = np.zeros((3, 5, model.n))
    assert model.corner_deflection(q).shape == (3, 5, model.n_wheels)
    with pytest.raises(DimensionError):
        model.corner_deflection(np.zeros(model.n + 1))
