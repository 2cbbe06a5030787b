"""Fixed-step simulation of a linear vehicle model driven by a road.

The model ``X' = A X + B x_g(t)`` is integrated with the classical fourth-order
Runge-Kutta method at a fixed step (default 1 ms), the road evaluated at t, t + h/2 and
t + h. The same :class:`LinearPlant` runs inside ``plant_node`` and offline, so a run is
reproducible sample for sample.
"""

from dataclasses import dataclass

import numpy as np

from his.errors import DimensionError, ParameterError

GRAVITY = 9.80665  # m/s^2


@dataclass(frozen=True)
class PlantSample:
    """One plant sample (SI units; arrays in the model's coordinate/wheel order).

    Attributes
    ----------
    index : int
        0-based sample counter.
    t : float
        Simulated time (s).
    X : ndarray, shape (2n,)
        State ``[q, q_dot]``.
    X_dot : ndarray, shape (2n,)
        State derivative ``[q_dot, q_ddot]``.
    z_g, z_g_dot : ndarray, shape (n_w,)
        Road elevation (m) and rate (m/s).
    """

    index: int
    t: float
    X: np.ndarray
    X_dot: np.ndarray
    z_g: np.ndarray
    z_g_dot: np.ndarray


class LinearPlant:
    """A linear vehicle model on a road, stepped at a fixed rate.

    Parameters
    ----------
    model : LinearVehicleModel
    road : callable
        ``road(t) -> (z_g, z_g_dot)``, see :mod:`his.road`.
    dt : float
        Step (s), in (0, 0.01].
    x0 : array_like, shape (2n,), optional
        Initial state (default: rest at static equilibrium).
    """

    def __init__(self, model, road, dt=1e-3, x0=None):
        if not (np.isfinite(dt) and 0 < dt <= 0.01):
            raise ParameterError(f'plant step dt = {dt!r} s must be in (0, 0.01] s')
        self.model, self.road, self.dt = model, road, float(dt)
        self.A, self.B = model.state_space()
        n2 = 2 * model.n
        self.X = np.zeros(n2) if x0 is None else np.asarray(x0, dtype=float).copy()
        if self.X.shape != (n2,) or not np.all(np.isfinite(self.X)):
            raise DimensionError(
                f'initial state x0 must be {n2} finite values, got {np.shape(x0)}')
        zg, _ = road(0.0)
        if np.shape(zg) != (model.n_wheels,):
            raise DimensionError(f'road gives {np.shape(zg)} elevations for a model with '
                                 f'{model.n_wheels} wheels')
        self.index = 0

    @property
    def t(self):
        return self.index * self.dt

    def _f(self, X, t):
        zg, _ = self.road(t)
        return self.A @ X + self.B @ zg

    def sample(self):
        """The current sample (does not advance)."""
        t = self.t
        zg, zgd = self.road(t)
        return PlantSample(self.index, t, self.X.copy(), self.A @ self.X + self.B @ zg, zg, zgd)

    def step(self):
        """Advance one step and return the new sample."""
        h, t, X = self.dt, self.t, self.X
        k1 = self._f(X, t)
        k2 = self._f(X + 0.5 * h * k1, t + 0.5 * h)
        k3 = self._f(X + 0.5 * h * k2, t + 0.5 * h)
        k4 = self._f(X + h * k3, t + h)
        self.X = X + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.index += 1
        return self.sample()

    def measurement(self, s):
        """The sensor set of ``SuspensionMeasurement`` for a sample, as plain arrays.

        Returns
        -------
        dict
            ``deflection`` (n_w,) m (+ extension), ``hub_accel`` (n_w,) m/s^2,
            ``accel_vertical`` m/s^2 (CG, gravity removed), ``roll_rate``, ``pitch_rate``
            rad/s (NaN when the model lacks that DOF).
        """
        m = self.model
        n = m.n
        q, qd, qdd = s.X[:n], s.X[n:], s.X_dot[n:]
        dofs = list(m.body_dofs)
        rate = {d: (qd[dofs.index(d)] if d in dofs else np.nan) for d in ('theta', 'phi')}
        return {
            'deflection': m.corner_deflection(q),
            'hub_accel': qdd[m.n_body:].copy(),
            'accel_vertical': float(qdd[0]),
            'roll_rate': float(rate['phi']),
            'pitch_rate': float(rate['theta']),
        }


def simulate(model, road, duration, dt=1e-3, x0=None):
    """Run a plant for ``duration`` seconds and stack its samples.

    Returns
    -------
    dict of ndarray
        ``t`` (N,), ``X`` (N, 2n), ``X_dot`` (N, 2n), ``z_g`` (N, n_w), ``z_g_dot`` (N, n_w),
        with N = round(duration / dt) + 1 (the initial sample included).
    """
    plant = LinearPlant(model, road, dt, x0)
    steps = int(round(duration / dt))
    if steps < 1:
        raise ParameterError(f'duration {duration!r} s must be at least one step of {dt} s')
    samples = [plant.sample()] + [plant.step() for _ in range(steps)]
    return {
        't': np.array([s.t for s in samples]),
        'X': np.array([s.X for s in samples]),
        'X_dot': np.array([s.X_dot for s in samples]),
        'z_g': np.array([s.z_g for s in samples]),
        'z_g_dot': np.array([s.z_g_dot for s in samples]),
    }
