"""Switched H-infinity state feedback with a common Lyapunov function (Ch 5, eq 5.1)."""

import numpy as np
import pytest

from his.control.design import default_gains_path, design_gains
from his.control.gains import CONTROL_MODES, load_gains
from his.control.roll_hinf import sweep_hinf_norm
from his.control.switched import (
    certify,
    performance_output,
    plant_matrices,
    simplex_grid,
)
from his.hydraulics import ActiveHIS, sign_pattern
from his.models import build_model
from his.params import load_vehicle

AREA = ActiveHIS().area


@pytest.fixture(scope='module')
def fresh(vehicle):
    """A fresh active_his design (Clarabel), ~10 s."""
    return design_gains(vehicle, 'active_his')


def test_simplex_grid_sums_to_one():
    g = simplex_grid(4, 4)
    assert g.shape == (35, 4)
    np.testing.assert_allclose(g.sum(axis=1), 1.0)
    assert np.all(g >= 0)


def test_active_his_input_is_area_times_pattern(model):
    A, B, _ = plant_matrices(model, 'active_his', AREA)
    _, Bf, _ = plant_matrices(model, 'full_active', AREA)
    for mode in CONTROL_MODES:
        np.testing.assert_allclose(B[mode][:, 0], Bf[mode] @ (AREA * sign_pattern(mode)))


def _independent_certificate(gains, model, steps=4):
    """P > 0 and A_cl^T P + P A_cl < 0 for every blend and valve configuration, from the
    saved file and matrices rebuilt here (u = -K x convention of the gains file)."""
    P = gains.P
    A, Bs, _ = plant_matrices(model, gains.architecture, AREA)
    configs = CONTROL_MODES if gains.architecture == 'active_his' else CONTROL_MODES[:1]
    worst = -np.inf
    for eta in simplex_grid(4, steps):
        K = gains.blend(eta)
        for j in configs:
            Acl = A - Bs[j] @ K
            worst = max(worst, np.max(np.linalg.eigvalsh(Acl.T @ P + P @ Acl)))
    return np.min(np.linalg.eigvalsh(P)), worst


@pytest.mark.parametrize('arch', ['active_his', 'full_active'])
def test_shipped_gains_carry_a_valid_common_lyapunov_certificate(vehicle, model, arch):
    gains = load_gains(default_gains_path(arch), vehicle, architecture=arch)
    assert set(gains.modes) == set(CONTROL_MODES)
    min_p, worst = _independent_certificate(gains, model)
    assert min_p > 0
    assert worst < 0


def test_fresh_design_certificate_and_blends_are_stable(fresh, model):
    gains, design, cert = fresh
    assert cert['ok'] and cert['n_cases'] == 35 * 4
    min_p, worst = _independent_certificate(gains, model, steps=5)
    assert min_p > 0 and worst < 0
    # a random blend in a random configuration, off the grid: still Hurwitz
    rng = np.random.default_rng(5)
    A, Bs, _ = plant_matrices(model, 'active_his', AREA)
    for _ in range(20):
        eta = rng.dirichlet(np.ones(4))
        j = CONTROL_MODES[rng.integers(4)]
        assert np.max(np.linalg.eigvals(A - Bs[j] @ gains.blend(eta)).real) < 0


def test_gamma_bounds_each_mode_closed_loop_norm(fresh, model):
    # bounded-real lemma: the achieved H-inf norm of mode i's loop is below its gamma_i
    _, design, _ = fresh
    w = design.weights
    for mode in CONTROL_MODES:
        C, D, Dw = performance_output(model, mode, design.A, design.B[mode], design.Bw, w)
        Acl = design.A + design.B[mode] @ design.K[mode]
        peak, _ = sweep_hinf_norm(Acl, design.Bw * w.road_ref, C + D @ design.K[mode], Dw,
                                  np.logspace(-1, 3, 300))
        assert peak <= design.gamma[mode] * (1 + 1e-4)


def test_closed_loop_stays_stable_with_the_servo_dynamics(fresh, model):
    # the design model omits eq 7.15; the pole-radius LMI keeps the loop slower than it
    from his.hydraulics.pressure_unit import state_space_from_tf
    gains, design, _ = fresh
    Ap, Bp, Cp, _ = state_space_from_tf()
    A = design.A
    for mode in CONTROL_MODES:
        Bu = design.B[mode]
        K = -gains.K[mode]           # u = K_design x feeds the servo command
        top = np.hstack([A, Bu @ Cp])
        bot = np.hstack([Bp @ K, Ap])
        assert np.max(np.linalg.eigvals(np.vstack([top, bot])).real) < 0


def test_certify_detects_a_broken_certificate(fresh):
    _, design, _ = fresh
    import copy
    bad = copy.copy(design)
    bad.K = {m: k * 0 for m, k in design.K.items()}
    bad.K['roll'] = design.K['roll'] - 1e9 * np.ones_like(design.K['roll'])
    assert not certify(bad)['ok']


def test_unknown_solver_and_model_are_rejected(model):
    from his.control.switched import design_switched
    from his.errors import ParameterError
    with pytest.raises(ParameterError, match='MOSEK'):
        design_switched(model, solver='MOSEK')
    with pytest.raises(ParameterError, match='7-DOF'):
        design_switched(build_model(load_vehicle('roll_half_car_table4_1')))
    with pytest.raises(ParameterError, match='quarter'):
        plant_matrices(model, 'quarter', AREA)
