"""Rig limits of thesis Table 6.2 and the command limiter every command passes through.

Table 6.2 (six-channel test rig): actuator force +/-40 kN (rated), displacement +/-76 mm,
velocity 0.4 m/s, acceleration 20 g, frequency range 0.1-60 Hz, vehicle weight <= 3000 kg.

The limiter turns an arbitrary set-point stream into one the rig can follow: each of the
six actuator channels is clipped to the displacement range and rate-limited so that its
velocity and acceleration stay within the limits, where the acceleration limit is also
lowered to what the rated force can give the mass the actuator carries
(``a_max = min(20 g, F_max / m_load - g)`` for a post, ``F_max / m_load`` for a lateral
actuator). Every clip is counted per limit and reported as an event with a message;
nothing is clipped silently. A NaN/Inf command is never passed on: it is counted and the
caller (the watchdog) goes to the safe state.

The 0.1-60 Hz band is enforced where a frequency exists: the excitation generator
(:mod:`his.rig.excitation`) refuses sines and half-sines outside it. An arbitrary command
stream is not band-limited here; the velocity and acceleration limits bound what passes
(at 60 Hz and 20 g the amplitude is at most a / w^2 = 1.4 mm).
"""

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from his.errors import ParameterError
from his.rig.frames import (
    N_ACTUATORS,
    N_POSTS,
    VALVE_FAILSAFE,
    VALVE_MAX,
)

G = 9.80665          # m/s^2, standard gravity
ACTUATOR_NAMES = ('post_fl', 'post_fr', 'post_rl', 'post_rr', 'lateral_front', 'lateral_rear')
#: Counter keys of the limiter, one per limit.
LIMIT_KEYS = ('clip_displacement', 'clip_velocity', 'clip_acceleration', 'clip_force',
              'clip_pressure', 'clip_valve', 'rejected_non_finite')


@dataclass(frozen=True)
class RigLimits:
    """Limits of one rig (defaults: thesis Table 6.2).

    Attributes
    ----------
    displacement_m, velocity_mps, acceleration_mps2, force_n : float
        Per-actuator stroke (+/-), speed, acceleration and rated force.
    frequency_min_hz, frequency_max_hz : float
        Excitation band.
    vehicle_mass_max_kg : float
    servo_pressure_max_pa : float
        Highest servo pressure set-point (Pa gauge); not in Table 6.2 — the MHIS
        pressure-control unit's supply, 10 MPa by default (configurable).
    """

    displacement_m: float = 0.076
    velocity_mps: float = 0.4
    acceleration_mps2: float = 20.0 * G
    force_n: float = 40e3
    frequency_min_hz: float = 0.1
    frequency_max_hz: float = 60.0
    vehicle_mass_max_kg: float = 3000.0
    servo_pressure_max_pa: float = 10e6

    def __post_init__(self):
        for name in ('displacement_m', 'velocity_mps', 'acceleration_mps2', 'force_n',
                     'frequency_max_hz', 'vehicle_mass_max_kg', 'servo_pressure_max_pa'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ParameterError(f'rig limit {name} = {v!r} must be finite and > 0')
        if not 0 < self.frequency_min_hz < self.frequency_max_hz:
            raise ParameterError(f'rig limits: need 0 < frequency_min_hz '
                                 f'({self.frequency_min_hz}) < frequency_max_hz '
                                 f'({self.frequency_max_hz})')
        t62 = RigLimits.__dataclass_fields__
        for name in ('displacement_m', 'velocity_mps', 'acceleration_mps2', 'force_n',
                     'frequency_max_hz', 'vehicle_mass_max_kg'):
            if getattr(self, name) > t62[name].default * (1 + 1e-12):
                raise ParameterError(f'rig limit {name} = {getattr(self, name)} exceeds the '
                                     f'rig rating {t62[name].default} (thesis Table 6.2)')
        if self.frequency_min_hz < t62['frequency_min_hz'].default * (1 - 1e-12):
            raise ParameterError(f'rig limit frequency_min_hz = {self.frequency_min_hz} is '
                                 f'below the rig rating 0.1 Hz (thesis Table 6.2)')

    def check_vehicle_mass(self, mass_kg):
        """Raise ParameterError if the vehicle is too heavy for the rig."""
        if not (np.isfinite(mass_kg) and 0 < mass_kg <= self.vehicle_mass_max_kg):
            raise ParameterError(f'vehicle mass {mass_kg!r} kg must be in (0, '
                                 f'{self.vehicle_mass_max_kg}] kg (thesis Table 6.2)')

    def actuator_accel_limits(self, vehicle_mass_kg, unsprung_mass_kg=75.0):
        """Acceleration limit per actuator (6,), m/s^2, after the force limit.

        A post carries a quarter of the vehicle, ``m = M / 4`` (Table 6.2's typical
        unsprung mass per actuator, 75 kg, is included in M), and must also hold it
        against gravity: ``a <= F_max / m - g``. A lateral actuator moves half the vehicle
        sideways: ``a <= F_max / (M / 2)``. Both are capped at the 20 g rating.
        """
        self.check_vehicle_mass(vehicle_mass_kg)
        m_post = vehicle_mass_kg / 4.0
        m_lat = vehicle_mass_kg / 2.0
        a = np.empty(N_ACTUATORS)
        a[:N_POSTS] = self.force_n / m_post - G
        a[N_POSTS:] = self.force_n / m_lat
        return np.minimum(a, self.acceleration_mps2), a < self.acceleration_mps2

    def check_frequency(self, f_hz, what='excitation'):
        """Raise ParameterError if ``f_hz`` lies outside the rig's band."""
        if not (np.isfinite(f_hz) and self.frequency_min_hz <= f_hz <= self.frequency_max_hz):
            raise ParameterError(f'{what} frequency {f_hz!r} Hz is outside the rig band '
                                 f'[{self.frequency_min_hz}, {self.frequency_max_hz}] Hz '
                                 f'(thesis Table 6.2)')


def brake_speed(e, dt, a):
    """Largest speed ``w >= 0`` after which a channel can still stop within ``e`` (m).

    Discrete braking at ``a`` (m/s^2) with period ``dt`` (s) and x += v dt: from speed w
    the channel covers ``w dt + sum_j max(w - j a dt, 0) dt``; this returns the largest w
    for which that distance is at most ``e`` (exact, closed form; 0 for e <= 0).
    """
    if e <= 0.0:
        return 0.0
    s = a * dt
    n = math.floor((math.sqrt(1.0 + 8.0 * e / (dt * s)) - 1.0) / 2.0)
    while n > 0 and dt * s * n * (n + 1) / 2.0 > e:     # guard the float floor
        n -= 1
    return min((e / dt + s * n * (n + 1) / 2.0) / (n + 1), (n + 1) * s)


def stop_distance(w, dt, a):
    """Distance (m, >= 0) a channel at speed ``w`` covers when it brakes at ``a``.

    The discrete braking of :func:`brake_speed`: speeds ``w - a dt, w - 2 a dt, ...`` while
    positive, each for ``dt`` (x += v dt), i.e. ``dt (n w - a dt n (n + 1) / 2)`` with
    ``n = floor(w / (a dt))``. Aiming at this point makes :func:`brake_speed` give exactly
    ``w - a dt``: a stop at the acceleration limit, not slower.
    """
    w = abs(w)
    s = a * dt
    n = math.floor(w / s)
    return max(dt * (n * w - s * n * (n + 1) / 2.0), 0.0)


class CommandLimiter:
    """Clip and rate-limit every command; count and describe every intervention.

    Parameters
    ----------
    limits : RigLimits
    dt : float
        Command period (s).
    vehicle_mass_kg : float
        Mass on the rig (kg), <= ``limits.vehicle_mass_max_kg``.
    initial_position : array_like, shape (6,), optional
        Where the actuators start (m); zeros by default.

    Notes
    -----
    Per channel the state is the last commanded position x and velocity v; each step
    sets ``v' `` and ``x' = x + v' dt``. The reference is the set-point ``x_r`` (clipped
    to +/-x_max) with its velocity feed-forward ``v_r`` (clipped to +/-v_max). In the frame
    moving with the reference the gap is ``e = x_r - v_r dt - x``; the relative speed
    ``w = v' - v_r`` is the dead-beat ``e / dt`` reduced to :func:`brake_speed` (so the
    channel can still stop on the reference without overshoot). Then ``v' = v_r + w`` is
    clipped into the hard set

    - ``|v'| <= v_max`` and ``|v' - v| <= a_max dt`` (velocity and acceleration/force),
    - ``v' <= brake_speed(x_max - x)`` and ``-v' <= brake_speed(x + x_max)`` (it can
      still stop inside the stroke),

    which is never empty once the state satisfies it (braking at a_max stays feasible),
    so position, velocity and acceleration of the command stream never leave the
    limits, whatever the requests (thesis Table 6.2). With ``v_r = 0`` and a set-point
    every cycle this is a rate-limited dead-beat follower. A clip is counted when the
    request itself is beyond a limit (displacement, velocity) or needs more than the
    acceleration limit (acceleration, or force where the rated force binds).
    """

    def __init__(self, limits, dt, vehicle_mass_kg, initial_position=None):
        if not (np.isfinite(dt) and dt > 0):
            raise ParameterError(f'limiter period dt = {dt!r} must be > 0 s')
        self.limits, self.dt = limits, float(dt)
        self.a_max, self.force_bound = limits.actuator_accel_limits(vehicle_mass_kg)
        self._a_list = [float(a) for a in self.a_max]
        self._fb_list = [bool(b) for b in self.force_bound]
        self.x = np.zeros(N_ACTUATORS) if initial_position is None else np.array(
            initial_position, dtype=float)
        self.v = np.zeros(N_ACTUATORS)
        self.counts = Counter({k: 0 for k in LIMIT_KEYS})

    def reset(self, position=None):
        """Re-start from ``position`` (6,) at rest (non-finite entries keep their value).

        Only for a start (no command sent yet): a running stream is stopped with
        :meth:`track` (a limited ramp), never reset.
        """
        if position is not None:
            p = np.asarray(position, dtype=float)
            self.x = np.clip(np.where(np.isfinite(p), p, self.x), -self.limits.displacement_m,
                             self.limits.displacement_m)
        self.v = np.zeros(N_ACTUATORS)

    def track(self, position, velocity=None, count=True):
        """One step towards the reference ``position`` (6,) moving at ``velocity`` (6,).

        Non-finite reference entries hold the channel (stop with a limited ramp). Returns
        ``(x (6,), v (6,), hits)`` with hits ``{clip key: [(channel, requested)]}``.
        """
        lim = self.limits
        xm, vm, dt = lim.displacement_m, lim.velocity_mps, self.dt
        xs, vs = self.x.tolist(), self.v.tolist()
        x_req = [float(v) for v in position]
        v_req = [0.0] * N_ACTUATORS if velocity is None else [float(v) for v in velocity]
        a_max, fbound = self._a_list, self._fb_list
        hits = {k: [] for k in ('clip_displacement', 'clip_velocity', 'clip_force',
                                'clip_acceleration')}
        x_new, v_new = [0.0] * N_ACTUATORS, [0.0] * N_ACTUATORS
        for i in range(N_ACTUATORS):
            x, v, a = xs[i], vs[i], a_max[i]
            xr, vr = x_req[i], v_req[i]
            if not (math.isfinite(xr) and math.isfinite(vr)):
                xr = x + math.copysign(stop_distance(v, dt, a), v)   # where braking ends
                vr = 0.0
            xc = xm if xr > xm else (-xm if xr < -xm else xr)
            if abs(xc - xr) > 1e-9:
                hits['clip_displacement'].append((i, xr))
                vr = 0.0
            vc = vm if vr > vm else (-vm if vr < -vm else vr)
            e = xc - vc * dt - x
            if abs(e / dt + vc) > vm + 1e-9:                # the set-point moves too fast
                hits['clip_velocity'].append((i, e / dt + vc))
            w = brake_speed(abs(e), dt, a)
            u = vc + (w if e >= 0 else -w)
            # the hard set: velocity, acceleration (force), stopping inside the stroke
            a_lo, a_hi = v - a * dt, v + a * dt
            hi = min(vm, a_hi, brake_speed(xm - x, dt, a))
            lo = max(-vm, a_lo, -brake_speed(x + xm, dt, a))
            if lo > hi:                    # only from a state outside the limits
                lo = hi = min(max(0.0, a_lo), a_hi)
            u2 = hi if u > hi else (lo if u < lo else u)
            if u > a_hi + 1e-6 * dt or u < a_lo - 1e-6 * dt:
                hits['clip_force' if fbound[i] else 'clip_acceleration'].append(
                    (i, (u - v) / dt))
            xn = x + u2 * dt
            x_new[i] = xm if xn > xm else (-xm if xn < -xm else xn)
            v_new[i] = u2
        self.x = np.array(x_new)
        self.v = np.array(v_new)
        if count:
            for key, chans in hits.items():
                if chans:
                    self.counts[key] += 1
        return self.x, self.v, hits

    def apply(self, cmd):
        """Return ``(limited CommandFrame or None, events)``.

        The command's positions and velocity feed-forward are the reference of
        :meth:`track`. ``events`` is a list of ``(counter key, message)``; None means the
        command was rejected (non-finite) and the caller must go to the safe state.
        """
        events = []
        if not cmd.is_finite():
            self.counts['rejected_non_finite'] += 1
            events.append(('rejected_non_finite', 'command with NaN/Inf set-point rejected'))
            return None, events
        lim = self.limits
        xm, vm = lim.displacement_m, lim.velocity_mps
        _, _, hits = self.track(cmd.position, cmd.velocity, count=False)
        texts = {
            'clip_displacement': (f'displacement set-point beyond +/-{xm * 1e3:.0f} mm', 'm'),
            'clip_velocity': (f'set-point rate beyond {vm} m/s', 'm/s'),
            'clip_force': (f'acceleration needs more than the rated {lim.force_n / 1e3:.0f} kN',
                           'm/s^2'),
            'clip_acceleration': (f'acceleration beyond {lim.acceleration_mps2 / G:.0f} g',
                                  'm/s^2'),
        }
        for key, chans in hits.items():
            if chans:
                self.counts[key] += 1
                text, unit = texts[key]
                events.append((key, f'{text}: ' + ', '.join(
                    f'{ACTUATOR_NAMES[i]}={r:.4g} {unit}' for i, r in chans) + ' clipped'))
        out = cmd.with_actuators(self.x, self.v)
        p = [float(v) for v in cmd.servo_pressure]
        pmax = lim.servo_pressure_max_pa
        pc = [min(max(v, 0.0), pmax) for v in p]
        if pc != p:
            self.counts['clip_pressure'] += 1
            events.append(('clip_pressure', f'servo pressure {p} Pa clipped to '
                           f'[0, {pmax:.3g}] Pa'))
        out.servo_pressure = np.array(pc)
        valves = [int(v) for v in cmd.valves]
        ok = [v if 0 <= v <= VALVE_MAX else VALVE_FAILSAFE for v in valves]
        if ok != valves:
            self.counts['clip_valve'] += 1
            events.append(('clip_valve', f'valve positions {valves} outside 0..'
                           f'{VALVE_MAX}: those valves set fail-safe'))
        out.valves = np.array(ok, dtype=np.uint8)
        return out, events
