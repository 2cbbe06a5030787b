"""Beyond the thesis (its future work #4): all seven mode ratios of the full car.

The four deflections alone cannot give the full-car MEM: the 7-DOF state has 14 numbers,
the deflections and their rates 8, and the tyre deflections (the wheel-mode potential
energy) and absolute velocities (the MEM's kinetic energy, eq 3.12) leave no trace in them
(docs/nn.md). The issue allows the wheel-hub accelerations ``a_u`` (SuspensionMeasurement
``hub_accel``), and with them the state is observable, model-based and without a road
model:

- tyre deflections from each wheel's equation of motion ``M_u a_u = -K_t (z_u - z_g)
  + K_s s + C_s s_dot`` (7-DOF model, eq 3.6; no tyre damping):
  ``delta = K_t^-1 (K_s s + C_s s_dot - M_u a_u)``;
- displacements relative to the road-imposed static equilibrium (the MEM's ``X~``,
  docs/mem.md "Ground input"): the elastic forces are ``K q - F_road x_g = D^T K_s s
  + F_road delta`` (``K = D^T K_s D + F_road E`` exactly, checked), so
  ``q~ = K^-1 (D^T K_s s + F_road delta)``;
- absolute wheel velocities ``v_u`` from the hub accelerations by a leaky trapezoidal
  integrator (:class:`HubVelocity`, time constant ``hub_tau`` = 3 s: cut-off 0.053 Hz,
  phase lead 2.3 deg at 1.3 Hz; an accelerometer bias b gives a velocity error b tau),
  and the body velocities from the corner velocities ``L^T q_b' = s_dot + v_u`` (least
  squares, 4 corners, 3 body coordinates).

So ``X^ = G zeta`` with ``zeta = [s, s_dot, a_u, v_u]`` (16) and a fixed (14, 16) matrix
``G``; with exact rates and velocities the MEM of ``X^`` is the MEM of the true state
(unit test). Every mode energy (eqs 3.12-3.13) is then a quadratic form of ``zeta``
(``A`` potential, ``B`` kinetic, (7, 16, 16)). Network inputs (14, scale-free):
``[e_i / E, (e_k,i - e_p,i) / E]``; one hidden layer of 45 tanh units (the plane networks'
architecture) regresses the seven MEM ratios ``eta_i`` (eq 3.16; output clipped at 0 and
renormalised). The network absorbs the rate estimator's and the integrator's response.
Rates: the causal Savitzky-Golay estimator with 11 samples, order 3 (1 kHz: 0.3 % gain
error at the 14 Hz wheel modes, where the plane models' 25-sample quadratic over-reads by
31 %).

Data and excitation design: :mod:`his.nn.fullcar_data`.
"""

import hashlib
from pathlib import Path

import numpy as np
from scipy.signal import lfilter

from his.errors import DimensionError, ParameterError
from his.mem import MotionModeEnergy
from his.mem.modes import MODE_NAMES
from his.models import build_model
from his.nn.features import make_rate_filter
from his.nn.modelfile import ModelFileError, read_npz, write_npz
from his.nn.network import PlaneNetwork

MODES = MODE_NAMES
FORMAT = 'his-nn-full-car'
VERSION = 2
DEFAULT_FULLCAR_MODEL = (Path(__file__).resolve().parent.parent / 'data' / 'nn'
                         / 'mode_ratio_fullcar_suv.npz')
#: Rate estimator of the full-car features (see the module docstring).
FULLCAR_RATES = {'kind': 'savgol', 'window': 11, 'order': 3}
DEFAULT_HUB_TAU_S = 3.0
#: Training settings of the shipped file.
FULLCAR_DEFAULTS = {'segments': 192, 'duration_s': 4.0, 'dt_s': 1e-3, 'epochs': 150,
                    'samples': 150_000, 'hub_tau_s': DEFAULT_HUB_TAU_S,
                    'rate_filter': dict(FULLCAR_RATES)}



class HubVelocity:
    """Wheel velocities from hub accelerations: leaky trapezoidal integration.

    ``v_k = lam v_(k-1) + dt / 2 (a_k + a_(k-1))``, ``lam = exp(-dt / tau)``: the integral
    ``1 / s`` high-passed by ``tau s / (1 + tau s)`` (cut-off ``1 / (2 pi tau)``); starts at
    rest (v = 0, previous acceleration = 0).

    Parameters
    ----------
    tau : float
        Time constant (s), > 0.
    n : int
        Channels.
    """

    def __init__(self, tau=DEFAULT_HUB_TAU_S, n=4):
        if not (np.isfinite(tau) and tau > 0):
            raise ParameterError(f'hub velocity tau must be > 0 s, got {tau!r}')
        self.tau, self.n = float(tau), int(n)
        self.reset()

    def reset(self):
        self.v = np.zeros(self.n)
        self.a_prev = np.zeros(self.n)

    def step(self, a, dt):
        """Velocity (n,) (m/s) after acceleration sample a (n,) (m/s^2), dt (s) later."""
        a = np.asarray(a, dtype=float)
        self.v = np.exp(-dt / self.tau) * self.v + 0.5 * dt * (a + self.a_prev)
        self.a_prev = a.copy()
        return self.v.copy()

    def filter(self, a, dt):
        """Batch form on a uniform record a (N, n); equals repeated :meth:`step`."""
        lam = np.exp(-dt / self.tau)
        return lfilter([0.5 * dt, 0.5 * dt], [1.0, -lam], np.asarray(a, dtype=float), axis=0)


def _check_structure(model):
    """The observer needs ``K = D^T K_s D + F_road E``, ``C = D^T C_s D`` (eq 3.6)."""
    n, nb = model.n, model.n_body
    D = np.hstack([model.L.T, -np.eye(model.n_wheels)])
    E = np.zeros((model.n_wheels, n))
    E[:, nb:] = np.eye(model.n_wheels)
    scale = np.abs(model.K).max()
    if (np.abs(model.K - D.T @ model.K_s @ D - model.F_road @ E).max() > 1e-9 * scale
            or np.abs(model.C - D.T @ model.C_s @ D).max() > 1e-9 * np.abs(model.C).max()):
        raise ParameterError(f'{model.params.name}: the full-car observer needs corner springs '
                             f'and dampers only (no anti-roll or tyre damping terms)')
    return D


class FullCarFeatures:
    """State reconstruction ``X^ = G zeta`` and the seven mode-energy quadratic forms.

    Parameters
    ----------
    vehicle : VehicleParams
        Full-car set.

    Attributes
    ----------
    G : ndarray, shape (14, 16)
        ``X^ = [q~, q_dot] = G [s, s_dot, a_u, v_u]``.
    A, B : ndarray, shape (7, 16, 16)
        Potential and kinetic energy of mode ``MODES[i]``: ``zeta^T A_i zeta`` (J).
    """

    def __init__(self, vehicle):
        if vehicle.layout != 'full_car':
            raise ParameterError(f'the full-car classifier needs a full_car set, got '
                                 f'{vehicle.layout}')
        self.model = m = build_model(vehicle)
        self.mem = MotionModeEnergy(m)
        self.D = _check_structure(m)
        n, nb, nw = m.n, m.n_body, m.n_wheels
        kt_inv = np.linalg.inv(m.K_t)
        # delta = Kt^-1 (Ks s + Cs s_dot - Mu a_u); q~ = K^-1 (D^T Ks s + F_road delta)
        d_of = np.hstack([kt_inv @ m.K_s, kt_inv @ m.C_s, -kt_inv @ m.M_u, np.zeros((nw, nw))])
        f_of = np.hstack([self.D.T @ m.K_s, np.zeros((n, 3 * nw))]) + m.F_road @ d_of
        G = np.zeros((2 * n, 4 * nw))
        G[:n] = np.linalg.solve(m.K, f_of)
        # body velocities: L^T q_b' = s_dot + v_u (least squares); wheel velocities v_u
        lt_pinv = np.linalg.pinv(m.L.T)
        G[n:n + nb, nw:2 * nw] = lt_pinv
        G[n:n + nb, 3 * nw:] = lt_pinv
        G[n + nb:, 3 * nw:] = np.eye(nw)
        self.G = G
        modes = self.mem.modes
        v = modes.eigenvectors()
        basis = np.empty((2 * n, 2 * n))
        basis[:, 0::2], basis[:, 1::2] = v.real, v.imag
        P = np.linalg.inv(basis)
        self.A, self.B = np.zeros((7, 4 * nw, 4 * nw)), np.zeros((7, 4 * nw, 4 * nw))
        for i, name in enumerate(MODES):
            c = modes.column_of(name)
            Gi = basis[:, 2 * c:2 * c + 2] @ P[2 * c:2 * c + 2] @ G     # mode i's part of X^
            self.A[i] = 0.5 * Gi[:n].T @ m.K @ Gi[:n]
            self.B[i] = 0.5 * Gi[n:].T @ m.M @ Gi[n:]

    def state(self, zeta):
        """Reconstructed states ``X^`` (N, 14) of ``zeta`` (N, 16)."""
        return _as_zeta(zeta) @ self.G.T


def _as_zeta(zeta):
    z = np.atleast_2d(np.asarray(zeta, dtype=float))
    if z.ndim != 2 or z.shape[1] != 16:
        raise DimensionError(f'full-car inputs zeta = [s, s_dot, a_u, v_u] must have shape '
                             f'(N, 16), got {np.shape(zeta)}')
    return z


def fullcar_energies(zeta, A, B):
    """Potential and kinetic mode energies (N, 7) each (J) of ``zeta`` (N, 16)."""
    z = _as_zeta(zeta)
    return (np.einsum('ni,kij,nj->nk', z, A, z), np.einsum('ni,kij,nj->nk', z, B, z))


def fullcar_inputs(zeta, A, B):
    """Network inputs (N, 14): ``[e_i / E, (e_k,i - e_p,i) / E]``; zeros where E = 0."""
    return _inputs_of(*fullcar_energies(zeta, A, B))


def _inputs_of(pot, kin):
    """:func:`fullcar_inputs` from the potential and kinetic mode energies (N, 7) each."""
    tot = (pot + kin).sum(axis=1, keepdims=True)
    inv = np.where(tot > 0, 1.0 / np.where(tot > 0, tot, 1.0), 0.0)
    return np.hstack([(pot + kin) * inv, (kin - pot) * inv])


def feature_ratios(zeta, A, B):
    """MEM ratios (N, 7) of the reconstructed state alone (no network)."""
    return fullcar_inputs(zeta, A, B)[:, :7]


def predict(net, x):
    """Seven ratios (N, 7) from inputs x: outputs clipped at 0, renormalised (1/7 if all 0)."""
    y = np.clip(net.forward(x), 0.0, None)
    tot = y.sum(axis=1, keepdims=True)
    return np.where(tot > 0, y / np.where(tot > 0, tot, 1.0), 1.0 / y.shape[1])


def _digest(arrays):
    h = hashlib.sha256()
    for k in sorted(arrays):
        h.update(k.encode())
        h.update(np.ascontiguousarray(arrays[k], dtype=float).tobytes())
    return h.hexdigest()


def save_fullcar(path, meta, net, A, B, G):
    """Write a full-car model file (``.npz``, JSON meta with the arrays' SHA-256)."""
    arrays = dict(net.arrays('net.'), A=A, B=B, G=G)
    return write_npz(path, dict(meta, sha256=_digest(arrays)), arrays)


def load_fullcar(path=None, vehicle=None):
    """Read and check a full-car model file; returns ``(meta, net, A, B, G)``.

    Raises :class:`his.nn.modelfile.ModelFileError` for an unreadable file, another format
    or version, a checksum mismatch, inconsistent shapes or another vehicle.
    """
    path = Path(DEFAULT_FULLCAR_MODEL if path is None else path)
    meta, data = read_npz(path, 'full-car model', FORMAT, VERSION, _digest, vehicle,
                          'retrain it with `his nn train --full-car`')
    try:
        net = PlaneNetwork.from_arrays(data, 'net.')
        A, B, G = data['A'], data['B'], data['G']
    except KeyError as exc:
        raise ModelFileError(f'{path}: missing array {exc}') from None
    if (A.shape != (7, 16, 16) or B.shape != A.shape or G.shape != (14, 16)
            or net.w_hidden.shape[1] != 14 or net.w_out.shape[0] != 7):
        raise ModelFileError(f'{path}: arrays have inconsistent shapes')
    return meta, net, A, B, G


class FullCarClassifier:
    """Seven mode ratios from deflections and hub accelerations (batch, uniform records).

    Parameters
    ----------
    path : str or Path, optional
        Model file (default: the shipped one).
    vehicle : VehicleParams, optional
        Checked against the file's vehicle digest.
    """

    def __init__(self, path=None, vehicle=None):
        self.meta, self.net, self.A, self.B, self.G = load_fullcar(path, vehicle)

    def zeta(self, deflection, hub_accel, dt):
        """``[s, s_dot, a_u, v_u]`` (N, 16) of records deflection, hub_accel (N, 4)."""
        s, a = np.asarray(deflection, dtype=float), np.asarray(hub_accel, dtype=float)
        if s.ndim != 2 or s.shape[1] != 4 or a.shape != s.shape:
            raise DimensionError(f'deflection and hub_accel must both have shape (N, 4), got '
                                 f'{s.shape} and {a.shape}')
        sd = make_rate_filter(self.meta['rate_filter'], 4).filter(s, dt)
        vu = HubVelocity(self.meta['hub_tau_s'], 4).filter(a, dt)
        return np.hstack([s, sd, a, vu])

    def ratios_of(self, zeta):
        """Seven ratios (N, 7), ``MODES`` order, of inputs zeta (N, 16)."""
        return predict(self.net, fullcar_inputs(zeta, self.A, self.B))

    def estimate(self, deflection, hub_accel, dt):
        """Seven ratios (N, 7) of uniformly sampled records (m, m/s^2; dt in s)."""
        return self.ratios_of(self.zeta(deflection, hub_accel, dt))


class FullCarStreamingEstimator:
    """Sample-by-sample form of :class:`FullCarClassifier` (the nn_node's full-car output).

    Each sample steps the causal Savitzky-Golay rate estimator of the deflections and the
    hub-velocity integrator, then applies the quadratic forms and the network to
    ``zeta = [s, s_dot, a_u, v_u]``; on a uniformly sampled record it equals the batch
    :meth:`FullCarClassifier.estimate` (tested). Stamps may be jittered: the rate fit uses
    them (:class:`his.nn.features.SavGolRate`), the integrator the actual interval.

    The reconstruction needs all eight channels. A sample with any deflection or hub
    acceleration invalid or non-finite holds the last ratios (1/7 each before any), gets
    confidence 0, and restarts both filters: the next estimate starts from the backward
    difference and from a wheel velocity of 0, like the first one.

    Confidence in [0, 1]: ``1 - 0.5 sum_i |r_i - f_i|``, the agreement between the network's
    ratios r and the MEM ratios f of the reconstructed state alone (the network only
    corrects the filters' dynamics, so a large difference means inputs unlike the training
    data), times 0 until the rate window is full. The integrator starts at rest, so after a
    start or restart in motion the wheel velocities are off by the initial velocity, which
    decays with ``hub_tau_s`` (3 s) - not visible in the confidence.
    """

    def __init__(self, clf):
        self.clf = clf
        self.rates = make_rate_filter(clf.meta['rate_filter'], 4)
        self.hub = HubVelocity(clf.meta['hub_tau_s'], 4)
        self.window = getattr(self.rates, 'window', 1)
        self.ratios = np.full(7, 1.0 / 7.0)
        self.feature_ratios = np.full(7, 1.0 / 7.0)    # held with the ratios: never NaN
        self.t_prev = None
        self.n_run = 0                  # samples since the last (re)start

    def _restart(self):
        self.rates.reset()
        self.hub.reset()
        self.t_prev = None
        self.n_run = 0

    def step(self, t, deflection, hub_accel, deflection_valid, hub_accel_valid):
        """One sample: time t (s), deflections (4,) (m), hub accelerations (4,) (m/s^2, + up)
        and their validity flags (4,) each.

        Returns
        -------
        dict with ``ratios`` (7,) (-, MODES order, sums to 1), ``feature_ratios`` (7,) (MEM
        of the reconstructed state alone), ``energy`` (J, total of the reconstructed state),
        ``confidence`` in [0, 1], ``held`` (bool: the ratios are the last good ones).
        """
        s = np.asarray(deflection, dtype=float)
        a = np.asarray(hub_accel, dtype=float)
        if s.shape != (4,) or a.shape != (4,):
            raise DimensionError(f'deflection and hub_accel must have shape (4,), got '
                                 f'{s.shape} and {a.shape}')
        ok = (bool(np.all(deflection_valid)) and bool(np.all(hub_accel_valid))
              and bool(np.isfinite(s).all()) and bool(np.isfinite(a).all()))
        if not ok:
            self._restart()
            return {'ratios': self.ratios.copy(), 'feature_ratios': self.feature_ratios.copy(),
                    'energy': 0.0, 'confidence': 0.0, 'held': True}
        dt = 0.0 if self.t_prev is None else t - self.t_prev
        if self.t_prev is not None and not dt > 0:
            self._restart()                # stamps not increasing: start again here
            dt = 0.0
        self.t_prev = t
        sd = self.rates.step(s, dt)
        vu = self.hub.step(a, dt)
        self.n_run += 1
        zeta = np.concatenate([s, sd, a, vu])[None, :]
        pot, kin = fullcar_energies(zeta, self.clf.A, self.clf.B)
        x = _inputs_of(pot, kin)
        self.ratios = predict(self.clf.net, x)[0]
        feat = x[0, :7]
        self.feature_ratios = feat.copy()
        conf = 0.0
        if self.n_run >= self.window and feat.sum() > 0:
            conf = min(max(1.0 - 0.5 * float(np.abs(self.ratios - feat).sum()), 0.0), 1.0)
        return {'ratios': self.ratios.copy(), 'feature_ratios': feat.copy(),
                'energy': float((pot + kin).sum()), 'confidence': conf, 'held': False}
