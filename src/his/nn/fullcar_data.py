"""Training and protocol data of the full-car classifier (:mod:`his.nn.fullcar`).

Data (7-DOF, 1 kHz, first-order-hold inputs so that the sampled hub acceleration is that of
a continuous input; 4 s segments from rest, inputs faded in over 0.3 s, first 0.5 s
dropped). Excitation design, so that every mode ratio sweeps [0, 1]: eleven input
components, one per mode plus four road patterns. Three inertial body loads, each in the
pattern ``Re(M_b phi_b)`` of one body mode (white noise through a low-pass of cut-off
log-uniform in [0.2, 4] Hz); four road inputs at wheel-hop frequency, each in the pattern
``Re(K_t^-1 M_u phi_u)`` of one wheel mode (band-pass, lower edge log-uniform in [6, 12] Hz,
upper 1.6-2.5 times it, 5 mm); the road heave, pitch, roll and warp ``[+ - - +]`` patterns at
low frequency (low-pass [0.5, 4] Hz, 1 cm: the body follows the road). Each segment draws
weights ``u^6`` (u uniform), and one component, drawn at random, gets weight 1: the segment
is dominated by one mode and the others leak in by amounts spread over decades (the
exponent and the 5 mm were set so that every ratio of every mode is reached: at least 950
samples within 0.005 of each protocol value per mode in 192 segments). Accuracy: the
section 4.8 protocol on each of the seven ratios (samples whose true ratio is within 0.005
of 0.05, ..., 0.95), on fresh data (seed disjoint from training).
"""

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm
from scipy.signal import butter, sosfilt

from his.mem.modes import MODE_NAMES
from his.nn.features import make_rate_filter
from his.nn.fullcar import DEFAULT_HUB_TAU_S, FULLCAR_RATES, MODES, HubVelocity
from his.nn.halfcar_data import bandlimited_noise

ROAD_PATTERNS = np.array([[1, 1, 1, 1], [1, 1, -1, -1], [1, -1, 1, -1], [1, -1, -1, 1]],
                         dtype=float)


def _discrete_foh(model, dt, n_load):
    """First-order-hold discretisation, ``x+ = Ad x + B0 u_k + B1 u_(k+1)``, and the
    continuous ``(A, B)`` with ``u = [x_g (n_w), body loads (n_load)]``."""
    a, b_road = model.state_space()
    n = model.n
    b_load = np.zeros((2 * n, n_load))
    b_load[n:n + n_load] = np.linalg.inv(model.M)[:n_load, :n_load]
    b = np.hstack([b_road, b_load])
    ns, nu = b.shape
    big = np.zeros((ns + 2 * nu, ns + 2 * nu))
    big[:ns, :ns], big[:ns, ns:ns + nu] = a * dt, b * dt
    big[ns:ns + nu, ns + nu:] = np.eye(nu)
    e = expm(big)
    g1, g2 = e[:ns, ns:ns + nu], e[:ns, ns + nu:]
    return e[:ns, :ns], g1 - g2, g2, a, b


def _bandpass(rng, n_seg, n_t, dt):
    out = np.empty((n_seg, n_t))
    for k in range(n_seg):
        lo = np.exp(rng.uniform(np.log(6.0), np.log(12.0)))
        hi = min(lo * rng.uniform(1.6, 2.5), 0.45 / dt)
        w = sosfilt(butter(2, [lo, hi], btype='band', fs=1.0 / dt, output='sos'),
                    rng.standard_normal(n_t + 500))[500:]
        out[k] = w / (np.std(w) + 1e-12)
    return out


def _modal_directions(feats):
    """Body loads (3, 3) and road patterns (4, 4) that excite one mode each.

    Body mode i: the load ``Re(M_b phi_b,i)``, scaled to 1 cm of largest static corner
    deflection. Wheel mode i: the road ``Re(K_t^-1 M_u phi_u,i)`` (the tyre force that
    matches the mode's inertia), scaled to a largest entry of 1.
    """
    m, nb = feats.model, feats.model.n_body
    modes = feats.mem.modes
    loads = []
    for name in MODES[:3]:
        phi = modes.shapes[:, modes.column_of(name)]
        f = np.real(m.M[:nb, :nb] @ phi[:nb])
        q = np.linalg.solve(m.K, np.concatenate([f, np.zeros(m.n_wheels)]))
        loads.append(f * 0.01 / np.abs(feats.D @ q).max())
    wheels = []
    for name in MODES[3:]:
        phi = modes.shapes[:, modes.column_of(name)]
        r = np.real(np.linalg.solve(m.K_t, m.M_u @ phi[nb:]))
        wheels.append(r / np.abs(r).max())
    return np.array(loads), np.array(wheels)


@dataclass
class FullCarData:
    """Samples: ``zeta = [s, s_dot, a_u, v_u]`` (N, 16) (m, m/s, m/s^2, m/s) and the MEM
    ratios of the true states (N, 7), ``MODES`` order."""

    zeta: np.ndarray
    ratio: np.ndarray


def simulate_full(feats, rng, n_segments=96, duration=4.0, dt=1e-3, settle=0.5,
                  rate_filter=None, hub_tau=DEFAULT_HUB_TAU_S):
    """Simulate the excitation design of the module docstring on the 7-DOF car.

    Returns
    -------
    FullCarData
        ``n_segments * (duration - settle) / dt`` samples.
    """
    m = feats.model
    n, nw = m.n, m.n_wheels
    Ad, B0, B1, a_c, b_c = _discrete_foh(m, dt, 3)
    n_t = int(round(duration / dt))
    load_dirs, wheel_dirs = _modal_directions(feats)
    weights = rng.uniform(size=(n_segments, 11)) ** 6
    weights[np.arange(n_segments), rng.integers(0, 11, n_segments)] = 1.0
    fade = np.clip(np.arange(n_t) * dt / 0.3, 0.0, 1.0)
    fade = (0.5 - 0.5 * np.cos(np.pi * fade))[None, :]
    loads = np.zeros((n_segments, n_t, 3))
    for j in range(3):                                   # body modes: modal load patterns
        w = bandlimited_noise(rng, n_segments, n_t, dt, 0.2, 4.0)
        loads += (weights[:, j:j + 1] * fade * w)[:, :, None] * load_dirs[j]
    road = np.zeros((n_segments, n_t, nw))
    for j in range(4):                                   # wheel modes: modal road patterns
        w = _bandpass(rng, n_segments, n_t, dt) * 0.005
        road += (weights[:, 3 + j:4 + j] * fade * w)[:, :, None] * wheel_dirs[j]
    for j in range(4):                                   # the body following the road
        w = bandlimited_noise(rng, n_segments, n_t, dt, 0.5, 4.0) * 0.01
        road += (weights[:, 7 + j:8 + j] * fade * w)[:, :, None] * ROAD_PATTERNS[j]
    U = np.concatenate([road, loads], axis=2)
    X = np.zeros((n_segments, n_t, 2 * n))
    x = np.zeros((n_segments, 2 * n))
    AdT, B0T, B1T = Ad.T, B0.T, B1.T
    for k in range(n_t):
        X[:, k] = x
        x = x @ AdT + U[:, k] @ B0T + U[:, min(k + 1, n_t - 1)] @ B1T
    a_u = (X @ a_c.T + U @ b_c.T)[..., n + m.n_body:]            # hub accelerations
    s = X[..., :n] @ feats.D.T
    rf = make_rate_filter(FULLCAR_RATES if rate_filter is None else rate_filter, nw)
    sd = np.stack([rf.filter(s[i], dt) for i in range(n_segments)])
    hv = HubVelocity(hub_tau, nw)
    vu = np.stack([hv.filter(a_u[i], dt) for i in range(n_segments)])
    keep = slice(int(round(settle / dt)), n_t)
    zeta = np.concatenate([s, sd, a_u, vu], axis=2)[:, keep].reshape(-1, 4 * nw)
    res = feats.mem.compute(X[:, keep].reshape(-1, 2 * n), road[:, keep].reshape(-1, nw))
    return FullCarData(zeta=zeta, ratio=res.ratio[:, [list(MODE_NAMES).index(k)
                                                      for k in MODES]])
