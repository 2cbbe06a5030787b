"""Magic Formula tyre (his.tyre) against the documented properties of the MF curves.

References: Pacejka, Tire and Vehicle Dynamics, 2nd ed. (2006), section 4.3.2 (MF 2002
equations 4.E9-4.E78); the coefficient set is the book's 205/60R15 tyre (Appendix 3,
Table A3.1, see src/his/data/tyres/pacejka2006_205_60r15.yaml). The reference values below
are the closed-form consequences of those equations, computed here independently (scipy
root finding, the printed coefficients), not read back from the implementation:

- peak force D = mu F_z with mu = p_D1 + p_D2 dfz (eq 4.E13 / 4.E22);
- peak position: C atan(B x - E(B x - atan B x)) = pi/2 (solved with brentq);
- slope at the origin: K_xk (4.E15) and K_ya (4.E25), |K_ya| largest at F_z = p_Ky2 F_z0;
- pneumatic trail at zero slip t_0 = F_z R_0 q_Dz1 / F_z0 at F_z = F_z0 (4.E40-4.E42);
- combined slip: G_yk(kappa = 0) = 1 and |F_y(alpha, kappa)| < |F_y0(alpha)| (4.E62-4.E63).
"""

import numpy as np
import pytest
from scipy.optimize import brentq

from his.errors import ParameterError
from his.tyre import available_tyres, load_tyre
from his.tyre.magic_formula import MagicFormulaTyre

# Coefficients printed in the data file (Pacejka 2006, Table A3.1, with the book's signs):
# used to compute the reference values independently of the implementation.
FZ0, R0 = 4000.0, 0.313
P = dict(pCx1=1.685, pDx1=1.210, pDx2=-0.037, pEx1=0.344, pEx2=0.095, pEx3=-0.020,
         pKx1=21.51, pKx2=-0.163, pKx3=0.245, pCy1=1.193, pDy1=-0.990, pDy2=0.145,
         pEy1=-1.003, pEy2=-0.537, pKy1=-14.95, pKy2=2.130, qDz1=0.100, qDz2=-0.001)
LOADS = (2000.0, 4000.0, 6000.0, 8000.0)


@pytest.fixture(scope='module')
def tyre():
    return load_tyre()


def _dfz(fz):
    return (fz - FZ0) / FZ0


def _peak_x(B, C, E):
    """x > 0 of the MF peak: B x - E(B x - atan(B x)) = tan(pi / 2C)."""
    target = np.tan(np.pi / (2 * C))
    return brentq(lambda x: B * x - E * (B * x - np.arctan(B * x)) - target, 1e-9, 10.0)


def test_shipped_set_and_source(tyre):
    assert 'pacejka2006_205_60r15' in available_tyres()
    assert 'Pacejka' in tyre.source and tyre.Fz0 == FZ0 and tyre.R0 == R0
    for key, value in P.items():
        assert getattr(tyre, key) == value, key


@pytest.mark.parametrize('fz', LOADS)
def test_lateral_peak_value_and_position(tyre, fz):
    d = _dfz(fz)
    mu = P['pDy1'] + P['pDy2'] * d
    kya = P['pKy1'] * FZ0 * np.sin(2 * np.arctan(fz / (P['pKy2'] * FZ0)))
    C, D = P['pCy1'], mu * fz                           # ISO, book signs: mu_y < 0, D < 0
    B, E = kya / (C * D), P['pEy1'] + P['pEy2'] * d
    assert D < 0 < B
    a_peak = _peak_x(B, C, E)                           # peak at +alpha, F_y = D < 0
    alpha = np.linspace(0.0, 0.5, 50001)
    fy = tyre.fy_pure(fz, alpha)
    assert fy.min() == pytest.approx(D, rel=1e-6)
    assert alpha[np.argmin(fy)] == pytest.approx(a_peak, abs=2e-5)


@pytest.mark.parametrize('fz', LOADS)
def test_longitudinal_peak_value_position_and_stiffness(tyre, fz):
    d = _dfz(fz)
    C, D = P['pCx1'], (P['pDx1'] + P['pDx2'] * d) * fz
    K = fz * (P['pKx1'] + P['pKx2'] * d) * np.exp(P['pKx3'] * d)
    E = P['pEx1'] + P['pEx2'] * d + P['pEx3'] * d * d
    kappa = np.linspace(0.0, 0.6, 60001)
    fx = tyre.fx_pure(fz, kappa)
    assert fx.max() == pytest.approx(D, rel=1e-6)
    assert kappa[np.argmax(fx)] == pytest.approx(_peak_x(K / (C * D), C, E), abs=2e-5)
    assert float(tyre.kappa_peak(fz)) == pytest.approx(_peak_x(K / (C * D), C, E), rel=1e-9)
    h = 1e-7
    assert (tyre.fx_pure(fz, h) - tyre.fx_pure(fz, -h)) / (2 * h) == pytest.approx(K, rel=1e-6)


def test_cornering_stiffness_load_dependence(tyre):
    h = 1e-7
    loads = np.linspace(500.0, 14000.0, 2701)
    slope = (tyre.fy_pure(loads, h) - tyre.fy_pure(loads, -h)) / (2 * h)
    ref = P['pKy1'] * FZ0 * np.sin(2 * np.arctan(loads / (P['pKy2'] * FZ0)))
    np.testing.assert_allclose(slope, ref, rtol=1e-5)
    assert np.all(slope < 0)                            # ISO sign: F_y = K_ya alpha, K_ya < 0
    assert loads[np.argmin(slope)] == pytest.approx(P['pKy2'] * FZ0, abs=5.0)   # 8520 N
    # degressive: the stiffness per unit load falls with load (why load transfer matters)
    assert np.all(np.diff(slope / loads) > 0)


def test_odd_symmetry_and_signs(tyre):
    alpha = np.radians(np.linspace(-15, 15, 61))
    kappa = np.linspace(-0.3, 0.3, 61)
    for fz in LOADS:
        fx, fy, mz = tyre.forces(fz, 0.0, alpha)
        np.testing.assert_allclose(fy, -fy[::-1], atol=1e-9)
        np.testing.assert_allclose(mz, -mz[::-1], atol=1e-9)
        assert np.all(fy[alpha > 0] < 0)                # ISO: alpha > 0 pushes right
        small = (alpha > 0) & (alpha < np.radians(3))
        assert np.all(mz[small] > 0)                    # aligning
        fxk = tyre.fx_pure(fz, kappa)
        np.testing.assert_allclose(fxk, -fxk[::-1], atol=1e-9)
        # combined: mirrored slip angle mirrors F_y and M_z, keeps F_x
        a, b = tyre.forces(fz, 0.05, alpha), tyre.forces(fz, 0.05, -alpha)
        np.testing.assert_allclose(a[0], b[0], atol=1e-9)
        np.testing.assert_allclose(a[1], -b[1], atol=1e-9)
        np.testing.assert_allclose(a[2], -b[2], atol=1e-9)


def test_pneumatic_trail_at_zero_slip(tyre):
    a = 1e-6
    _, fy, mz = tyre.forces(FZ0, 0.0, a)
    trail = R0 * P['qDz1']                              # F_z = F_z0: dfz = 0
    assert -mz / fy == pytest.approx(trail, rel=1e-6)


def test_combined_slip_reduction(tyre):
    alpha = np.radians([1.0, 3.0, 6.0, 10.0])
    for fz in LOADS:
        fy0 = tyre.fy_pure(fz, alpha)
        np.testing.assert_allclose(tyre.forces(fz, 0.0, alpha)[1], fy0, rtol=1e-12)
        prev = np.abs(fy0)
        for kappa in (0.02, 0.05, 0.1, 0.2):
            fx, fy, _ = tyre.forces(fz, kappa, alpha)
            assert np.all(np.abs(fy) < prev)            # more slip, less side force
            prev = np.abs(fy)
            assert np.all(fx < tyre.fx_pure(fz, kappa))  # side slip reduces F_x too
            # the resultant stays inside the friction circle of the larger peak coefficient
            # (the MF weighting functions are not an exact friction ellipse)
            assert np.all(np.hypot(fx, fy) < max(tyre.friction(fz)) * fz)


def test_slip_inversion_round_trip_and_saturation(tyre):
    for fz in LOADS:
        d = (P['pDx1'] + P['pDx2'] * _dfz(fz)) * fz
        target = np.linspace(-0.99, 0.99, 41) * d
        k = tyre.kappa_for_fx(fz, target)
        np.testing.assert_allclose(tyre.fx_pure(fz, k), target, atol=1e-6 * d)
        assert np.all(np.abs(k) <= tyre.kappa_peak(fz) + 1e-12)
        ks = tyre.kappa_for_fx(fz, np.array([-3 * d, 3 * d]))
        np.testing.assert_allclose(np.abs(ks), tyre.kappa_peak(fz), rtol=1e-9)


def test_no_load_no_force(tyre):
    for fz in (0.0, -500.0):
        out = tyre.forces(fz, 0.1, 0.1)
        assert all(float(v) == 0.0 for v in out)
        assert float(tyre.kappa_for_fx(fz, -1000.0)) == 0.0


def test_bad_sets_rejected(tmp_path):
    with pytest.raises(ParameterError, match='not found'):
        load_tyre('no_such_tyre')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: x\nconvention: sae\ncoefficients: {Fz0: 1}\n')
    with pytest.raises(ParameterError, match='convention'):
        load_tyre(bad)
    with pytest.raises(ParameterError, match='missing coefficient'):
        MagicFormulaTyre('x', '', {'Fz0': 4000.0})
    good = load_tyre()
    with pytest.raises(ParameterError, match='mu_scale'):
        MagicFormulaTyre('x', '', dict(good.coeffs), mu_scale=0.0)
