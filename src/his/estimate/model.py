"""The estimator's plant: the 7-DOF car plus road and sensor-bias states, as state space.

State vector ``x`` (n = 29), SI units, ISO 8855 signs, the VehicleState convention:

=========  =====================================================================
index      state
=========  =====================================================================
0..6       q = [z_s (m), theta (rad, + nose down), phi (rad, + left up), z_u1..4 (m)]
7..13      q_dot (m/s, rad/s)
14..17     z_g: road elevation under wheels 1..4 (FL, FR, RL, RR) (m)
18         bias of ``accel_vertical`` (m/s^2)
19..22     bias of ``hub_accel_1..4`` (m/s^2)
23, 24     bias of ``roll_rate``, ``pitch_rate`` (rad/s)
25..28     disturbance: strut forces 1..4 between body and wheel (N, + pushes them apart)
=========  =====================================================================

Continuous model (thesis eqs 3.4-3.8 plus the stated road and bias models):

- body-wheel: ``X' = A X + B z_g + B_u u + [0; M^-1] w_f`` with the 7-DOF ``A, B`` of
  :meth:`his.models.linear.LinearVehicleModel.state_space`, the overturning moment of the
  weight ``m_s g h_s phi`` (a negative roll stiffness, as in :class:`his.models.car10dof.
  Car10DOF` with ``roll_gravity``), and the measured planar accelerations as known inputs
  ``u = [a_x, a_y]``: pitch moment ``-h_cg m_s a_x`` and roll moment ``h_s m_s a_y`` (the
  D9-D10 body moments of the 10-DOF car without the jacking forces). ``w_f`` is white
  generalised-force noise (model error) of two-sided density ``force_noise`` (N^2/Hz ...).
- disturbance: the suspension forces the linear model does not know (an active or passive
  HIS, the servo's actuator forces, the jacking forces through the roll centres) as four
  strut forces ``d`` acting on the body at the corners (``L d``) and on the wheels
  (``-d``), each a leaky random walk ``d' = -d / tau_dist + w_d`` (density
  ``disturbance_noise``): a disturbance observer.
- road: ``z_g' = -z_g / tau_road + w_g``, an integrated white noise (leaky). For an
  ISO 8608 road of waviness 2 at speed v the temporal PSD of z_g' is flat, one-sided
  ``4 pi^2 n0^2 G_d(n0) v`` (m^2/s^2/Hz), i.e. two-sided ``2 pi^2 n0^2 G_d(n0) v``: that is
  the density of ``w_g`` (:func:`road_noise_density`). On a four-post rig the road is the
  post positions: ``post_position_i`` is then measured as ``z_g`` (LVDT noise).
- biases: first-order Gauss-Markov ``b' = -b / tau_bias + w_b`` with ``w_b`` of density
  ``bias_drift^2`` (the sensor model's random walk, :mod:`his.sensors.models`).

Measurements (channel names of the CSV format, :mod:`his.sensors.csvfmt`):
``deflection_i = L^T q_body - z_ui``; ``accel_vertical = z_s'' + b``; ``hub_accel_i =
z_ui'' + b``; ``roll_rate = phi' + b``; ``pitch_rate = theta' + b``; ``post_position_i =
z_g,i``. The accelerations are rows of the state equation, so they carry ``B_u u`` as a
feed-through.
"""

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from his.errors import ParameterError
from his.models import build_model
from his.models.car10dof import DEFAULTS_10DOF
from his.road.iso8608 import CLASS_GD_N0, N0
from his.sensors.models import DEFAULT_SPECS, G, channel_kind

N_Q = 7
N_X = 29
I_Q, I_QD, I_ZG, I_BIAS = slice(0, 7), slice(7, 14), slice(14, 18), slice(18, 25)
I_DIST = slice(25, 29)
STATE_NAMES = ('z_s', 'theta', 'phi', 'z_u1', 'z_u2', 'z_u3', 'z_u4',
               'z_s_dot', 'theta_dot', 'phi_dot', 'z_u1_dot', 'z_u2_dot', 'z_u3_dot',
               'z_u4_dot', 'z_g1', 'z_g2', 'z_g3', 'z_g4',
               'bias_accel_vertical', 'bias_hub_accel_1', 'bias_hub_accel_2',
               'bias_hub_accel_3', 'bias_hub_accel_4', 'bias_roll_rate', 'bias_pitch_rate',
               'dist_strut_force_1', 'dist_strut_force_2', 'dist_strut_force_3',
               'dist_strut_force_4')
#: Channels the filter measures, in the order of its measurement vector.
MEASURED_CHANNELS = (*(f'deflection_{i}' for i in range(1, 5)),
                     *(f'hub_accel_{i}' for i in range(1, 5)),
                     'accel_vertical', 'roll_rate', 'pitch_rate',
                     *(f'post_position_{i}' for i in range(1, 5)))
#: Channels the filter takes as known inputs u (held over a step).
INPUT_CHANNELS = ('accel_longitudinal', 'accel_lateral')
#: Channels of the format it does not use (the circuit pressures need a hydraulic model).
UNUSED_CHANNELS = ('circuit_pressure_1', 'circuit_pressure_2')
_BIAS_OF = {'accel_vertical': 18, **{f'hub_accel_{i}': 18 + i for i in range(1, 5)},
            'roll_rate': 23, 'pitch_rate': 24}


def road_noise_density(road_class, speed_mps):
    """Two-sided density of the road rate ``w_g`` (m^2/s) for an ISO 8608 class at a speed.

    ``2 pi^2 n0^2 G_d(n0) v`` (waviness 2; :mod:`his.road.iso8608` for G_d(n0), n0).
    """
    if road_class not in CLASS_GD_N0:
        raise ParameterError(f'road_class {road_class!r}; expected one of {sorted(CLASS_GD_N0)}')
    if not (np.isfinite(speed_mps) and speed_mps >= 0):
        raise ParameterError(f'road speed {speed_mps!r} m/s must be finite and >= 0')
    return 2 * np.pi ** 2 * N0 ** 2 * CLASS_GD_N0[road_class] * speed_mps


@dataclass(frozen=True)
class EstimatorConfig:
    """Tuning of the estimator (SI units).

    Attributes
    ----------
    dt_s : float
        Nominal sample step (s) of the steady-state gain.
    road_class, road_speed_mps : str, float
        ISO 8608 class and speed of the road model (:func:`road_noise_density`). On a rig
        with post positions the posts measure z_g and this only sets how fast it may move.
    tau_road_s, tau_bias_s, tau_dist_s : float
        Leak time constants of the road, bias and disturbance states (s). The road's
        0.7 s is ``1 / (2 pi n_min v)``: ISO 8608's band starts at n_min = 0.011
        cycles/m, so at 20 m/s the road holds nothing below 0.22 Hz.
    disturbance_noise : float
        Density of each strut-force disturbance's rate (N^2/s).
    force_noise : tuple of 3 float
        Model-error force densities (two-sided) on the body heave (N^2/Hz), on pitch and
        roll (N^2 m^2/Hz), and on each wheel (N^2/Hz).
    model_error : dict
        Per channel kind, an rms model error (unit of the channel) added to the sensor
        noise in R: what the 7-DOF model misses of the real car (tyre nonlinearity,
        jacking forces, anti-alias delay). 0 for a filter on its own linear plant.
    sensor_specs : dict
        Channel kind -> :class:`his.sensors.models.SensorSpec` for noise and bias levels
        (default :data:`his.sensors.models.DEFAULT_SPECS`).
    planar_inputs : bool
        Use ``accel_longitudinal`` / ``accel_lateral`` as known inputs.
    roll_gravity : bool
        Include ``m_s g h_s phi`` in the roll stiffness.
    """

    dt_s: float = 1e-3
    road_class: str = 'C'
    road_speed_mps: float = 20.0
    tau_road_s: float = 0.7
    tau_bias_s: float = 100.0
    tau_dist_s: float = 1.0
    disturbance_noise: float = 3000.0 ** 2
    force_noise: tuple = (200.0 ** 2, 200.0 ** 2, 100.0 ** 2)
    model_error: dict = field(default_factory=lambda: {
        'deflection': 20e-6, 'body_accel': 0.05, 'hub_accel': 0.5, 'gyro': 1e-3})
    sensor_specs: dict = field(default_factory=lambda: dict(DEFAULT_SPECS))
    planar_inputs: bool = True
    roll_gravity: bool = True

    def __post_init__(self):
        if not (np.isfinite(self.dt_s) and 0 < self.dt_s <= 0.1):
            raise ParameterError(f'estimator dt_s = {self.dt_s!r} s must be in (0, 0.1]')
        if not (np.isfinite(self.disturbance_noise) and self.disturbance_noise >= 0):
            raise ParameterError(f'estimator disturbance_noise = {self.disturbance_noise!r} '
                                 'N^2/s must be finite and >= 0')
        for key in ('tau_road_s', 'tau_bias_s', 'tau_dist_s'):
            v = getattr(self, key)
            if not (np.isfinite(v) and v > 0):
                raise ParameterError(f'estimator {key} = {v!r} s must be finite and > 0')
        if len(self.force_noise) != 3 or not all(np.isfinite(f) and f >= 0
                                                 for f in self.force_noise):
            raise ParameterError(f'estimator force_noise = {self.force_noise!r} must be 3 '
                                 'finite densities >= 0')
        for kind, v in self.model_error.items():
            if kind not in DEFAULT_SPECS or not (np.isfinite(v) and v >= 0):
                raise ParameterError(f'estimator model_error[{kind!r}] = {v!r}: kind must be '
                                     f'one of {sorted(DEFAULT_SPECS)}, value finite >= 0')
        road_noise_density(self.road_class, self.road_speed_mps)


class EstimatorModel:
    """Continuous and discrete state space of the estimator for one vehicle.

    Parameters
    ----------
    vehicle : VehicleParams
        A ``full_car`` set.
    channels : sequence of str
        The measured channels present (a subset of :data:`MEASURED_CHANNELS`), in any
        order; the measurement vector follows :data:`MEASURED_CHANNELS` order.
    config : EstimatorConfig, optional
    """

    def __init__(self, vehicle, channels, config=None):
        self.config = cfg = config or EstimatorConfig()
        if vehicle.layout != 'full_car':
            raise ParameterError(f'vehicle {vehicle.name!r} has layout {vehicle.layout}; the '
                                 'estimator needs a full_car set (7-DOF)')
        unknown = sorted(set(channels) - set(MEASURED_CHANNELS))
        if unknown:
            raise ParameterError(f'estimator channel(s) {unknown} unknown; expected any of '
                                 f'{list(MEASURED_CHANNELS)}')
        self.channels = tuple(c for c in MEASURED_CHANNELS if c in channels)
        if not self.channels:
            raise ParameterError('the estimator needs at least one measured channel')
        self.vehicle = vehicle
        self.linear = lin = build_model(vehicle)
        a7, b7 = lin.state_space()
        m_s = vehicle['m_s']
        h_s = float(vehicle.get('h_s', 0.0) or 0.0)
        h_cg = float(vehicle.get('h_cg') or DEFAULTS_10DOF['h_cg'])
        minv = np.linalg.inv(lin.M)
        if cfg.roll_gravity:       # + m_s g h_s phi on the roll DOF: a negative stiffness
            a7[7:, 2] += minv[:, 2] * m_s * G * h_s
        f_u = np.zeros((N_Q, 2))
        if cfg.planar_inputs:
            f_u[1, 0] = -h_cg * m_s        # pitch moment of a_x (nose down when braking)
            f_u[2, 1] = h_s * m_s          # roll moment of a_y (left up in a left turn)
        a = np.zeros((N_X, N_X))
        a[:14, :14] = a7
        a[:14, I_ZG] = b7
        a[I_ZG, I_ZG] = -np.eye(4) / cfg.tau_road_s
        a[I_BIAS, I_BIAS] = -np.eye(7) / cfg.tau_bias_s
        strut = np.vstack([lin.L, -np.eye(4)])          # generalised force of strut forces
        a[7:14, I_DIST] = minv @ strut
        a[I_DIST, I_DIST] = -np.eye(4) / cfg.tau_dist_s
        b_u = np.zeros((N_X, 2))
        b_u[7:14] = minv @ f_u
        # white noise inputs: generalised forces (7), road rates (4), bias drifts (7),
        # disturbance rates (4)
        g = np.zeros((N_X, 22))
        g[7:14, :7] = minv
        g[I_ZG, 7:11] = np.eye(4)
        g[I_BIAS, 11:18] = np.eye(7)
        g[I_DIST, 18:22] = np.eye(4)
        fn = cfg.force_noise
        qw = [fn[0], fn[1], fn[1], fn[2], fn[2], fn[2], fn[2]]
        qw += [road_noise_density(cfg.road_class, cfg.road_speed_mps)] * 4
        qw += [self.spec(c).bias_drift ** 2 for c in _BIAS_OF]
        qw += [cfg.disturbance_noise] * 4
        self.A, self.B_u, self.Qc = a, b_u, g @ np.diag(qw) @ g.T
        self.C, self.D, self.R_diag = self._measurement(lin, a, b_u)
        self.x0, self.P0 = self._initial()

    def spec(self, channel):
        """The sensor spec of a channel (noise, bias, range)."""
        return self.config.sensor_specs[channel_kind(channel)]

    def _measurement(self, lin, a, b_u):
        cfg, rows, d, r = self.config, [], [], []
        for ch in self.channels:
            row, drow = np.zeros(N_X), np.zeros(2)
            kind, idx = ch.rsplit('_', 1) if ch[-1].isdigit() else (ch, None)
            if kind == 'deflection':
                i = int(idx) - 1
                row[0:3], row[3 + i] = lin.L[:, i], -1.0
            elif kind == 'hub_accel':
                row[:], drow[:] = a[10 + int(idx) - 1], b_u[10 + int(idx) - 1]
            elif kind == 'accel_vertical':
                row[:], drow[:] = a[7], b_u[7]
            elif kind == 'roll_rate':
                row[9] = 1.0
            elif kind == 'pitch_rate':
                row[8] = 1.0
            elif kind == 'post_position':
                row[14 + int(idx) - 1] = 1.0
            if ch in _BIAS_OF:
                row[_BIAS_OF[ch]] += 1.0
            spec = self.spec(ch)
            fs = 1.0 / cfg.dt_s
            band = min(spec.bandwidth_hz, fs / 2) if spec.antialias_order else fs / 2
            var = spec.noise_density ** 2 * band + spec.resolution ** 2 / 12
            var += cfg.model_error.get(channel_kind(ch), 0.0) ** 2
            rows.append(row)
            d.append(drow)
            r.append(max(var, 1e-30))
        return np.array(rows), np.array(d), np.array(r)

    def _initial(self):
        """Start at static equilibrium; P0 = a generous spread, biases at their spec."""
        x0 = np.zeros(N_X)
        p0 = np.concatenate([[0.05, 0.05, 0.05], [0.05] * 4, [0.5] * 7, [0.05] * 4,
                             [max(self.spec(c).bias_std, 1e-6) for c in _BIAS_OF],
                             [500.0] * 4]) ** 2
        return x0, np.diag(p0)

    def discretize(self, dt):
        """``(Ad, Bd, Qd)`` for a step dt (s): zero-order hold on u, Van Loan for Qd.

        Returns
        -------
        Ad : ndarray (29, 29)
        Bd : ndarray (29, 2)
        Qd : ndarray (29, 29), symmetric
        """
        n = N_X
        big = np.zeros((2 * n, 2 * n))
        big[:n, :n] = -self.A
        big[:n, n:] = self.Qc
        big[n:, n:] = self.A.T
        e = expm(big * dt)
        ad = e[n:, n:].T
        qd = ad @ e[:n, n:]
        aug = np.zeros((n + 2, n + 2))
        aug[:n, :n], aug[:n, n:] = self.A, self.B_u
        bd = expm(aug * dt)[:n, n:]
        return ad, bd, 0.5 * (qd + qd.T)
