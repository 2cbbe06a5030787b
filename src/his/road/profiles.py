"""Road elevation under each wheel, as a function of time or of distance travelled.

Time roads are called as ``road(t)`` and return ``(z_g, z_g_dot)``, each of shape (n_w,),
in m and m/s (+z up), in the model's wheel order (four-post-rig inputs, the linear plant).

Position roads (the bump/pothole here, the ISO 8608 road of :mod:`his.road.iso8608`) also
have ``height(s)``: ``s`` (n_w,) is the distance (m) each wheel's contact point has
travelled along the path since t = 0, and the result is ``(z_g (n_w,) m, dz_ds (n_w,) -)``;
a simulation with a varying speed (braking, the 10-DOF car) multiplies dz_ds by each
contact point's speed. At t = 0 every wheel is at s = 0; a wheel at longitudinal position
x_i (m, from the CG) meets a feature ``x_front - x_i`` metres after the front wheels, so at
constant speed v the time road is ``height(v t)`` with ``z_g_dot = v dz_ds``.
"""

import numpy as np

from his.errors import ParameterError
from his.road.iso8608 import BAND, WAVINESS, Iso8608Road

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
    """Level road: z_g = 0.

    ``time_invariant = True``: the value does not depend on t, so a simulation may
    evaluate it once (:mod:`his.sim.car10dof_sim`).
    """

    time_invariant = True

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
    speed : float or None
        Vehicle speed (m/s), in (0, 70], for the time road ``road(t)``; None for a
        position-only road (``height(s)``; calling it by time is then an error).
    start : float
        Distance from the front axle to the start of the feature at t = 0 (m), >= 0.
    track : {'left', 'right', 'both'}
        Which wheels meet the feature.
    """

    def __init__(self, wheel_x, wheel_y, *, height, width, speed=None, start=1.0,
                 track='both'):
        checks = [('height_m', height, np.isfinite(height) and 0 < abs(height) <= 0.5,
                   'non-zero and |a| <= 0.5 m'),
                  ('width_m', width, np.isfinite(width) and 0 < width <= 20.0, 'in (0, 20] m'),
                  ('start_m', start, np.isfinite(start) and start >= 0, '>= 0 m')]
        if speed is not None:
            checks.append(('speed_mps', speed, np.isfinite(speed) and 0 < speed <= 70.0,
                           'in (0, 70] m/s'))
        for key, val, ok, what in checks:
            if not ok:
                raise ParameterError(f'road {key} = {val!r} must be {what}')
        self.wheel_x = np.asarray(wheel_x, dtype=float)
        self.mask = _track_mask(wheel_y, track)
        # ``bump_height`` is also kept as ``height_m``; ``height`` is the position method.
        self.height_m, self.width, self.speed, self.start = height, width, speed, start
        self._lag = self.wheel_x.max() - self.wheel_x   # distance behind the front axle (m)

    def height(self, s):
        """Elevation and slope under each wheel after travelling ``s`` (position road).

        Parameters
        ----------
        s : array_like, shape (n_w,)
            Distance travelled by each wheel's contact point since t = 0 (m).

        Returns
        -------
        z, dz_ds : ndarray, shape (n_w,)
            Elevation (m) and slope (-) of eq 3.17 under each wheel (0 off the feature or
            on the other track).
        """
        x = np.asarray(s, dtype=float) - self.start - self._lag
        r, slope = bump_profile(x, self.height_m, self.width)
        return np.where(self.mask, r, 0.0), np.where(self.mask, slope, 0.0)

    def __call__(self, t):
        if self.speed is None:
            raise ParameterError('this bump road was built without speed_mps: use '
                                 'height(s) (position road), not road(t)')
        z, slope = self.height(np.full(self.wheel_x.shape, self.speed * t))
        return z, slope * self.speed

    @property
    def end_distance(self):
        """Distance (m) the car travels until the last wheel leaves the feature."""
        return self.start + self._lag.max() + self.width

    @property
    def end_time(self):
        """Time (s) at which the last wheel leaves the feature (None without a speed)."""
        return None if self.speed is None else self.end_distance / self.speed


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

    Keys: ``type`` in {'flat', 'bump', 'pothole', 'sine', 'iso8608'}; bump/pothole:
    ``height_m``, ``width_m``, ``speed_mps`` (optional: without it the road is
    position-only), ``start_m``, ``track``; sine: ``amplitude_m`` (per wheel),
    ``frequency_hz``, ``phase_rad`` (per wheel), ``noise_std_m``, ``seed``; iso8608:
    ``class``, ``length_m``, ``speed_mps``, ``seed`` and the optional ``gd_n0_m3``,
    ``waviness``, ``band_cycles_per_m``, ``coherence``, ``track_width_m``, ``dx_m``,
    ``fade_m`` of :class:`his.road.iso8608.Iso8608Road`; drop (thesis §7.2.3):
    ``pattern``, ``height_m``, ``start_s``, ``ramp_s``, ``side``, ``axle`` of
    :class:`his.road.drop.DropRoad`.
    """
    kind = cfg.get('type', 'flat')
    if kind == 'flat':
        return FlatRoad(model.n_wheels)
    speed = cfg.get('speed_mps')
    speed = None if speed is None else float(speed)
    if kind in ('bump', 'pothole'):
        height = float(cfg.get('height_m', 0.1 if kind == 'bump' else -0.05))
        if kind == 'pothole' and height > 0:
            height = -height
        return BumpRoad(model.wheel_x, model.wheel_y, height=height,
                        width=float(cfg.get('width_m', 0.2)), speed=speed,
                        start=float(cfg.get('start_m', 1.0)), track=cfg.get('track', 'both'))
    if kind == 'sine':
        amp = cfg.get('amplitude_m', [0.0] * model.n_wheels)
        phase = cfg.get('phase_rad') or None
        return SineRoad(amp, float(cfg.get('frequency_hz', 1.0)), phase,
                        cfg.get('noise_std_m', 0.0), dt=dt, seed=int(cfg.get('seed', 0)))
    if kind == 'iso8608':
        known = {'type', 'class', 'length_m', 'speed_mps', 'seed', 'gd_n0_m3', 'waviness',
                 'band_cycles_per_m', 'coherence', 'track_width_m', 'dx_m', 'fade_m'}
        extra = sorted(set(cfg) - known)
        if extra:
            raise ParameterError(f'iso8608 road: unknown keys {extra}; expected {sorted(known)}')
        band = cfg.get('band_cycles_per_m', BAND)
        if len(band) != 2:
            raise ParameterError(f'road band_cycles_per_m = {band!r} needs [n_min, n_max]')
        return Iso8608Road(
            model.wheel_x, model.wheel_y, road_class=cfg.get('class', 'C'),
            length_m=float(cfg.get('length_m', 500.0)), speed=speed,
            seed=int(cfg.get('seed', 0)), gd_n0=cfg.get('gd_n0_m3'),
            waviness=float(cfg.get('waviness', WAVINESS)), band=tuple(float(b) for b in band),
            coherence_model=cfg.get('coherence', 'isotropic'),
            track_width=cfg.get('track_width_m'), dx_m=float(cfg.get('dx_m', 0.02)),
            fade_m=float(cfg.get('fade_m', 5.0)))
    if kind == 'drop':
        from his.road.drop import drop_road_from_config
        return drop_road_from_config(cfg, model.n_wheels)
    raise ParameterError(f"road type {kind!r} unknown; expected 'flat', 'bump', 'pothole', "
                         f"'sine', 'iso8608' or 'drop'")
