"""The deflection-bounded switched design of ``his.control.studies`` (thesis Ch 5).

Thesis Ch 5: the active suspension "generates less or similar suspension deflections
compared to the passive suspension because the constraint on the suspension deflection
limitation has been considered in the controller design process".
:func:`deflection_bounded_design` keeps the H-infinity optimum of every mode (within
``slack``) and minimises the energy-to-peak bound ``t = max_j C_s,j Y C_s,j^T`` of the
strut deflections. Checked here against the theory it rests on, independently of the solver:
from rest, ``V = x^T P x < g_max ||w||^2`` for any switching of eta (bounded-real lemma,
convex in the blend), so ``|s_j(T)|^2 <= g_max ||w||^2 t`` for every T; for a fixed blend
the exact energy-to-peak gain comes from the controllability Gramian.
"""

import numpy as np
import pytest

from his.road.profiles import BumpRoad

SLACK = 1e-3


@pytest.fixture(scope='module')
def bounded(vehicle):
    from his.control.studies import deflection_bounded_design
    return deflection_bounded_design(vehicle, 'full_active', slack=SLACK)


def _bump(model):
    return BumpRoad(model.wheel_x, model.wheel_y, height=0.05, width=3.0, speed=20 / 3.6,
                    start=0.2)


def test_design_keeps_the_optimum_and_the_common_certificate(bounded):
    gains, info = bounded
    for mode, g in info['gamma'].items():
        assert g <= (1 + SLACK) * info['gamma_opt'][mode] + 1e-9, mode
        assert gains.gamma[mode] == g
    cert = info['certificate']
    assert cert['ok'] and cert['min_eig_P'] > 0 and cert['max_eig_lyap'] < 0
    # the second stage lowered the deflection bound of the stage-1 optimum
    assert info['bound'] < 0.9 * info['bound_opt']
    assert gains.architecture == 'full_active' and gains.u_max.shape == (4,)


def test_exact_energy_to_peak_deflection_gain_is_below_the_bound_and_lowered(model,
                                                                             bounded):
    """Independent of the LMI: for a fixed blend eta the energy-to-peak gain of s_j is
    exactly sup |s_j(T)|^2 / ||w||^2 = C_s,j W_c C_s,j^T, W_c the controllability Gramian of
    (A_cl, B_w) (A_cl W_c + W_c A_cl^T + B_w B_w^T = 0). It must lie below the design bound
    g_max t, and below that of the stage-1 optimum and of the passive car for the vertices and
    the centre of the simplex (nominal linear 7-DOF design model)."""
    from scipy.linalg import solve_continuous_lyapunov

    from his.control.switched import plant_matrices
    from his.hydraulics.suspensions import ActiveHIS
    gains, info = bounded
    A, B, Bw = plant_matrices(model, 'full_active', ActiveHIS().area)
    B, Bws = B['bounce'], Bw * 0.01        # SwitchedWeights.road_ref: w = z_g / 0.01 m
    n, nb = model.n, model.n_body
    Cs = np.zeros((4, 2 * n))
    Cs[:, :nb], Cs[:, nb:n] = model.L.T, -np.eye(4)
    modes = ('bounce', 'pitch', 'roll', 'articulation')

    def gain(Acl):
        Wc = solve_continuous_lyapunov(Acl, -Bws @ Bws.T)
        return max(float(Cs[j] @ Wc @ Cs[j]) for j in range(4))
    g_max = max(info['gamma'].values())
    passive = gain(A)
    for eta in [*np.eye(4), np.full(4, 0.25)]:
        K = sum(e * gains.K[m] for e, m in zip(eta, modes, strict=True))
        K1 = sum(e * info['K_opt'][m] for e, m in zip(eta, modes, strict=True))
        e2p, e2p_opt = gain(A - B @ K), gain(A - B @ K1)         # file sign: u = -K x
        assert e2p <= g_max * info['bound'], eta
        assert e2p < 0.9 * e2p_opt and e2p < 0.9 * passive, (eta, e2p, e2p_opt, passive)


def test_bump_deflection_is_no_larger_than_passive(model, bounded):
    """The Ch 5 claims on the bump with the servo (eq 7.15) at the rated flow in the loop
    (``bump_study``): lower peak heave and pitch accelerations and tyre load, deflection no
    larger than passive."""
    from his.control.studies import bump_study
    r = bump_study(model, {'full_active': bounded[0]}, _bump(model), duration=1.6, dt=2e-3)
    ps, fa = r['passive'], r['full_active']
    for key in ('heave_acc', 'pitch_acc', 'tyre_load', 'deflection'):
        assert fa[key] < ps[key], key
