"""The estimator over recorded channels (a CSV file, a bag, a simulated run), and the MEM on
its estimates.

The same :class:`his.estimate.kalman.KalmanEstimator` the node steps at 1 kHz runs here
sample by sample; only the transport differs.
"""

from dataclasses import dataclass

import numpy as np

from his.errors import ParameterError
from his.estimate.kalman import FilterOptions, KalmanEstimator
from his.estimate.model import (
    INPUT_CHANNELS,
    MEASURED_CHANNELS,
    N_X,
    EstimatorConfig,
    EstimatorModel,
)
from his.mem import MotionModeEnergy
from his.sensors.models import G

#: Accelerometer channels checked for a gravity or g-unit static level.
ACCEL_CHANNELS = ('accel_vertical', 'accel_lateral', 'accel_longitudinal',
                  *(f'hub_accel_{i}' for i in range(1, 5)))


def check_static_level(t, channels, rest_s=0.2):
    """Accelerations must be kinematic m/s^2, 0 at rest: a static level near +-g (specific
    force in m/s^2) or near +-1 (specific force in g) is a unit error, named per channel.

    The static level is the median of the first ``rest_s`` seconds (at least 20 samples):
    a logger starts with the car at rest.

    Raises
    ------
    ParameterError
        Naming the channel and the level found.
    """
    t = np.asarray(t, dtype=float)
    n = max(20, int(np.searchsorted(t, t[0] + rest_s)))
    for name in ACCEL_CHANNELS:
        y = channels.get(name)
        if y is None or np.all(np.isnan(y[:n])):
            continue
        level = float(np.nanmedian(y[:n]))
        if abs(abs(level) - G) < 0.5:
            raise ParameterError(f'column {name}: static level {level:.3f} reads like specific '
                                 'force in m/s^2 (gravity not removed); expected kinematic '
                                 'acceleration in m/s^2, 0 at rest')
        if abs(abs(level) - 1.0) < 0.1:
            raise ParameterError(f'column {name}: static level {level:.3f} reads like specific '
                                 'force in g; expected kinematic acceleration in m/s^2, 0 at '
                                 'rest')


@dataclass
class EstimateSeries:
    """The filter's output over N samples (SI units, VehicleState convention).

    Attributes
    ----------
    t : ndarray (N,)
    q, q_dot : ndarray (N, 7)
    z_g, z_g_dot : ndarray (N, 4)
    x : ndarray (N, 29)
        Full state (:mod:`his.estimate.model` layout).
    p_diag : ndarray (N, 29)
    nis : ndarray (N,)
    dof : ndarray of int (N,)
    steady : ndarray of bool (N,)
    channels : tuple of str
        The measured channels, in the order of ``innovation_rms`` and ``dropped``.
    innovation_rms : ndarray (m,)
    dropped : ndarray of int (m,)
        Invalid samples per channel.
    resets : dict of str -> int
    """

    t: np.ndarray
    q: np.ndarray
    q_dot: np.ndarray
    z_g: np.ndarray
    z_g_dot: np.ndarray
    x: np.ndarray
    p_diag: np.ndarray
    nis: np.ndarray
    dof: np.ndarray
    steady: np.ndarray
    channels: tuple
    innovation_rms: np.ndarray
    dropped: np.ndarray
    resets: dict

    @property
    def X(self):
        """``[q, q_dot]`` (N, 14), the MEM's state."""
        return np.concatenate([self.q, self.q_dot], axis=1)


def estimate_channels(t, channels, vehicle, config=None, options=None):
    """Run the filter over recorded channels.

    Parameters
    ----------
    t : ndarray (N,)
        Sample times (s), increasing.
    channels : dict of str -> ndarray (N,)
        Channel name (CSV format, :mod:`his.sensors.csvfmt`) -> samples; NaN = invalid.
        Channels the filter does not use (circuit pressures, sill accelerometers) are
        ignored; ``accel_longitudinal`` / ``accel_lateral`` are its known inputs.
    vehicle : VehicleParams
    config : EstimatorConfig, optional
        ``dt_s`` defaults to the median step of ``t``.
    options : FilterOptions, optional

    Returns
    -------
    EstimateSeries
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or len(t) < 2:
        raise ParameterError(f'time must be a vector of at least 2 samples, got {t.shape}')
    for name, y in channels.items():
        if np.shape(y) != t.shape:
            raise ParameterError(f'channel {name} has shape {np.shape(y)}, time has {t.shape}')
    present = [c for c in MEASURED_CHANNELS
               if c in channels and not np.all(np.isnan(channels[c]))]
    if not present:
        raise ParameterError(f'no measured channel in {sorted(channels)}; expected any of '
                             f'{list(MEASURED_CHANNELS)}')
    dt = float(np.median(np.diff(t)))
    if config is None:
        config = EstimatorConfig(dt_s=dt)
    kf = KalmanEstimator(EstimatorModel(vehicle, present, config), options or FilterOptions())
    Y = np.column_stack([np.asarray(channels[c], dtype=float) for c in kf.model.channels])
    U = np.column_stack([np.asarray(channels[c], dtype=float) if c in channels
                         else np.full(len(t), np.nan) for c in INPUT_CHANNELS])
    n = len(t)
    x = np.empty((n, N_X))
    pd = np.empty((n, N_X))
    zgd = np.empty((n, 4))
    nis, dof, steady = np.empty(n), np.empty(n, dtype=int), np.empty(n, dtype=bool)
    for k in range(n):
        s = kf.step(t[k], Y[k], u=U[k])
        x[k], pd[k], zgd[k] = s.x, s.p_diag, s.z_g_dot
        nis[k], dof[k], steady[k] = s.nis, s.dof, s.steady
    return EstimateSeries(t, x[:, :7], x[:, 7:14], x[:, 14:18], zgd, x, pd, nis, dof, steady,
                          kf.model.channels, kf.innovation_rms(), kf.dropped.copy(),
                          dict(kf.resets))


def mem_of_series(series, vehicle, mem=None):
    """The MEM (:class:`his.mem.MotionModeEnergy` of the vehicle's 7-DOF model) on an
    estimate series, with the estimated road. Returns ``(mem, MemResult)``."""
    mem = mem or MotionModeEnergy(EstimatorModel(vehicle, ['deflection_1']).linear)
    return mem, mem.compute(series.X, series.z_g)


def true_channels(linear, q7, q7_dot, q7_ddot, z_g=None, ax=None, ay=None):
    """The true signals of the measured channels of a body-wheel trajectory.

    Parameters
    ----------
    linear : LinearVehicleModel
        The 7-DOF model (corner geometry).
    q7, q7_dot, q7_ddot : ndarray (N, 7)
    z_g : ndarray (N, 4), optional
        Post positions (a four-post rig): adds ``post_position_1..4``.
    ax, ay : ndarray (N,), optional
        Planar accelerations (m/s^2): ``accel_longitudinal``, ``accel_lateral``.

    Returns
    -------
    dict of str -> ndarray (N,)
    """
    s = linear.corner_deflection(q7)
    out = {f'deflection_{i + 1}': s[:, i] for i in range(4)}
    out.update({f'hub_accel_{i + 1}': q7_ddot[:, 3 + i] for i in range(4)})
    out.update(accel_vertical=q7_ddot[:, 0], roll_rate=q7_dot[:, 2], pitch_rate=q7_dot[:, 1])
    if z_g is not None:
        out.update({f'post_position_{i + 1}': z_g[:, i] for i in range(4)})
    if ax is not None:
        out['accel_longitudinal'] = np.asarray(ax, dtype=float)
    if ay is not None:
        out['accel_lateral'] = np.asarray(ay, dtype=float)
    return out
