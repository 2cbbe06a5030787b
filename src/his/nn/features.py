"""Energy features of the plane networks from suspension deflections (thesis eqs 4.5-4.8).

For one half-car plane (pitch: wheels front, rear; roll: wheels left, right) with the
deflection map ``s = D q`` (``D = [L^T, -I]``, :meth:`LinearVehicleModel.corner_deflection`)
and the complex displacement shapes ``Psi_b = [phi_bounce, phi_other]`` (n x 2) of the two
body modes (:func:`his.mem.modal.modal_analysis`):

- eq 4.5: ``q_d = (D Psi_b) \\ s`` and ``q_v = (D Psi_b) \\ s_dot``. The thesis solves against
  all four modes and keeps the first two elements; with two deflections and four modes that
  system is underdetermined, so we solve the square system of the two body modes (the
  wheel-mode content of s is the residual). ``Re(Psi_b q_d)`` reproduces s exactly.
- eq 4.8: ``c_i = Re(phi_i q_d,i)``, ``v_i = Re(phi_i q_v,i)`` (n,) per body mode i.
- eqs 4.6-4.7: the energy feature of mode i. We read eq 4.6 as the quadratic energy form it
  abbreviates: ``sigma_i = sigma_p,i + sigma_k,i`` with ``sigma_p,i = 1/2 (L c_i)^T K_s (L c_i)
  + 1/2 (T c_i)^T K_t (T c_i) = 1/2 c_i^T K c_i`` (H of eq 4.7 with the deflection map L and
  the wheel selector T) and ``sigma_k,i = 1/2 v_i^T M v_i``.

``kind='joint'`` (default). Eq 4.5 solves s and s_dot separately against the complex
shapes, which ignores that a damped mode's displacement and velocity are one complex
coefficient, so the literal sigmas are not the MEM energies even of a pure body-mode state
(pitch plane: +-6.5 % spread of the feature ratio on the training data, against +-5.0 %
for the form below). We therefore solve
``[D 0; 0 D] [Re v_b, Im v_b, Re v_o, Im v_o] c = [s; s_dot]``
(4 x 4, ``v`` the state eigenvectors ``[phi; lambda phi]``) for the four real coefficients of
the two body modes, rebuild their state parts ``X_i`` and take the MEM energies of eqs
3.12-3.13: ``sigma_p,i = 1/2 Y_i^T K Y_i``, ``sigma_k,i = 1/2 Y_i'^T M Y_i'``. This is eqs
4.5-4.8 with the complex-mode decomposition of eq 3.10; on a state made of the two body modes
it gives exactly the MEM energies.
``kind='thesis'`` keeps the literal form above. ``kind='fitted'`` (:meth:`PlaneFeatures.fit`,
the default of :mod:`his.nn.train`) replaces the joint solve by the least-squares map from
``[s, s_dot]`` to the body-mode coefficients over the training states, or (default since
the third shipped model) from ``[s, s_dot, s_ddot]``: the second derivative carries the
wheel velocity of the tyre compliance, ``z_u' ~ (k_s s' + c_s s'') / k_t`` under body
loads, which ``[s, s_dot]`` miss (docs/nn.md "Second derivative"); ``A``, ``B`` are then
(2, 6, 6).

Every sigma is a quadratic form of ``z = [s, s_dot]``, so for speed they are evaluated as
``z^T A_i z`` and ``z^T B_i z`` with 4 x 4 matrices computed once (stored in the model file).

Network inputs (thesis n = 3). The ratio does not depend on the excitation amplitude (the
models are linear), so the inputs are scale-free and in [-1, 1], the range of the bipolar
logistic: with ``S = sum of the four sigmas``,
``x = [(sigma_o - sigma_b) / S, (sigma_k,b - sigma_p,b) / S, (sigma_k,o - sigma_p,o) / S]``.

Rates. Measured deflections carry no rate. Two estimators (docs/nn.md, "Rates"):

- :class:`SavGolRate` (default since model files with ``rate_filter``): the causal
  Savitzky-Golay derivative, the slope at the newest sample of the least-squares quadratic
  through the last ``window`` samples (default 25 at 1 kHz, a 24 ms span). Exact for
  quadratic signals, so no low-frequency delay; gain error < 1 % up to 6 Hz.
- :class:`RateFilter` (model files of version 1 without ``rate_filter``): a backward
  difference followed by a first-order low-pass of time constant ``tau`` (5 ms):
  ``H(s) = s / (1 + tau s)``, bandwidth 31.8 Hz, delay ``tau + dt / 2`` = 5.5 ms at 1 kHz.
"""

import math

import numpy as np

from his.errors import DimensionError, ParameterError
from his.mem.energy import MotionModeEnergy
from his.mem.modes import mode_index

#: The non-bounce body mode of each plane model.
OTHER_MODE = {'pitch_half_car': 'body_pitch', 'roll_half_car': 'body_roll'}
DEFAULT_RATE_TAU_S = 5e-3
#: Default causal Savitzky-Golay rate estimator (samples, polynomial order).
DEFAULT_SAVGOL = {'kind': 'savgol', 'window': 25, 'order': 2}
#: Rate and second-derivative estimator of the second-derivative features (the third
#: shipped model): 61 samples, cubic. Exact for cubics (no low-frequency delay of either
#: derivative); chosen on a validation seed against 25/2, 41/2 and 51/3, with and without
#: 14 um of deflection noise (docs/nn.md "Second derivative").
SECOND_DERIVATIVE_SAVGOL = {'kind': 'savgol', 'window': 61, 'order': 3}
FEATURE_KINDS = ('joint', 'thesis')


def deflection_matrix(model):
    """``D`` (n_w x n) with ``s = D q`` (thesis eq 4.5's L stacked as ``[L^T, -I]``)."""
    return np.hstack([model.L.T, -np.eye(model.n_wheels)])


def plane_ratio(mem_result, plane):
    """MEM target of a plane: ``e_other / (e_other + e_bounce)``, shape (N,); 0 at rest.

    Parameters
    ----------
    mem_result : MemResult
    plane : str
        ``'pitch_half_car'`` or ``'roll_half_car'`` (or their other-mode name).
    """
    other = OTHER_MODE.get(plane, plane)
    eo = mem_result.energy[:, mode_index(other)]
    eb = mem_result.energy[:, mode_index('body_bounce')]
    tot = eo + eb
    out = np.zeros_like(tot)
    np.divide(eo, tot, out=out, where=tot > 0)
    return out


class PlaneFeatures:
    """Feature extraction of one plane network.

    Parameters
    ----------
    model : LinearVehicleModel
        ``pitch_half_car`` or ``roll_half_car``.

    Attributes
    ----------
    psi : ndarray, shape (n, 2), complex
        Shapes of body bounce and the other body mode.
    Q : ndarray, shape (2, 2), complex
        ``(D Psi_b)^-1`` of eq 4.5.
    kind : str
        ``'joint'`` (default) or ``'thesis'`` (eqs 4.5-4.8 literally; see the module docstring).
    A, B : ndarray, shape (2, 4, 4)
        ``sigma_p,i = z^T A_i z`` and ``sigma_k,i = z^T B_i z`` with ``z = [s, s_dot]``.
    """

    def __init__(self, model, kind='joint'):
        if model.name not in OTHER_MODE:
            raise ParameterError(f'feature extraction needs a half-car model '
                                 f'{tuple(OTHER_MODE)}, got {model.name!r}')
        if kind not in FEATURE_KINDS:
            raise ParameterError(f'feature kind {kind!r} must be one of {FEATURE_KINDS}')
        self.model, self.kind = model, kind
        self.mem = MotionModeEnergy(model)
        modes = self.mem.modes
        cols = [modes.column_of('body_bounce'), modes.column_of(OTHER_MODE[model.name])]
        self.psi = modes.shapes[:, cols]
        self.D = deflection_matrix(model)
        lpsi = self.D @ self.psi
        if np.linalg.cond(lpsi) > 1e8:
            raise ParameterError(f'{model.name}: body-mode deflection patterns are singular')
        self.Q = np.linalg.inv(lpsi)
        n = model.n
        if kind == 'thesis':
            # c_i = Re(phi_i (Q_i . s)) = C_i s with C_i = Re(phi_i Q_i) real (n x 2)
            C = np.stack([np.real(np.outer(self.psi[:, i], self.Q[i])) for i in range(2)])
            self.A = np.zeros((2, 4, 4))
            self.B = np.zeros((2, 4, 4))
            for i in range(2):
                self.A[i, :2, :2] = 0.5 * C[i].T @ model.K @ C[i]
                self.B[i, 2:, 2:] = 0.5 * C[i].T @ model.M @ C[i]
        else:
            # joint: the four real coefficients of the two complex body modes from [s, s_dot]
            v = modes.eigenvectors()                                  # (2n, n)
            basis = np.hstack([np.stack([v[:, c].real, v[:, c].imag], 1) for c in cols])
            H = np.zeros((4, 2 * n))
            H[:2, :n], H[2:, n:] = self.D, self.D
            R = np.linalg.solve(H @ basis, np.eye(4))                 # coefficients of z
            self.basis = basis
            self._set_coefficient_map(R)
        # all modes' real coefficients of a state: X = full_basis @ c (c: 2 per mode)
        v = modes.eigenvectors()
        self.full_basis = np.hstack([np.stack([v[:, c].real, v[:, c].imag], 1)
                                     for c in range(n)])
        self.body_columns = [j for c in cols for j in (2 * c, 2 * c + 1)]

    def _set_coefficient_map(self, R):
        """A, B from the map ``c_b = R z`` (4 x 4) to the four real body-mode coefficients."""
        model, n, basis = self.model, self.model.n, self.basis
        self.R = R
        self.G = basis @ R                                            # X_hat = G z
        k = R.shape[1]
        self.A, self.B = np.zeros((2, k, k)), np.zeros((2, k, k))
        for i in range(2):
            Gi = basis[:, 2 * i:2 * i + 2] @ R[2 * i:2 * i + 2]       # mode i's part (2n x k)
            self.A[i] = 0.5 * Gi[:n].T @ model.K @ Gi[:n]
            self.B[i] = 0.5 * Gi[n:].T @ model.M @ Gi[n:]

    def body_coefficients(self, X):
        """The four real coefficients (N, 4) of the two body modes in states X (N, 2n)."""
        c = np.linalg.solve(self.full_basis, np.atleast_2d(X).T).T
        return c[:, self.body_columns]

    def fit(self, z, coef):
        """``kind='fitted'``: eq 4.5 solved in the least-squares sense over training states.

        Eq 4.5 against all four modes is underdetermined (two deflections, two rates, four
        complex modes); the joint solution sets the wheel modes to zero. Here the map
        ``c_b = R z`` from ``z = [s, s_dot]`` (N, 4) to the body-mode coefficients ``coef``
        (N, 4, of the true states, :meth:`body_coefficients`) is the least-squares one over
        the training samples, each row scaled by ``1 / sqrt(S)`` (S its joint feature
        energy) so every sample counts alike whatever its amplitude. It absorbs, on average,
        the wheel-mode part of the deflections and the rate estimator's response. With
        ``z = [s, s_dot, s_ddot]`` (N, 6) the map also uses the second derivative, which
        carries the tyre compliance the first two miss (docs/nn.md "Second derivative"):
        ``A``, ``B`` are then (2, 6, 6). Sets ``R``, ``G``, ``A``, ``B``; returns self.
        """
        if self.kind == 'thesis':
            raise ParameterError('fit() refines the joint features, not the literal ones')
        z = np.asarray(z, dtype=float)
        if z.ndim != 2 or z.shape[1] not in (4, 6):
            raise DimensionError(f'fit() needs z = [s, s_dot] (N, 4) or [s, s_dot, s_ddot] '
                                 f'(N, 6), got {z.shape}')
        zj = z[:, :4]                                 # joint energies weight the rows
        pot = np.einsum('ni,kij,nj->n', zj, self.A[:, :4, :4], zj)
        kin = np.einsum('ni,kij,nj->n', zj, self.B[:, :4, :4], zj)
        w = 1.0 / np.sqrt(np.maximum(pot + kin, 1e-300))[:, None]
        sol = np.linalg.lstsq(z * w, np.asarray(coef, dtype=float) * w, rcond=None)[0]
        self._set_coefficient_map(sol.T)
        self.kind = 'fitted'
        return self

    def mode_parts(self, s):
        """``c_i`` of eq 4.8 by eq 4.5 literally, shape (N, 2, n) (m, rad)."""
        s = _as_pairs(s)
        qd = s @ self.Q.T                                    # (N, 2) complex, eq 4.5
        return np.real(qd[:, :, None] * self.psi.T[None])   # eq 4.8

    @property
    def derivatives(self):
        """Deflection derivatives the features use: 1 (s, s_dot) or 2 (also s_ddot)."""
        return self.A.shape[1] // 2 - 1

    def sigmas(self, s, s_dot, s_ddot=None):
        """Energy features (J), shape (N, 2, 2): ``[mode (bounce, other), (pot., kin.)]``.

        ``s_ddot`` (N, 2) (m/s^2) is needed by, and only used by, features with
        ``derivatives == 2``.
        """
        parts = [_as_pairs(s), _as_pairs(s_dot)]
        if self.derivatives == 2:
            if s_ddot is None:
                raise ParameterError('these features need the second derivative s_ddot')
            parts.append(_as_pairs(s_ddot))
        z = np.hstack(parts)
        pot = np.einsum('ni,kij,nj->nk', z, self.A, z)
        kin = np.einsum('ni,kij,nj->nk', z, self.B, z)
        return np.stack([pot, kin], axis=2)

    def inputs(self, s, s_dot, s_ddot=None):
        """Network inputs x, shape (N, 3), and total feature energy S, shape (N,) (J)."""
        return inputs_from_sigmas(self.sigmas(s, s_dot, s_ddot))


def inputs_from_sigmas(sig):
    """Scale-free network inputs from sigmas of shape (N, 2, 2); returns (x (N, 3), S (N,))."""
    total = sig.sum(axis=(1, 2))
    inv = 1.0 / np.maximum(total, 1e-300)
    x = np.empty((sig.shape[0], 3))
    x[:, 0] = (sig[:, 1].sum(axis=1) - sig[:, 0].sum(axis=1)) * inv
    x[:, 1] = (sig[:, 0, 1] - sig[:, 0, 0]) * inv
    x[:, 2] = (sig[:, 1, 1] - sig[:, 1, 0]) * inv
    x[total <= 0] = 0.0
    return x, total


def _as_pairs(a):
    a = np.atleast_2d(np.asarray(a, dtype=float))
    if a.ndim != 2 or a.shape[1] != 2:
        raise DimensionError(f'plane deflections must have shape (N, 2), got {np.shape(a)}')
    return a


class RateFilter:
    """Deflection rates from sampled deflections: backward difference + first-order low-pass.

    ``d_k = (s_k - s_{k-1}) / dt_k``, ``r_k = r_{k-1} + a (d_k - r_{k-1})`` with
    ``a = dt_k / (tau + dt_k)`` (backward-Euler discretisation of ``1 / (1 + tau s)``).
    Bandwidth ``1 / (2 pi tau)`` Hz; delay ``tau + dt / 2`` s at low frequency.

    Parameters
    ----------
    tau : float
        Time constant (s), > 0.
    n : int
        Number of channels.
    """

    kind = 'lowpass1'

    def __init__(self, tau=DEFAULT_RATE_TAU_S, n=2):
        if not (np.isfinite(tau) and tau > 0):
            raise ParameterError(f'rate filter tau must be > 0 s, got {tau!r}')
        self.tau = float(tau)
        self.prev = None
        self.rate = np.zeros(n)

    @property
    def spec(self):
        return {'kind': self.kind, 'tau': self.tau}

    @property
    def bandwidth_hz(self):
        return 1.0 / (2 * np.pi * self.tau)

    def delay_s(self, dt):
        return self.tau + 0.5 * dt

    def reset(self, s=None):
        """Forget the history; the next sample starts from rate 0 (or ``s`` as previous)."""
        self.prev = None if s is None else np.array(s, dtype=float)
        self.rate[:] = 0.0

    def rebase(self, s):
        """Take ``s`` as the previous sample without changing the rate (a channel swap)."""
        self.prev = np.array(s, dtype=float)

    def step(self, s, dt):
        """Rate estimate after sample s (channels,), sampled dt (s) after the previous one."""
        s = np.asarray(s, dtype=float)
        if self.prev is None or not dt > 0:
            self.prev = s.copy()
            return self.rate.copy()
        a = dt / (self.tau + dt)
        self.rate += a * ((s - self.prev) / dt - self.rate)
        self.prev = s.copy()
        return self.rate.copy()

    def filter(self, s, dt):
        """Batch form on a uniformly sampled record s (N, channels); returns rates (N, channels).

        Starts at rest (rate 0, previous sample = first sample); equals repeated :meth:`step`.
        """
        from scipy.signal import lfilter
        s = np.asarray(s, dtype=float)
        a = dt / (self.tau + dt)
        d = np.zeros_like(s)
        d[1:] = np.diff(s, axis=0) / dt
        return lfilter([a], [1.0, -(1.0 - a)], d, axis=0)


def _endpoint_slope_coeffs(m, order, deriv=1):
    """Weights w (m,) with derivative at the newest sample = sum w_k s_k / dt^deriv (uniform).

    Least-squares polynomial of degree ``min(order, m - 1)`` through samples at
    ``t = -(m - 1), ..., 0`` (in units of dt); its ``deriv``-th derivative at t = 0 (1: the
    slope, 2: the curvature). For m = 1 the slope weights are 0 (no rate from one sample);
    m = 2 is the backward difference. Zero while the degree is below ``deriv``.
    """
    deg = min(order, m - 1)
    if m < 2 or deg < deriv:
        return np.zeros(m)
    tk = np.arange(-(m - 1), 1, dtype=float)
    V = np.vander(tk, deg + 1, increasing=True)            # columns 1, t, t^2 ...
    return math.factorial(deriv) * np.linalg.pinv(V)[deriv]


class SavGolRate:
    """Deflection rates by the causal Savitzky-Golay derivative (polynomial least squares).

    At each sample the rate is the slope at the newest sample of the least-squares
    polynomial of degree ``order`` through the last ``window`` samples; before ``window``
    samples exist, through all the samples so far (degree ``min(order, m - 1)``: rate 0
    from one sample, then the backward difference). On uniform sampling this is the FIR
    ``r_k = sum_j w_j s_(k-window+1+j) / dt`` (:func:`scipy.signal.savgol_coeffs` with
    ``pos = window - 1``); with non-uniform stamps the fit uses the actual times.

    Frequency response at dt = 1 ms, window 25, order 2 (``his.nn.features``
    tests): exact for polynomials up to degree 2 (no delay at low frequency); gain error
    below 1 % up to 6 Hz, -3 dB at about 27 Hz; white-noise gain ``sqrt(sum w^2) / dt``
    = 0.069 / dt (the 5 ms low-pass: 0.14 / dt).

    With ``accel=True`` the same fit also gives the second derivative at the newest sample
    (``accel`` after each :meth:`step`, :meth:`filter_accel` in batch; the curvature of the
    fitted polynomial, :func:`scipy.signal.savgol_coeffs` with ``deriv=2``, tested). Window
    25, order 2 at 1 kHz: exact for quadratics; the curvature of a quadratic fit is that of
    the window's middle, so a delay of ``(window - 1) dt / 2`` = 12 ms; gain 1.000 at 1 Hz,
    0.984 at 6 Hz, 0.917 at 14 Hz. Window 61, order 3 (:data:`SECOND_DERIVATIVE_SAVGOL`):
    exact for cubics, no low-frequency delay; gain of the rate / second derivative 1.000 /
    1.015 at 1 Hz, 1.10 / 1.39 at 6 Hz, 2.06 / 1.84 at 14 Hz (the end-point fit over-reads
    the wheel-hop band); white-noise gains ``0.070 / dt`` and ``0.0055 / dt^2`` (docs/nn.md
    "Second derivative").

    Parameters
    ----------
    window : int
        Samples in the fit, >= 2.
    order : int
        Polynomial degree, 1 <= order < window.
    n : int
        Number of channels.
    accel : bool
        Also estimate the second derivative (m/s^2).
    """

    kind = 'savgol'

    def __init__(self, window=DEFAULT_SAVGOL['window'], order=DEFAULT_SAVGOL['order'], n=2,
                 accel=False):
        if int(window) != window or window < 2:
            raise ParameterError(f'Savitzky-Golay window must be an integer >= 2, got '
                                 f'{window!r}')
        if int(order) != order or not 1 <= order < window:
            raise ParameterError(f'Savitzky-Golay order must be in [1, window), got {order!r}')
        self.window, self.order, self.n = int(window), int(order), int(n)
        self._w = [_endpoint_slope_coeffs(m, self.order) for m in range(self.window + 1)]
        self.with_accel = bool(accel)
        self._w2 = ([_endpoint_slope_coeffs(m, self.order, 2) for m in range(self.window + 1)]
                    if accel else None)
        # slope and curvature weights stacked: one product per step
        self._w12 = ([np.vstack([w1, w2]) for w1, w2 in zip(self._w, self._w2, strict=True)]
                     if accel else None)
        # double ring buffer: sample k is stored at k % W and k % W + W, so the last W
        # samples are always the contiguous slice [head + 1, head + 1 + W). Allocated once
        # (reset clears it in place): his.nn.infer_kernel.FusedStep works on these arrays.
        self._buf = np.zeros((2 * self.window, self.n))
        self._tb = np.zeros(2 * self.window)
        self.reset()

    @property
    def spec(self):
        return {'kind': self.kind, 'window': self.window, 'order': self.order}

    def delay_s(self, dt):
        """Low-frequency delay (s): 0 (exact for polynomials up to ``order``)."""
        return 0.0

    def gain(self, f_hz, dt):
        """Complex frequency response over the ideal ``j 2 pi f``, at sample period dt."""
        w = self._w[self.window]
        z = np.exp(-2j * np.pi * np.asarray(f_hz, dtype=float)[..., None] * dt
                   * np.arange(self.window - 1, -1, -1))
        return (z @ w) / dt / (2j * np.pi * np.asarray(f_hz, dtype=float))

    def reset(self, s=None):
        """Forget the history (the next sample starts a new fit)."""
        self._buf.fill(0.0)
        self._tb.fill(0.0)
        self._head = self.window - 1
        self._m = 0
        self._t_last = 0.0
        self._dt_last = 0.0
        self._uniform = 0          # consecutive equal intervals at the end of the history
        self.rate = np.zeros(self.n)
        self.accel = np.zeros(self.n)
        if s is not None:
            self._push(0.0, np.asarray(s, dtype=float))

    def _recent(self, m):
        """The last m samples (m, n) and stamps (m,), oldest first."""
        a = self._head + 1 + self.window - m
        return self._buf[a:a + m], self._tb[a:a + m]

    def rebase(self, s):
        """Shift the history so its newest sample is ``s`` (a channel swap: no rate spike)."""
        if self._m:
            self._buf += np.asarray(s, dtype=float) - self._buf[self._head + self.window]

    def _push(self, t, s):
        w = self.window
        h = self._head = (self._head + 1) % w
        self._buf[h] = self._buf[h + w] = s
        self._tb[h] = self._tb[h + w] = t
        self._t_last = t
        if self._m < w:
            self._m += 1

    def step(self, s, dt):
        """Rate estimate after sample s (channels,), sampled dt (s) after the previous one.

        A non-positive or non-finite dt restarts the history at s (rate held).
        """
        if self._m == 0 or not dt > 0 or not math.isfinite(dt):
            self.reset()
            self._push(0.0, np.asarray(s, dtype=float))
            return self.rate.copy()
        last = self._dt_last
        self._uniform = self._uniform + 1 if abs(dt - last) <= 1e-6 * last else 0
        self._dt_last = dt
        self._push(self._t_last + dt, s)
        m = self._m
        hist, tk = self._recent(m)
        if self._uniform >= m - 2:                      # uniform: the FIR weights
            if self.with_accel:
                both = self._w12[m] @ hist
                self.rate, self.accel = both[0] / dt, both[1] / (dt * dt)
            else:
                self.rate = self._w[m] @ hist / dt
        else:                                           # actual stamps
            self.rate, self.accel = self._stamp_fit(tk, hist, dt, min(self.order, m - 1))
        return self.rate.copy()

    def _stamp_fit(self, tk, hist, dt, deg):
        """Slope and curvature at the newest stamp of the least-squares polynomial of degree
        ``deg`` through the stamps tk (m,) and samples hist (m, n): rates (n,), second
        derivatives (n,) (zeros unless ``accel`` and deg >= 2).

        The fit is in ``u = (t - t_newest) / (dt (m - 1))``, in [-1, 0] for a regular
        history, which keeps the Gram matrix well conditioned (cubic over 61 samples:
        1.4e4, against 1e11 in sample units); :mod:`his.nn.infer_kernel` fits the same way.
        """
        m = len(tk)
        span = max(m - 1, 1)
        u = (tk - tk[-1]) / (dt * span)
        accel = np.zeros(self.n)
        if deg == 2 and not self.with_accel:            # row 1 of the 3x3 inverse, cofactors
            u2 = u * u
            s1, s2 = float(u.sum()), float(u2.sum())
            s3, s4 = float(u2 @ u), float(u2 @ u2)
            c01, c11, c12 = s2 * s3 - s1 * s4, m * s4 - s2 * s2, s1 * s2 - m * s3
            det = m * (s2 * s4 - s3 * s3) + s1 * c01 + s2 * (s1 * s3 - s2 * s2)
            w = (c01 + c11 * u + c12 * u2) * (1.0 / det)
            return w @ hist / (span * dt), accel
        # normal equations of a (deg+1)-square Gram matrix: V has full column rank for
        # distinct stamps
        V = np.vander(u, deg + 1, increasing=True)
        coef = np.linalg.solve(V.T @ V, V.T @ hist)      # (deg + 1, n)
        if self.with_accel and deg >= 2:
            accel = 2.0 * coef[2] / (span * dt) ** 2
        return coef[1] / (span * dt), accel

    def filter(self, s, dt):
        """Batch form on a uniformly sampled record s (N, channels); rates (N, channels).

        Equals repeated :meth:`step` from a fresh history.
        """
        from scipy.signal import lfilter
        s = np.asarray(s, dtype=float)
        w = self._w[self.window]
        out = lfilter(w[::-1], [1.0], s, axis=0) / dt
        for m in range(1, min(self.window, len(s) + 1)):
            out[m - 1] = self._w[m] @ s[:m] / dt
        return out

    def filter_accel(self, s, dt):
        """Second derivatives (N, channels) of a uniform record; equals :meth:`step`'s
        ``accel`` from a fresh history."""
        from scipy.signal import lfilter
        s = np.asarray(s, dtype=float)
        w2 = _endpoint_slope_coeffs(self.window, self.order, 2)
        out = lfilter(w2[::-1], [1.0], s, axis=0) / (dt * dt)
        for m in range(1, min(self.window, len(s) + 1)):
            out[m - 1] = _endpoint_slope_coeffs(m, self.order, 2) @ s[:m] / (dt * dt)
        return out


def make_rate_filter(spec, n=2, accel=False):
    """Rate estimator of a model file's ``rate_filter`` spec (dict) or a tau (float, s).

    ``accel=True`` (features with the second derivative) needs a Savitzky-Golay spec.
    """
    if accel and not (isinstance(spec, dict) and spec.get('kind') == 'savgol'):
        raise ParameterError(f'second-derivative features need a Savitzky-Golay rate '
                             f'estimator, got {spec!r}')
    if spec is None or isinstance(spec, (int, float)):
        return RateFilter(DEFAULT_RATE_TAU_S if spec is None else float(spec), n)
    kind = spec.get('kind')
    if kind == 'savgol':
        return SavGolRate(spec.get('window', 25), spec.get('order', 2), n, accel=accel)
    if kind == 'lowpass1':
        return RateFilter(spec.get('tau', DEFAULT_RATE_TAU_S), n)
    raise ParameterError(f'unknown rate filter {spec!r}')
