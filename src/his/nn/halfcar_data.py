"""Training and test data of the plane networks from the 4-DOF half cars (thesis section 4.5).

Figure 4.4: excite a half-car model, record its suspension deflections (the network input,
after :mod:`his.nn.features`) and compute the MEM ratio of its state and road input
(the target). Excitation design (how the ratio is made to land in every class):

Each segment (``duration`` s at ``dt``) drives the model with two independent band-limited
random signals ``w_b(t)``, ``w_o(t)`` (white noise through a 2nd-order Butterworth low-pass
with a cut-off drawn log-uniformly in [0.2, 4] Hz, unit RMS), mixed at an angle ``psi``:

- through the road, ``z_g = A_r (cos psi w_b p_b + sin psi w_o p_o)``, with ``p_b``, ``p_o``
  the corner patterns (``Re L^T phi``) of the body bounce and the other body mode, or
- through body loads (the inertial loads of braking, cornering, ...), a vertical force and a
  pitch/roll moment on the sprung mass ``A_f (cos psi w_b, sin psi w_o)`` scaled by the
  mode stiffnesses,

plus, on half of the segments, a small broadband road noise (cut-off 25 Hz) that puts energy
in the wheel modes. ``psi`` is drawn so the pure-bounce and pure-other ends are reached:
``psi = pi/2 * u`` with ``u`` uniform, but pushed to exactly 0 or pi/2 on 10 % of segments
each. The MEM ratio ``e_other / (e_other + e_bounce)`` then sweeps [0, 1] continuously; the
training set is either every ratio, equal counts in equal ratio bins (:func:`ratio_balanced`,
for the interpolated targets, default), or the samples within ``half_width`` of each class
value, every class filled to the same count by sampling without replacement
(:func:`class_balanced`, the thesis's class targets). The first
``settle`` seconds of every segment (filter and excitation start-up) are discarded.
Linear models: the ratio and the features are amplitude-free, so A_r = 0.01 m.
"""

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm
from scipy.signal import butter, sosfilt

from his.nn.features import OTHER_MODE, RateFilter, make_rate_filter, plane_ratio


@dataclass
class PlaneData:
    """Samples of one plane: deflections s (N, 2) (m), rates s_dot (N, 2) (m/s, filtered),
    inputs x (N, 3), feature energy total (N,) (J), MEM ratio (N,) (-), the real
    coefficients of the two body modes in the true state, coef (N, 4)
    (:meth:`PlaneFeatures.body_coefficients`), and the estimated second derivatives
    s_ddot (N, 2) (m/s^2; shape (N, 0) when not requested)."""

    s: np.ndarray
    s_dot: np.ndarray
    x: np.ndarray
    total: np.ndarray
    ratio: np.ndarray
    coef: np.ndarray
    s_ddot: np.ndarray

    @property
    def z(self):
        """``[s, s_dot]`` (N, 4) or ``[s, s_dot, s_ddot]`` (N, 6)."""
        return np.hstack([self.s, self.s_dot, self.s_ddot])

    def take(self, idx):
        return PlaneData(*(getattr(self, f)[idx] for f in self.__dataclass_fields__))

    def __len__(self):
        return len(self.ratio)


def _discrete(model, dt):
    """ZOH discretisation of X' = A X + B u with u = [z_g (n_w), body loads (n_b)]."""
    a, b_road = model.state_space()
    n, nb = model.n, model.n_body
    b_load = np.zeros((2 * n, nb))
    b_load[n:n + nb] = np.linalg.inv(model.M)[:nb, :nb]
    b = np.hstack([b_road, b_load])
    m = a.shape[0]
    big = np.zeros((m + b.shape[1], m + b.shape[1]))
    big[:m, :m], big[:m, m:] = a * dt, b * dt
    e = expm(big)
    return e[:m, :m], e[:m, m:]


def bandlimited_noise(rng, n_seg, n_t, dt, f_lo, f_hi):
    out = np.empty((n_seg, n_t))
    for k in range(n_seg):
        fc = np.exp(rng.uniform(np.log(f_lo), np.log(f_hi)))
        sos = butter(2, min(fc, 0.45 / dt), fs=1.0 / dt, output='sos')
        pad = int(2.0 / (fc * dt))
        w = sosfilt(sos, rng.standard_normal(n_t + pad))[pad:]
        out[k] = w / (np.std(w) + 1e-12)
    return out


def simulate_plane(features, rng, n_segments=64, duration=4.0, dt=1e-3, settle=0.5,
                   rate_tau=None, exact_rates=False, wheel_noise=0.0, road_share=0.0,
                   road_band=(1.0, 4.0), load_band=(0.2, 4.0), rate_filter=None,
                   derivatives=None, noise_m=0.0):
    """Simulate random excitation segments of one plane model (see module docstring).

    The rates are those of the estimator the node runs: ``rate_filter`` (a model file's
    ``rate_filter`` spec, :func:`his.nn.features.make_rate_filter`), else the low-pass of
    time constant ``rate_tau`` (default 5 ms), each segment filtered from its start (the
    ``settle`` part covers the estimator's start-up). ``derivatives=2`` also estimates the
    second derivatives with the same (Savitzky-Golay) fit; default: the features' own
    (:attr:`PlaneFeatures.derivatives`). ``noise_m`` > 0 adds white measurement noise of
    that RMS (m) to the deflections before the rates are estimated (drawn after every other
    random number, so ``noise_m = 0`` leaves the data unchanged).

    Returns
    -------
    PlaneData
        All kept samples of all segments (``n_segments * (duration - settle) / dt``).
    """
    model = features.model
    n, nb, nw = model.n, model.n_body, model.n_wheels
    Ad, Bd = _discrete(model, dt)
    n_t = int(round(duration / dt))
    modes = features.mem.modes
    shapes = features.psi
    p_b = np.real(model.L.T @ shapes[:nb, 0])
    p_o = np.real(model.L.T @ shapes[:nb, 1])
    p_b, p_o = p_b / np.abs(p_b).max(), p_o / np.abs(p_o).max()
    # body-load scales: about 1 cm / 1 cm-at-the-corner of static deflection per unit signal
    k_body = np.diag(model.K[:nb, :nb]) * np.array([0.01] + [0.01 / max(1e-3, np.abs(
        model.L[1]).max())] * (nb - 1))
    del modes
    u = rng.uniform(size=n_segments)
    psi = 0.5 * np.pi * u
    pick = rng.uniform(size=n_segments)
    psi[pick < 0.1] = 0.0
    psi[pick > 0.9] = 0.5 * np.pi
    via_road = rng.uniform(size=n_segments) < road_share
    wb = bandlimited_noise(rng, n_segments, n_t, dt, *load_band)
    wo = bandlimited_noise(rng, n_segments, n_t, dt, *load_band)
    rb = bandlimited_noise(rng, n_segments, n_t, dt, *road_band)
    ro = bandlimited_noise(rng, n_segments, n_t, dt, *road_band)
    noisy = rng.uniform(size=n_segments) < wheel_noise
    noise = bandlimited_noise(rng, n_segments * nw, n_t, dt, 25.0, 25.0)
    noise = noise.reshape(n_segments, nw, n_t)
    noise *= (0.0005 * noisy)[:, None, None]
    cb, so = np.cos(psi)[:, None], np.sin(psi)[:, None]
    zg = np.zeros((n_segments, n_t, nw))
    loads = np.zeros((n_segments, n_t, nb))
    road_part = 0.01 * (cb * rb)[:, :, None] * p_b + 0.01 * (so * ro)[:, :, None] * p_o
    zg += np.where(via_road[:, None, None], road_part, 0.0)
    zg += noise.transpose(0, 2, 1)
    load_dirs = np.zeros((2, nb))
    load_dirs[0, 0] = k_body[0]
    load_dirs[1, 1] = k_body[1]
    load_part = (cb * wb)[:, :, None] * load_dirs[0] + (so * wo)[:, :, None] * load_dirs[1]
    loads += np.where(via_road[:, None, None], 0.0, load_part)
    U = np.concatenate([zg, loads], axis=2)                  # (S, T, nw + nb)
    X = np.zeros((n_segments, n_t, 2 * n))
    x = np.zeros((n_segments, 2 * n))
    AdT, BdT = Ad.T, Bd.T
    for k in range(n_t):
        X[:, k] = x
        x = x @ AdT + U[:, k] @ BdT
    s = X[..., :n] @ features.D.T                            # (S, T, 2)
    if noise_m > 0:
        s = s + noise_m * rng.standard_normal(s.shape)
    second = (features.derivatives if derivatives is None else derivatives) == 2
    if rate_filter is not None:
        filt = make_rate_filter(rate_filter, accel=second)
    else:
        filt = RateFilter() if rate_tau is None else RateFilter(rate_tau)
        make_rate_filter(filt.spec, accel=second)            # refuses s_ddot from a low-pass
    if exact_rates:
        sd = X[..., n:] @ features.D.T
    else:
        sd = np.stack([filt.filter(s[i], dt) for i in range(n_segments)])
    sdd = (np.stack([filt.filter_accel(s[i], dt) for i in range(n_segments)]) if second
           else np.zeros(s.shape[:2] + (0,)))
    keep = slice(int(round(settle / dt)), n_t)
    Xk = X[:, keep].reshape(-1, 2 * n)
    zk = zg[:, keep].reshape(-1, nw)
    ratio = plane_ratio(features.mem.compute(Xk, zk), OTHER_MODE[model.name])
    sk, sdk = s[:, keep].reshape(-1, nw), sd[:, keep].reshape(-1, nw)
    sddk = sdd[:, keep].reshape(len(sk), sdd.shape[2])
    if features.derivatives == 2:
        x_in, total = features.inputs(sk, sdk, sddk)
    else:
        x_in, total = features.inputs(sk, sdk)
    return PlaneData(s=sk, s_dot=sdk, x=x_in, total=total, ratio=ratio,
                     coef=features.body_coefficients(Xk), s_ddot=sddk)


def class_balanced(data, rng, centres, half_width, per_class):
    """Indices of up to ``per_class`` samples within ``half_width`` of each centre.

    Returns
    -------
    idx : ndarray of int
    label : ndarray of int
        Index of the centre each sample belongs to.
    counts : ndarray of int
        Samples available per centre (before capping), to report coverage.
    """
    idx, lab, counts = [], [], []
    for k, c in enumerate(centres):
        cand = np.flatnonzero(np.abs(data.ratio - c) <= half_width)
        counts.append(len(cand))
        if len(cand) > per_class:
            cand = rng.choice(cand, per_class, replace=False)
        idx.append(cand)
        lab.append(np.full(len(cand), k))
    return np.concatenate(idx), np.concatenate(lab), np.asarray(counts)


def ratio_balanced(data, rng, bins, per_bin):
    """Indices of up to ``per_bin`` samples in each of ``bins`` equal ratio bins of [0, 1].

    The training set of the interpolated targets (:mod:`his.nn.train`): every ratio, not
    only those near a class value, evenly spread over [0, 1].

    Returns
    -------
    idx : ndarray of int
    counts : ndarray of int
        Samples available per bin (before capping).
    """
    edges = np.linspace(0.0, 1.0, bins + 1)
    which = np.clip(np.searchsorted(edges, data.ratio, side='right') - 1, 0, bins - 1)
    idx, counts = [], []
    for k in range(bins):
        cand = np.flatnonzero(which == k)
        counts.append(len(cand))
        if len(cand) > per_bin:
            cand = np.sort(rng.choice(cand, per_bin, replace=False))
        idx.append(cand)
    return np.concatenate(idx), np.asarray(counts)
