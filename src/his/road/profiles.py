"""Road elevation under each wheel as a function of time.

A road object is called as ``road(t)`` and returns ``(z_g, z_g_dot)``, each of shape
(n_w,), in m and m/s (+z up), in the model's wheel order. Wheels travel over the road
profile at the vehicle speed; a wheel at longitudinal position x_i (m, from the CG)
reaches a feature ``(x_front - x_i) / v`` after the front wheels.
"""

import numpy as np

from his.errors import ParameterError

TRACKS = ('left', 'right', 'both')


def bump_profile(x, height, width):
    """Isolated irregularity of eq 3.17 and its slope.

    ``r(x) = a/2 (1 - cos(2 pi x / b))`` for ``0 <= x <= b``, else 0.

    Parameters
    ----------
    x : array_like
        Distance along the road from the start of the feature (m).
    height : float
        a (m); negative for a pothole.
    width : float
        b (m), > 0.

    Returns
    -------
    r, dr_dx : ndarray
        Elevation (m) and slope (-), same shape as x.
    """
    x = np.asarray(x, dtype=float)
    inside = (x >= 0.0) & (x <= width)
    arg = 2 * np.pi * x / width
    r = np.where(inside, 0.5 * height * (1 - np.cos(arg)), 0.0)
    slope = np.where(inside, np.pi * height / width * np.sin(arg), 0.0)
    return r, slope


def _track_mask(wheel_y, track):
    if track not in TRACKS:
        raise ParameterError(f'road track {track!r} unknown; expected one of {TRACKS}')
    y = np.asarray(wheel_y, dtype=float)
    if track == 'both':
        return np.ones_like(y, dtype=bool)
    mask = y > 0 if track == 'left' else y < 0
    if not mask.any():
        raise ParameterError(f'road track {track!r}: the model has no {track} wheels')
    return mask


class FlatRoad:
    """Level road: z_g = 0."""

    def __init__(self, n_wheels):
        self.n_wheels = n_wheels

    def __call__(self, t):
        z = np.zeros(self.n_wheels)
        return z, z.copy()

    @property
    def end_time(self):
        return 0.0


class BumpRoad:
    """A bump (height > 0) or pothole (height < 0) of eq 3.17 met at constant speed.

    Parameters
    ----------
    wheel_x, wheel_y : array_like, shape (n_w,)
        Wheel positions from the CG (m), x forward, y left.
    height : float
        a (m), non-zero, |a| <= 0.5 m.
    width : float
        b (m), in (0, 20].
    speed : float
        Vehicle speed (m/s), > 0.
    start : float
        Distance from the front axle to the start of the feature at t = 0 (m), >= 0.
    track : {'left', 'right', 'both'}
        Which wheels meet the feature.
    """

    def __init__(self, wheel_x, wheel_y, *, height, width, speed, start=1.0, track='both'):
        for key, val, ok, what in (
                ('height_m', height, np.isfinite(height) and 0 < abs(height) <= 0.5,
                 'non-zero and |a| <= 0.5 m'),
                ('width_m', width, np.isfinite(width) and 0 < width <= 20.0, 'in (0, 20] m'),
                ('speed_mps', speed, np.isfinite(speed) and 0 < speed <= 70.0, 'in (0, 70] m/s'),
                ('start_m', start, np.isfinite(start) and start >= 0, '>= 0 m')):
            if not ok:
                raise ParameterError(f'road {key} = {val!r} must be {what}')
        self.wheel_x = np.asarray(wheel_x, dtype=float)
        self.mask = _track_mask(wheel_y, track)
        self.height, self.width, self.speed, self.start = height, width, speed, start
        self._lag = self.wheel_x.max() - self.wheel_x   # distance behind the front axle (m)

    def __call__(self, t):
        s = self.speed * t - self.start - self._lag
        r, slope = bump_profile(s, self.height, self.width)
        return np.where(self.mask, r, 0.0), np.where(self.mask, slope * self.speed, 0.0)

    @property
    def end_time(self):
        """Time (s) at which the last wheel leaves the feature."""
        return (self.start + self._lag.max() + self.width) / self.speed


class SineRoad:
    """Per-wheel sines with optional white noise (eq 3.18).

    ``z_g,i(t) = A_i sin(2 pi f t + p_i) + w_i(t)``, w_i zero-mean Gaussian with standard
    deviation sigma_i, drawn once per time step ``dt`` (zero-order hold) from a seeded
    generator, so runs are reproducible.

    Parameters
    ----------
    amplitude : array_like, shape (n_w,)
        A_i (m), |A_i| <= 0.2 m.
    frequency : float
        f (Hz), in [0, 100].
    phase : array_like, shape (n_w,), optional
        p_i (rad).
    noise_std : float or array_like, optional
        sigma_i (m), >= 0.
    dt : float
        Noise hold time (s), the plant step.
    seed : int
    """

    def __init__(self, amplitude, frequency, phase=None, noise_std=0.0, dt=1e-3, seed=0):
        self.amplitude = np.asarray(amplitude, dtype=float)
        n = self.amplitude.size
        self.phase = np.zeros(n) if phase is None else np.asarray(phase, dtype=float)
        noise_std = np.asarray(noise_std, dtype=float)
        if noise_std.ndim > 1 or noise_std.size not in (1, n):
            raise ParameterError(
                f'road noise_std_m needs 1 or {n} values, got {noise_std.tolist()}')
        self.noise_std = np.broadcast_to(noise_std, (n,)).copy()
        if self.amplitude.ndim != 1 or self.phase.shape != (n,):
            raise ParameterError(f'road amplitude_m and phase_rad need one value per wheel; got '
                                 f'{self.amplitude.shape} and {self.phase.shape}')
        if not (np.all(np.isfinite(self.amplitude)) and np.all(np.abs(self.amplitude) <= 0.2)):
            raise ParameterError(f'road amplitude_m = {self.amplitude.tolist()} must be finite '
                                 f'with |A| <= 0.2 m')
        if not (np.isfinite(frequency) and 0 <= frequency <= 100):
            raise ParameterError(f'road frequency_hz = {frequency!r} must be in [0, 100] Hz')
        if not (np.all(np.isfinite(self.noise_std)) and np.all(self.noise_std >= 0)):
            raise ParameterError(f'road noise_std_m = {noise_std!r} must be finite and >= 0')
        if not dt > 0:
            raise ParameterError(f'noise hold time dt = {dt!r} must be > 0 s')
        self.frequency, self.dt, self.seed = float(frequency), float(dt), int(seed)
        self._rng = np.random.default_rng(self.seed)
        self._noise_k, self._noise = -1, np.zeros(n)
        self._prev_noise = np.zeros(n)

    def _noise_at(self, t):
        k = int(np.floor(t / self.dt + 1e-9))
        while self._noise_k < k:
            self._prev_noise = self._noise
            self._noise = self._rng.standard_normal(self.amplitude.size) * self.noise_std
            self._noise_k += 1
        return self._noise, (self._noise - self._prev_noise) / self.dt

    def __call__(self, t):
        w = 2 * np.pi * self.frequency
        arg = w * t + self.phase
        z = self.amplitude * np.sin(arg)
        zd = self.amplitude * w * np.cos(arg)
        if np.any(self.noise_std > 0):
            noise, noise_rate = self._noise_at(t)
            z, zd = z + noise, zd + noise_rate
        return z, zd

    @property
    def end_time(self):
        return 0.0


def road_from_config(cfg, model, dt):
    """Build a road from a plain mapping (the ``road.*`` parameters of the plant).

    Keys: ``type`` in {'flat', 'bump', 'pothole', 'sine'}; bump/pothole: ``height_m``,
    ``width_m``, ``speed_mps``, ``start_m``, ``track``; sine: ``amplitude_m`` (per wheel),
    ``frequency_hz``, ``phase_rad`` (per wheel), ``noise_std_m``, ``seed``.
    """
    kind = cfg.get('type', 'flat')
    if kind == 'flat':
        return FlatRoad(model.n_wheels)
    if kind in ('bump', 'pothole'):
        height = float(cfg.get('height_m', 0.1 if kind == 'bump' else -0.05))
        if kind == 'pothole' and height > 0:
            height = -height
        return BumpRoad(model.wheel_x, model.wheel_y, height=height,
                        width=float(cfg.get('width_m', 0.2)), speed=float(cfg['speed_mps']),
                        start=float(cfg.get('start_m', 1.0)), track=cfg.get('track', 'both'))
    if kind == 'sine':
        amp = cfg.get('amplitude_m', [0.0] * model.n_wheels)
        phase = cfg.get('phase_rad') or None
        return SineRoad(amp, float(cfg.get('frequency_hz', 1.0)), phase,
                        cfg.get('noise_std_m', 0.0), dt=dt, seed=int(cfg.get('seed', 0)))
    raise ParameterError(
        f"road type {kind!r} unknown; expected 'flat', 'bump', 'pothole' or 'sine'")
