"""One-channel rig excitation profiles ``p(t) -> (x, v)``: zero, sine, half-sine, table.

Used by :mod:`his.rig.excitation` for the posts (on a mode pattern) and, each on its own,
for the lateral and yaw channels. Units: x in m (rad for a yaw profile), v in m/s (rad/s);
``duration`` in s.
"""

import math

import numpy as np

from his.errors import ParameterError
from his.rig.limits import RigLimits


def finite_value(name, value, positive=False):
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0):
        raise ParameterError(f'excitation {name} = {value!r} must be finite'
                             f'{" and > 0" if positive else ""}')
    return v


# -- one-channel profiles: p(t) -> (x, v) ------------------------------------------------
class Zero:
    """No motion."""

    duration = 0.0

    def __call__(self, t):
        return 0.0, 0.0


class Sine:
    """``x = A w(t) sin(2 pi f t + phase)`` with a raised-cosine fade-in and fade-out.

    Parameters
    ----------
    amplitude : float
        A (m, or rad for a yaw profile).
    frequency : float
        f (Hz), must lie in the rig band (0.1-60 Hz, Table 6.2).
    cycles : float
        Number of cycles (duration = cycles / f).
    fade_cycles : float
        Fade-in/-out length (cycles); 0 = none (a velocity step at t = 0).
    limits : RigLimits, optional
        Band to check the frequency against.
    """

    def __init__(self, amplitude, frequency, cycles=10.0, phase=0.0, fade_cycles=1.0,
                 limits=None):
        self.amplitude = finite_value('amplitude', amplitude)
        self.frequency = finite_value('frequency_hz', frequency, positive=True)
        (limits or RigLimits()).check_frequency(self.frequency, 'sine')
        self.cycles = finite_value('cycles', cycles, positive=True)
        self.phase = finite_value('phase_rad', phase)
        self.fade = finite_value('fade_cycles', fade_cycles) / self.frequency
        if self.fade < 0 or 2 * self.fade > self.cycles / self.frequency:
            raise ParameterError(f'excitation fade_cycles = {fade_cycles!r} must be in '
                                 f'[0, cycles / 2]')
        self.duration = self.cycles / self.frequency

    def _envelope(self, t):
        T, fd = self.duration, self.fade
        if t <= 0 or t >= T:
            return 0.0, 0.0
        if fd > 0 and t < fd:
            u = math.pi * t / fd
            return 0.5 * (1 - math.cos(u)), 0.5 * math.pi / fd * math.sin(u)
        if fd > 0 and t > T - fd:
            u = math.pi * (T - t) / fd
            return 0.5 * (1 - math.cos(u)), -0.5 * math.pi / fd * math.sin(u)
        return 1.0, 0.0

    def __call__(self, t):
        e, de = self._envelope(t)
        w = 2 * math.pi * self.frequency
        s, c = math.sin(w * t + self.phase), math.cos(w * t + self.phase)
        return self.amplitude * e * s, self.amplitude * (de * s + e * w * c)


class HalfSine:
    """One half-sine pulse ``x = A sin(pi (t - t0) / T)`` for t0 <= t <= t0 + T, else 0.

    Its equivalent frequency ``1 / (2 T)`` must lie in the rig band.
    """

    def __init__(self, amplitude, width_s, start_s=0.0, limits=None):
        self.amplitude = finite_value('amplitude', amplitude)
        self.width = finite_value('width_s', width_s, positive=True)
        self.start = finite_value('start_s', start_s)
        (limits or RigLimits()).check_frequency(1.0 / (2 * self.width), 'half-sine equivalent')
        self.duration = self.start + self.width

    def __call__(self, t):
        u = t - self.start
        if u < 0 or u > self.width:
            return 0.0, 0.0
        k = math.pi / self.width
        return self.amplitude * math.sin(k * u), self.amplitude * k * math.cos(k * u)


class Table:
    """Piecewise-linear profile through samples ``(t_k, x_k)``; holds its end values."""

    def __init__(self, t, x, name='table'):
        self.t = np.asarray(t, dtype=float)
        self.x = np.asarray(x, dtype=float)
        if self.t.ndim != 1 or self.t.size < 2 or self.x.shape != self.t.shape:
            raise ParameterError(f'{name}: need at least two (time, value) samples')
        if not (np.isfinite(self.t).all() and np.isfinite(self.x).all()):
            raise ParameterError(f'{name}: non-finite time or value')
        if np.any(np.diff(self.t) <= 0):
            k = int(np.flatnonzero(np.diff(self.t) <= 0)[0])
            raise ParameterError(f'{name}: time must increase strictly (sample {k + 1}: '
                                 f'{self.t[k + 1]} s after {self.t[k]} s)')
        self.slope = np.diff(self.x) / np.diff(self.t)
        self.duration = float(self.t[-1])

    def __call__(self, t):
        if t <= self.t[0]:
            return float(self.x[0]), 0.0
        if t >= self.t[-1]:
            return float(self.x[-1]), 0.0
        k = int(np.searchsorted(self.t, t, side='right')) - 1
        return float(self.x[k] + self.slope[k] * (t - self.t[k])), float(self.slope[k])
