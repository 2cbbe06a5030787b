"""Four-post and six-channel rig excitation (thesis Ch 6 six-channel rig, 7.2.3 drop test).

An excitation is called as ``exc(t) -> (x (6,), v (6,))``: set-points (m) and velocity
feed-forward (m/s) of the actuators posts FL, FR, RL, RR (+ up) and the lateral actuators
front, rear (+ left), with ``exc.duration`` (s, None = unbounded). It is composed of

- a vertical source for the four posts: a mode sine or half-sine (bounce, pitch, roll,
  articulation patterns), the drop test, per-post profiles, a road profile
  (any ``road(t)`` of :mod:`his.road`), or columns of a CSV file;
- a lateral profile and a yaw profile, each its own one-channel profile: the lateral
  cylinders, in line with the CG at lever arms l_f and l_r (thesis 6.2: in phase =
  lateral force, out of phase = yaw moment), get ``y_f = y + l_f psi`` and
  ``y_r = y - l_r psi`` (psi in rad, + nose left).

:func:`check_limits` samples the whole excitation at the command period and refuses one
that leaves the rig limits (Table 6.2); :func:`fit_to_limits` instead scales it down and
reports the factor. :class:`ExcitationRoad` exposes the posts as a time road
``road(t) -> (z (4,), z_dot (4,))`` with ``end_time()``, so the simulated plant can be
driven by the same generator as the rig.

Mode patterns (ISO 8855: roll + = left side up, pitch + = nose down; posts FL FR RL RR):
bounce (1, 1, 1, 1), pitch (-1, -1, 1, 1), roll (1, -1, 1, -1), articulation
(1, -1, -1, 1).
"""

import csv
import math
from pathlib import Path

import numpy as np

from his.errors import ParameterError
from his.rig.frames import N_ACTUATORS, N_POSTS
from his.rig.limits import ACTUATOR_NAMES, RigLimits
from his.rig.signals import HalfSine, Sine, Table, Zero, finite_value
from his.road import road_from_config

__all__ = ['DROP_GROUPS', 'MODE_PATTERNS', 'DropTest', 'Excitation', 'ExcitationRoad', 'HalfSine',
           'LiveCommandRoad', 'ModeExcitation', 'PostProfiles', 'RoadExcitation', 'Sine',
           'Table', 'Zero', 'check_limits', 'excitation_from_config', 'fit_to_limits',
           'load_csv', 'peaks', 'vehicle_mass', 'ROAD_TYPES', 'CONFIG_TYPES']

MODE_PATTERNS = {
    'bounce': np.array([1.0, 1.0, 1.0, 1.0]),
    'pitch': np.array([-1.0, -1.0, 1.0, 1.0]),
    'roll': np.array([1.0, -1.0, 1.0, -1.0]),
    'articulation': np.array([1.0, -1.0, -1.0, 1.0]),
}
#: Posts dropped in the drop test of 7.2.3 ("dropping a particular group of the tires").
DROP_GROUPS = {
    'bounce': (0, 1, 2, 3),      # all four tyres off the blocks
    'roll': (0, 2),              # the left side
    'pitch': (0, 1),             # the front axle
}


# -- four-post sources: s(t) -> (z (4,), z_dot (4,)) -------------------------------------
class PostProfiles:
    """Each post from its own one-channel profile (FL, FR, RL, RR)."""

    def __init__(self, profiles):
        if len(profiles) != N_POSTS:
            raise ParameterError(f'four-post excitation needs 4 profiles, got {len(profiles)}')
        self.profiles = list(profiles)
        self.duration = max(p.duration for p in self.profiles)

    def __call__(self, t):
        xv = [p(t) for p in self.profiles]
        return np.array([a for a, _ in xv]), np.array([b for _, b in xv])


class ModeExcitation:
    """A one-channel profile on a motion-mode pattern (``MODE_PATTERNS``)."""

    def __init__(self, mode, profile):
        if mode not in MODE_PATTERNS:
            raise ParameterError(f'excitation mode {mode!r} unknown; expected one of '
                                 f'{sorted(MODE_PATTERNS)}')
        self.mode, self.profile, self.pattern = mode, profile, MODE_PATTERNS[mode]
        self.duration = profile.duration

    def __call__(self, t):
        x, v = self.profile(t)
        return self.pattern * x, self.pattern * v


class DropTest:
    """The drop test of thesis 7.2.3 on a four-post rig.

    The posts of ``group`` rise to ``height_m`` (the blocks) with a raised-cosine ramp
    over ``rise_s``, hold for ``hold_s`` while the vehicle settles, then drop back to 0
    as fast as the rig allows: accelerating downward at ``drop_accel_mps2`` (g = the
    free fall of a tyre rolling off a block) up to ``drop_speed_mps``, then braking at
    ``brake_accel_mps2``, and stay at 0 for ``settle_s`` (the free decay). The velocity
    profile is trapezoidal (or triangular for a short drop).
    """

    def __init__(self, group='bounce', height_m=0.05, rise_s=2.0, hold_s=1.0, settle_s=3.0,
                 drop_speed_mps=0.4, drop_accel_mps2=9.80665, brake_accel_mps2=50.0):
        if isinstance(group, str):
            if group not in DROP_GROUPS:
                raise ParameterError(f'drop test group {group!r} unknown; expected one of '
                                     f'{sorted(DROP_GROUPS)} or a list of post indices')
            posts = DROP_GROUPS[group]
        else:
            posts = tuple(int(i) for i in group)
            if not posts or any(i not in range(N_POSTS) for i in posts):
                raise ParameterError(f'drop test posts {group!r} must be indices 0..3')
        self.mask = np.zeros(N_POSTS)
        self.mask[list(posts)] = 1.0
        self.h = finite_value('height_m', height_m, positive=True)
        self.rise = finite_value('rise_s', rise_s, positive=True)
        self.hold = finite_value('hold_s', hold_s)
        self.settle = finite_value('settle_s', settle_s)
        vmax = finite_value('drop_speed_mps', drop_speed_mps, positive=True)
        a1 = finite_value('drop_accel_mps2', drop_accel_mps2, positive=True)
        a2 = finite_value('brake_accel_mps2', brake_accel_mps2, positive=True)
        # trapezoid: distance to reach vmax and stop again
        d_acc = vmax ** 2 / (2 * a1) + vmax ** 2 / (2 * a2)
        if d_acc > self.h:
            vmax = math.sqrt(2 * self.h * a1 * a2 / (a1 + a2))
        self.vpk, self.a1, self.a2 = vmax, a1, a2
        self.t1 = vmax / a1                                # end of acceleration
        self.t3 = vmax / a2                                # braking time
        cruise = self.h - vmax ** 2 / (2 * a1) - vmax ** 2 / (2 * a2)
        self.t2 = max(cruise, 0.0) / vmax                  # cruise time
        self.t_drop = self.rise + self.hold
        self.drop_time = self.t1 + self.t2 + self.t3
        self.duration = self.t_drop + self.drop_time + self.settle

    def _fall(self, u):
        """Distance fallen (m, >= 0) and downward speed (m/s) at u s after the drop."""
        a1, a2, v, t1, t2, t3 = self.a1, self.a2, self.vpk, self.t1, self.t2, self.t3
        if u <= t1:
            return 0.5 * a1 * u * u, a1 * u
        d1 = 0.5 * a1 * t1 * t1
        if u <= t1 + t2:
            return d1 + v * (u - t1), v
        w = min(u - t1 - t2, t3)
        return d1 + v * t2 + v * w - 0.5 * a2 * w * w, v - a2 * w

    def __call__(self, t):
        if t <= 0:
            return np.zeros(N_POSTS), np.zeros(N_POSTS)
        if t < self.rise:
            u = math.pi * t / self.rise
            x = 0.5 * self.h * (1 - math.cos(u))
            v = 0.5 * self.h * math.pi / self.rise * math.sin(u)
        elif t < self.t_drop:
            x, v = self.h, 0.0
        elif t < self.t_drop + self.drop_time:
            d, s = self._fall(t - self.t_drop)
            x, v = max(self.h - d, 0.0), -s
        else:
            x, v = 0.0, 0.0
        return self.mask * x, self.mask * v


class RoadExcitation:
    """The posts follow a time road ``road(t) -> (z (4,), z_dot (4,))`` for ``duration_s``."""

    def __init__(self, road, duration_s):
        self.road = road
        self.duration = finite_value('duration_s', duration_s, positive=True)

    def __call__(self, t):
        z, zd = self.road(min(max(t, 0.0), self.duration))
        z, zd = np.asarray(z, dtype=float), np.asarray(zd, dtype=float)
        if z.shape != (N_POSTS,) or zd.shape != (N_POSTS,):
            raise ParameterError(f'road for the four-post rig must give 4 wheels, got {z.shape}')
        if t > self.duration:
            zd = np.zeros(N_POSTS)
        return z, zd


# -- the six-channel excitation ----------------------------------------------------------
class Excitation:
    """Six-channel excitation: four posts plus lateral and yaw, each from its own profile.

    Parameters
    ----------
    vertical : callable, optional
        Four-post source ``s(t) -> (z (4,), z_dot (4,))``; None = posts at rest.
    lateral, yaw : callable, optional
        One-channel profiles: lateral displacement y (m, + left) and yaw angle psi (rad,
        + nose left) at the CG; None = none.
    lever_front_m, lever_rear_m : float
        Distances (m) from the CG to the front and rear lateral attachment points.
    """

    def __init__(self, vertical=None, lateral=None, yaw=None, lever_front_m=1.3,
                 lever_rear_m=1.5):
        self.vertical = vertical
        self.lateral = lateral or Zero()
        self.yaw = yaw or Zero()
        self.lf = finite_value('lever_front_m', lever_front_m, positive=True)
        self.lr = finite_value('lever_rear_m', lever_rear_m, positive=True)
        parts = [p.duration for p in (vertical, self.lateral, self.yaw) if p is not None]
        self.duration = None if any(d is None for d in parts) else max(parts)
        self.scale = 1.0

    def __call__(self, t):
        x, v = np.zeros(N_ACTUATORS), np.zeros(N_ACTUATORS)
        if self.vertical is not None:
            x[:N_POSTS], v[:N_POSTS] = self.vertical(t)
        y, yd = self.lateral(t)
        p, pd = self.yaw(t)
        x[N_POSTS:] = y + self.lf * p, y - self.lr * p
        v[N_POSTS:] = yd + self.lf * pd, yd - self.lr * pd
        return self.scale * x, self.scale * v


def peaks(exc, dt=1e-3, duration=None):
    """Peak |x|, |v| and |a| per channel (each (6,)) over the excitation, sampled at dt.

    The acceleration is the finite difference of the sampled velocity over one period,
    which is what the rig sees from a command stream at that period.
    """
    T = exc.duration if duration is None else duration
    if T is None:
        raise ParameterError('excitation has no duration: pass duration to check it')
    n = int(math.ceil(T / dt)) + 2
    xs, vs = np.empty((n, N_ACTUATORS)), np.empty((n, N_ACTUATORS))
    for k in range(n):
        xs[k], vs[k] = exc(k * dt)
    acc = np.abs(np.diff(vs, axis=0)) / dt
    return np.abs(xs).max(0), np.abs(vs).max(0), acc.max(0)


def check_limits(exc, limits=None, dt=1e-3, vehicle_mass_kg=2000.0, duration=None):
    """Raise ParameterError naming the channel and limit if the excitation leaves the rig
    limits (Table 6.2 displacement, velocity, and acceleration after the force limit)."""
    limits = limits or RigLimits()
    a_max, _ = limits.actuator_accel_limits(vehicle_mass_kg)
    px, pv, pa = peaks(exc, dt, duration)
    for what, peak, lim, unit in (('displacement', px, np.full(6, limits.displacement_m), 'm'),
                                  ('velocity', pv, np.full(6, limits.velocity_mps), 'm/s'),
                                  ('acceleration', pa, a_max, 'm/s^2')):
        bad = np.flatnonzero(peak > lim * (1 + 1e-9))
        if bad.size:
            i = int(bad[0])
            raise ParameterError(f'excitation exceeds the rig {what} limit on '
                                 f'{ACTUATOR_NAMES[i]}: peak {peak[i]:.4g} {unit} > '
                                 f'{lim[i]:.4g} {unit} (thesis Table 6.2); reduce the amplitude '
                                 f'or use fit_to_limits')
    return px, pv, pa


def fit_to_limits(exc, limits=None, dt=1e-3, vehicle_mass_kg=2000.0, duration=None):
    """Scale the excitation down (never up) so it fits the limits; return the warning text.

    Displacement, velocity and acceleration all scale with the amplitude, so one factor
    ``min(limit / peak)`` over channels and quantities suffices. Returns ``''`` if no
    scaling was needed.
    """
    limits = limits or RigLimits()
    a_max, _ = limits.actuator_accel_limits(vehicle_mass_kg)
    exc.scale = 1.0
    px, pv, pa = peaks(exc, dt, duration)
    with np.errstate(divide='ignore'):
        ratios = np.concatenate([limits.displacement_m / px, limits.velocity_mps / pv,
                                 a_max / pa])
    factor = float(np.min(ratios[np.isfinite(ratios)], initial=np.inf))
    if factor >= 1.0:
        return ''
    exc.scale = factor * (1 - 1e-6)
    return (f'excitation scaled by {exc.scale:.4f} to stay within the rig limits '
            f'(thesis Table 6.2)')


class ExcitationRoad:
    """The posts of an excitation as a time road (CONTRACTS.md road contract).

    ``road(t) -> (z (4,), z_dot (4,))`` in m and m/s (FL FR RL RR) and
    ``end_time() -> duration or None``.
    """

    def __init__(self, excitation):
        self.excitation = excitation

    def __call__(self, t):
        x, v = self.excitation(t)
        return x[:N_POSTS].copy(), v[:N_POSTS].copy()

    def end_time(self):
        return self.excitation.duration


# -- CSV ---------------------------------------------------------------------------------
def load_csv(path, lever_front_m=1.3, lever_rear_m=1.5):
    """Load an arbitrary six-channel profile from CSV.

    Format: a header row with ``time_s`` and any of the columns ``post_fl``, ``post_fr``,
    ``post_rl``, ``post_rr`` (m, + up), ``lateral_m`` (m, + left), ``yaw_rad`` (rad);
    lines starting with ``#`` are comments; at least two rows; time strictly increasing.
    Missing channels are zero. Between rows the profile is linear (velocity = the
    segment slope); after the last row it holds.

    Raises
    ------
    ParameterError
        Naming the file, line and column of the first problem.
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f'excitation CSV {path} not found')
    allowed = ('time_s',) + ACTUATOR_NAMES[:N_POSTS] + ('lateral_m', 'yaw_rad')
    try:
        with path.open(newline='', encoding='utf-8') as fh:
            lines = [(n, ln) for n, ln in enumerate(fh, 1) if ln.strip() and not ln.lstrip()
                     .startswith('#')]
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f'{path}: not a readable text CSV: {exc}') from None
    if not lines:
        raise ParameterError(f'{path}: empty CSV (need a header row and data rows)')
    rows = list(csv.reader([ln for _, ln in lines]))
    header = [h.strip() for h in rows[0]]
    unknown = [h for h in header if h not in allowed]
    if unknown or 'time_s' not in header or len(set(header)) != len(header):
        raise ParameterError(f'{path} line {lines[0][0]}: header {header} must contain time_s '
                             f'and only distinct columns of {list(allowed)}'
                             + (f'; unknown: {unknown}' if unknown else ''))
    data = []
    for (lineno, _), row in zip(lines[1:], rows[1:], strict=True):
        if len(row) != len(header):
            raise ParameterError(f'{path} line {lineno}: {len(row)} fields, header has '
                                 f'{len(header)}')
        vals = []
        for col, cell in zip(header, row, strict=True):
            try:
                v = float(cell)
            except ValueError:
                raise ParameterError(f'{path} line {lineno}, column {col}: {cell.strip()!r} '
                                     f'is not a number') from None
            if not math.isfinite(v):
                raise ParameterError(f'{path} line {lineno}, column {col}: {cell.strip()!r} '
                                     f'is not finite')
            vals.append(v)
        data.append(vals)
    if len(data) < 2:
        raise ParameterError(f'{path}: need at least two data rows, got {len(data)}')
    arr = np.array(data)
    t = arr[:, header.index('time_s')]
    name = f'{path}'

    def col(c):
        return Table(t, arr[:, header.index(c)], name) if c in header else Table(
            t, np.zeros_like(t), name)
    vertical = PostProfiles([col(c) for c in ACTUATOR_NAMES[:N_POSTS]])
    return Excitation(vertical, col('lateral_m'), col('yaw_rad'), lever_front_m, lever_rear_m)


# -- configuration (node parameters, plant road) -----------------------------------------
CONFIG_TYPES = ('none', 'sine', 'half_sine', 'drop', 'csv', 'road')
ROAD_TYPES = ('bump', 'pothole', 'sine', 'iso8608')


def _road(cfg, model, dt):
    """A his.road time road from the ``road_*`` keys (needs the vehicle model's wheels)."""
    if model is None:
        raise ParameterError('excitation type road needs the vehicle model (wheel positions)')
    kind = cfg.get('road_type', 'bump')
    if kind not in ROAD_TYPES:
        raise ParameterError(f'excitation road_type {kind!r} unknown; expected one of '
                             f'{ROAD_TYPES}')
    rc = {'type': kind, 'speed_mps': float(cfg.get('road_speed_mps', 20 / 3.6))}
    if kind in ('bump', 'pothole'):
        rc.update(height_m=float(cfg.get('road_height_m', 0.05)),
                  width_m=float(cfg.get('road_width_m', 0.5)),
                  start_m=float(cfg.get('road_start_m', 1.0)))
    elif kind == 'sine':
        rc.update(amplitude_m=[float(cfg.get('road_height_m', 0.01))] * 4,
                  frequency_hz=float(cfg.get('frequency_hz', 1.0)))
    else:
        rc.update({'class': cfg.get('road_class', 'C'), 'seed': int(cfg.get('road_seed', 0)),
                   'length_m': float(cfg.get('road_speed_mps', 20 / 3.6))
                   * float(cfg.get('duration_s', 10.0)) + 20.0})
    return RoadExcitation(road_from_config(rc, model, dt), float(cfg.get('duration_s', 10.0)))


def excitation_from_config(cfg, dt=1e-3, limits=None, vehicle_mass_kg=2000.0, model=None):
    """Build and limit-check an excitation from a flat mapping (``excitation.*`` params).

    Keys: ``type`` in CONFIG_TYPES; sine / half_sine: ``mode``, ``amplitude_m``,
    ``frequency_hz``, ``cycles`` (sine), ``width_s``, ``start_s`` (half-sine); drop:
    ``drop_group``, ``height_m``; csv: ``csv_path``; road (a :mod:`his.road` profile under
    the posts, needs ``model``): ``road_type`` in ROAD_TYPES, ``road_height_m``,
    ``road_width_m``, ``road_speed_mps``, ``road_start_m``, ``road_class``, ``road_seed``,
    ``duration_s``; any type: ``lateral_amplitude_m``,
    ``lateral_frequency_hz``, ``yaw_amplitude_rad``, ``yaw_frequency_hz`` (each channel
    its own sine; amplitude 0 = off), ``cycles``; ``fit`` in {'error', 'scale'}.

    Returns ``(excitation or None, warning text)``.
    """
    limits = limits or RigLimits()
    kind = cfg.get('type', 'none')
    if kind not in CONFIG_TYPES:
        raise ParameterError(f'excitation type {kind!r} unknown; expected one of {CONFIG_TYPES}')
    if kind == 'none':
        return None, ''
    cycles = float(cfg.get('cycles', 10.0))
    if kind == 'csv':
        exc = load_csv(cfg.get('csv_path', ''))
    else:
        if kind == 'sine':
            vert = ModeExcitation(cfg.get('mode', 'bounce'), Sine(
                cfg.get('amplitude_m', 0.01), cfg.get('frequency_hz', 1.0), cycles,
                limits=limits))
        elif kind == 'road':
            vert = _road(cfg, model, dt)
        elif kind == 'half_sine':
            vert = ModeExcitation(cfg.get('mode', 'bounce'), HalfSine(
                cfg.get('amplitude_m', 0.01), cfg.get('width_s', 0.5), cfg.get('start_s', 0.5),
                limits=limits))
        else:
            vert = DropTest(cfg.get('drop_group', 'bounce'), cfg.get('height_m', 0.05))
        chans = []
        for key in ('lateral', 'yaw'):
            amp = float(cfg.get(f'{key}_amplitude_{"m" if key == "lateral" else "rad"}', 0.0))
            chans.append(Sine(amp, cfg.get(f'{key}_frequency_hz', 1.0), cycles, limits=limits)
                         if amp else None)
        exc = Excitation(vert, *chans)
    fit = cfg.get('fit', 'error')
    if fit == 'scale':
        return exc, fit_to_limits(exc, limits, dt, vehicle_mass_kg)
    if fit != 'error':
        raise ParameterError(f"excitation fit {fit!r} must be 'error' or 'scale'")
    check_limits(exc, limits, dt, vehicle_mass_kg)
    return exc, ''


class LiveCommandRoad:
    """A time road that follows the newest post set-points pushed into it.

    For a simulated rig: a plant node subscribed to the bridge's sim command topic calls
    :meth:`set` on each command; ``road(t)`` returns the newest ``(z (4,), z_dot (4,))``
    (zero-order hold; t is ignored). ``end_time()`` is None.

    Parameters
    ----------
    limits : RigLimits, optional
        The simulated rig's stroke and velocity; default thesis Table 6.2 (+-76 mm,
        0.4 m/s), the most a rig bridge sends (its ``limits.*`` cannot exceed them).
    """

    def __init__(self, limits=None):
        self.limits = RigLimits() if limits is None else limits
        self.z, self.z_dot = np.zeros(N_POSTS), np.zeros(N_POSTS)

    def set(self, position, velocity=None):
        """Hold new set-points: ``position`` (4,) [m], ``velocity`` (4,) [m/s] (None: zero).

        Raises
        ------
        ParameterError
            Wrong sizes, NaN/Inf, or a value beyond the rig's stroke or velocity
            (``limits``, 1e-9 relative slack): a finite but absurd set-point (8.6 m, 1e154
            m) is no rig's and would drive the 10-DOF car off its validity (negative
            forward speed, a non-finite state: the plant stops) before any output check.
        """
        z = np.asarray(position, dtype=float)
        zd = np.zeros(N_POSTS) if velocity is None else np.asarray(velocity, dtype=float)
        if z.shape != (N_POSTS,) or zd.shape != (N_POSTS,) or not (
                np.isfinite(z).all() and np.isfinite(zd).all()):
            raise ParameterError(f'rig post set-points must be 4 finite values, got {z!r}')
        x_max = self.limits.displacement_m * (1 + 1e-9)
        v_max = self.limits.velocity_mps * (1 + 1e-9)
        if np.abs(z).max() > x_max or np.abs(zd).max() > v_max:
            raise ParameterError(
                f'rig post set-points beyond the rig: position {z!r} m (stroke +-{x_max:g}), '
                f'velocity {zd!r} m/s (+-{v_max:g})')
        self.z, self.z_dot = z, zd

    def __call__(self, t):
        return self.z.copy(), self.z_dot.copy()

    def end_time(self):
        return None


def vehicle_mass(vehicle):
    """Total mass (kg) of a full-car VehicleParams: m_s + sum(m_u)."""
    return float(vehicle['m_s']) + float(np.sum(vehicle['m_u']))
