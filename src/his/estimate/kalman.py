"""The Kalman filter of the estimator: steady-state gain, time-varying Joseph update, NIS.

One sample: predict over the step from the last stamp (``Ad, Bd, Qd`` of
:meth:`EstimatorModel.discretize`; the nominal step's are precomputed, other steps are
discretised on the fly and cached), then update with the valid channels.

- Steady state: with every channel valid, the nominal step and a covariance that has
  converged, the gain is the constant ``K = P C^T (C P C^T + R)^-1`` of the prior
  covariance ``P`` that solves the discrete algebraic Riccati equation
  (:func:`scipy.linalg.solve_discrete_are`, the solver behind python-control's ``dlqe``).
- Time-varying: otherwise (invalid channels, irregular stamps, after a start or reset)
  ``P`` is propagated, and the update uses the valid rows only, in Joseph form
  ``P = (I - K H) P (I - K H)^T + K R K^T`` (symmetric and positive for any gain),
  symmetrised after each step. When all channels are valid on the nominal step again and
  the gain is within ``converge_tol`` of the steady-state one (relative Frobenius norm),
  the filter returns to the steady-state gain (and reports the steady-state P).
- NIS: ``nu^T S^-1 nu`` of the innovation nu over the valid channels, chi-square with as
  many degrees of freedom on a consistent filter.
- Divergence: NIS above ``divergence_nis`` times its degrees of freedom for
  ``divergence_samples`` consecutive samples resets the filter to its initial state;
  resets are counted by reason (``divergence``, ``gap``, ``restart``).
"""

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve, solve_discrete_are

from his.errors import ParameterError
from his.ranges import ACCEL_M_S2, DEFLECTION_M, RATE_RAD_S, ROAD_M

#: Physical range per channel kind (his.ranges): outside it a sample is a fault, invalid.
_RANGE = {'deflection': DEFLECTION_M, 'hub': ACCEL_M_S2, 'accel': ACCEL_M_S2,
          'roll': RATE_RAD_S, 'pitch': RATE_RAD_S, 'post': ROAD_M}


@dataclass(frozen=True)
class FilterOptions:
    """Run-time behaviour of :class:`KalmanEstimator` (s, -).

    Attributes
    ----------
    max_gap_s : float
        A step longer than this restarts the filter (counted as ``gap``).
    step_tolerance : float
        Relative deviation of a step from the nominal one beyond which it is discretised
        for its own length.
    divergence_nis : float
        NIS per degree of freedom above which a sample counts towards divergence.
    divergence_samples : int
        Consecutive such samples that reset the filter.
    converge_tol : float
        Relative Frobenius distance of the time-varying gain (all channels valid) to the
        steady-state gain that switches back to the constant gain. (The gain converges in
        about a second; P itself only over the leak time of the weakly observable
        rigid-body and bias states, ~100 s.)
    """

    max_gap_s: float = 0.1
    step_tolerance: float = 0.01
    divergence_nis: float = 25.0
    divergence_samples: int = 200
    converge_tol: float = 1e-2

    def __post_init__(self):
        for key in ('max_gap_s', 'step_tolerance', 'divergence_nis', 'converge_tol'):
            v = getattr(self, key)
            if not (np.isfinite(v) and v > 0):
                raise ParameterError(f'filter option {key} = {v!r} must be finite and > 0')
        if int(self.divergence_samples) != self.divergence_samples or \
                self.divergence_samples < 1:
            raise ParameterError(f'filter option divergence_samples = '
                                 f'{self.divergence_samples!r} must be an integer >= 1')


@dataclass
class EstimateSample:
    """One estimate (SI units, the VehicleState convention for q, q_dot, z_g).

    Attributes
    ----------
    t : float
        Sample time (s).
    x : ndarray (29,)
        Posterior state (:mod:`his.estimate.model` layout); ``q = x[:7]``,
        ``q_dot = x[7:14]``, ``z_g = x[14:18]``.
    z_g_dot : ndarray (4,)
        Road rate, the difference of the road estimate over the step (m/s).
    p_diag : ndarray (29,)
        Diagonal of the posterior covariance.
    nis : float
        Normalised innovation squared (NaN without a valid channel).
    dof : int
        Valid channels used (degrees of freedom of the NIS).
    innovation : ndarray (m,)
        Per channel (model order), NaN for an invalid one.
    valid : ndarray of bool (m,)
    steady : bool
        The steady-state gain was used.
    reset : str
        Why the filter restarted before this sample ('' for none).
    """

    t: float
    x: np.ndarray
    z_g_dot: np.ndarray
    p_diag: np.ndarray
    nis: float
    dof: int
    innovation: np.ndarray
    valid: np.ndarray
    steady: bool
    reset: str

    @property
    def q(self):
        return self.x[:7]

    @property
    def q_dot(self):
        return self.x[7:14]

    @property
    def z_g(self):
        return self.x[14:18]


def channel_range(channel):
    """The (low, high) physical range of a measured channel."""
    return _RANGE[channel.split('_')[0]]


class KalmanEstimator:
    """Streaming Kalman filter over an :class:`his.estimate.model.EstimatorModel`.

    Parameters
    ----------
    model : EstimatorModel
    options : FilterOptions, optional
    """

    def __init__(self, model, options=None):
        self.model, self.opt = model, options or FilterOptions()
        self.C, self.D = model.C, model.D
        self.R = np.diag(model.R_diag)
        self.m = len(model.channels)
        self.dt = model.config.dt_s
        self.Ad, self.Bd, self.Qd = model.discretize(self.dt)
        # steady-state prior covariance from the DARE (the dual of the LQR one)
        self.P_ss = solve_discrete_are(self.Ad.T, self.C.T, self.Qd, self.R)
        self.P_ss = 0.5 * (self.P_ss + self.P_ss.T)
        S = self.C @ self.P_ss @ self.C.T + self.R
        self.S_ss_inv = np.linalg.inv(S)
        self.K_ss = self.P_ss @ self.C.T @ self.S_ss_inv
        ikh = np.eye(len(self.P_ss)) - self.K_ss @ self.C
        self.P_ss_post = ikh @ self.P_ss @ ikh.T + self.K_ss @ self.R @ self.K_ss.T
        self._k_norm = np.linalg.norm(self.K_ss)
        self._pd_ss = np.diag(self.P_ss_post).copy()
        self._lo = np.array([channel_range(c)[0] for c in model.channels])
        self._hi = np.array([channel_range(c)[1] for c in model.channels])
        self._cache = {}
        self.resets = {'divergence': 0, 'gap': 0, 'restart': 0}
        self.dropped = np.zeros(self.m, dtype=np.int64)
        self.innov_sq = np.zeros(self.m)
        self.innov_n = np.zeros(self.m, dtype=np.int64)
        self.restart()
        self.resets['restart'] = 0

    # -- state ------------------------------------------------------------------------
    def restart(self, reason='restart'):
        """Back to the initial state and covariance (counted under ``reason``)."""
        self.x = self.model.x0.copy()
        self.P = self.model.P0.copy()
        self.t = None
        self.u = np.zeros(2)
        self.steady = False
        self._high = 0
        self._zg_prev = None
        self.last_valid_t = None
        self.resets[reason] += 1

    def _transition(self, dt):
        if abs(dt - self.dt) <= self.opt.step_tolerance * self.dt:
            return self.Ad, self.Bd, self.Qd, True
        key = round(dt, 6)
        if key not in self._cache:
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = self.model.discretize(key)
        return (*self._cache[key], False)

    def valid_mask(self, y, valid=None):
        """Which channels of y (m,) are usable: flag set, finite, in the physical range."""
        ok = np.isfinite(y) & (y >= self._lo) & (y <= self._hi)
        return ok if valid is None else ok & np.asarray(valid, dtype=bool)

    # -- one sample -------------------------------------------------------------------
    def step(self, t, y, valid=None, u=None):
        """Filter one sample.

        Parameters
        ----------
        t : float
            Sample time (s), increasing.
        y : ndarray (m,)
            Measurements in ``model.channels`` order (units of each channel).
        valid : ndarray of bool (m,), optional
            Validity flags (default all true); NaN or out-of-range values are invalid too.
        u : ndarray (2,), optional
            ``[a_x, a_y]`` (m/s^2) at this sample, held over the next step; NaN or None
            keeps the last valid value.

        Returns
        -------
        EstimateSample

        Raises
        ------
        ParameterError
            ``t`` not finite or not after the previous sample, or y of the wrong size.
        """
        y = np.asarray(y, dtype=float)
        if y.shape != (self.m,):
            raise ParameterError(f'measurement must have {self.m} values '
                                 f'{list(self.model.channels)}, got shape {y.shape}')
        if not np.isfinite(t) or (self.t is not None and t <= self.t):
            raise ParameterError(f'sample time {t!r} s must be finite and after the previous '
                                 f'one ({self.t!r} s)')
        reset = ''
        if self.t is not None and t - self.t > self.opt.max_gap_s:
            self.restart('gap')
            reset = 'gap'
        ok = self.valid_mask(y, valid)
        self.dropped += ~ok
        nominal = True
        if self.t is not None:
            ad, bd, qd, nominal = self._transition(t - self.t)
            self.x = ad @ self.x + bd @ self.u
            if not self.steady or not nominal or not ok.all():
                if self.steady:          # leave the steady state from its covariance
                    self.P = self.P_ss_post.copy()
                self.P = ad @ self.P @ ad.T + qd
                self.steady = False
        if u is not None:
            u = np.asarray(u, dtype=float)
            self.u = np.where(np.isfinite(u), u, self.u)
        nu = np.full(self.m, np.nan)
        nis, dof = np.nan, int(ok.sum())
        if dof:
            pred = self.C @ self.x + self.D @ self.u
            nu_all = y - pred
            nu[ok] = nu_all[ok]
            if self.steady:
                self.x = self.x + self.K_ss @ nu_all
                nis = float(nu_all @ self.S_ss_inv @ nu_all)
            else:
                nis, K = self._joseph(nu_all[ok], ok)
                if ok.all() and nominal and np.linalg.norm(K - self.K_ss) <= \
                        self.opt.converge_tol * self._k_norm:
                    self.steady = True
            self.innov_sq[ok] += nu[ok] ** 2
            self.innov_n[ok] += 1
            self.last_valid_t = t
        self._divergence(nis, dof)
        if self._high >= self.opt.divergence_samples:
            self.restart('divergence')
            reset = 'divergence'
        zg = self.x[14:18].copy()
        zgd = np.zeros(4) if self._zg_prev is None or self.t is None else \
            (zg - self._zg_prev) / (t - self.t)
        self._zg_prev, self.t = zg, t
        pd = self._pd_ss.copy() if self.steady else np.diag(self.P).copy()
        return EstimateSample(t, self.x.copy(), zgd, pd, nis, dof, nu, ok, self.steady, reset)

    def _joseph(self, nu, ok):
        H = self.C[ok]
        R = self.R[np.ix_(ok, ok)]
        PHt = self.P @ H.T
        S = H @ PHt + R
        cho = cho_factor(S)
        K = cho_solve(cho, PHt.T).T
        self.x = self.x + K @ nu
        ikh = np.eye(len(self.P)) - K @ H
        P = ikh @ self.P @ ikh.T + K @ R @ K.T
        self.P = 0.5 * (P + P.T)
        return float(nu @ cho_solve(cho, nu)), K

    def _divergence(self, nis, dof):
        if dof and nis > self.opt.divergence_nis * dof:
            self._high += 1
        else:
            self._high = 0

    # -- statistics -------------------------------------------------------------------
    def innovation_rms(self):
        """RMS innovation per channel (model order) since the start; NaN if never valid."""
        with np.errstate(invalid='ignore', divide='ignore'):
            return np.sqrt(self.innov_sq / self.innov_n)
