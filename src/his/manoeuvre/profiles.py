"""Open-loop driver inputs: ``driver(t) -> (delta_sw, ax_demand)``.

``delta_sw`` is the steering-wheel angle (rad, + = left turn, ISO 8855) and ``ax_demand``
the longitudinal acceleration demand (m/s^2, < 0 brake). Every profile is built from
rate-limited ramps (:class:`Ramps`), so steering rates and braking jerks are bounded and
checked against :data:`MAX_STEER_RATE` (a steering robot's limit) and
:data:`MAX_STEER_ANGLE` (lock to lock of a passenger car).

- :class:`FishhookDriver`: the NHTSA fishhook (Fishhook 1a, Forkenbrock, Garrott, Heitz &
  O'Harra 2002, "A comprehensive experimental examination of test maneuvers that may induce
  on-road, untripped light vehicle rollover", NHTSA DOT HS 809 513): steer to +A at
  720 deg/s, dwell 250 ms, counter-steer to -A at 720 deg/s, hold 3 s, return to 0 at
  720 deg/s. NHTSA sets A = 6.5 delta_0.3g, the steering-wheel angle that gives 0.3 g
  steady-state lateral acceleration (slowly increasing steer at 50 mph). The thesis shows
  the profile only as Figure 3.10 (no numbers); the manoeuvre starts at 0.5 s (Section 4.7.2).
- :class:`SineSteerDriver` and :func:`slalom`: an open-loop sine steer at the cone-passing
  frequency ``f = v / (2 d)`` (one steering cycle per two cones d apart), with a raised-cosine
  envelope over the first half cycle; the amplitude comes from the kinematic curvature of a
  sine path through the cones (:func:`slalom_amplitude`).
- :class:`BrakeSteerDriver`: the highway exit of Section 3.6.4 / 4.7.3: a brake of
  ``decel`` (0.4 g) for 4 s and a step steer (rate-limited) in its last 2 s, kept after the
  brake is released.
"""

import math
from bisect import bisect_right

import numpy as np

from his.errors import ParameterError

GRAVITY = 9.80665                        # m/s^2
MAX_STEER_ANGLE = np.deg2rad(900.0)      # rad; passenger cars are ~ +-540..720 deg lock
MAX_STEER_RATE = np.deg2rad(1500.0)      # rad/s; steering robots reach ~1000-1500 deg/s
MAX_JERK = 200.0                         # m/s^3; a brake builds up in >= ~50 ms
MAX_DECEL = 1.2 * GRAVITY                # m/s^2
NHTSA_RATE = np.deg2rad(720.0)           # rad/s, Fishhook 1a steering rate
NHTSA_DWELL_S = 0.25                     # s, Fishhook 1a dwell
NHTSA_HOLD_S = 3.0                       # s, counter-steer hold
NHTSA_SCALE = 6.5                        # A = 6.5 delta_0.3g
EXIT_STEER = np.deg2rad(30.0)            # rad, Section 4.7.3 step steer
EXIT_STEER_RATE = np.deg2rad(400.0)      # rad/s, our choice for the 'step' (not in the thesis)


def _check(key, value, ok, what):
    if not (np.all(np.isfinite(value)) and ok):
        raise ParameterError(f'driver {key} = {value!r} must be {what}')


def interp_scalar(x, xp, fp):
    """``np.interp(x, xp, fp)`` for one float ``x`` on Python lists, same arithmetic.

    Transcribes numpy's ``arr_interp`` (numpy/_core/src/multiarray/compiled_base.c, numpy
    2.x) for a scalar: the interval is the last ``j`` with ``xp[j] <= x`` (so of repeated
    breakpoints the last one wins), ``x`` on a breakpoint or at/after the last one returns
    ``fp[j]``, before the first ``fp[0]``, after the last ``fp[-1]``; NaN returns NaN except
    with a single breakpoint, where numpy returns ``fp[0]``. tests/unit/manoeuvre checks it
    against numpy bit for bit.

    Parameters
    ----------
    x : float
    xp : list of float, length n >= 1
        Breakpoints, non-decreasing.
    fp : list of float, length n

    Returns
    -------
    float
    """
    n = len(xp)
    if n == 1:               # numpy: left, right and the value are all fp[0] (NaN too)
        return fp[0]
    if x != x:
        return x
    if x > xp[-1]:
        return fp[-1]
    if x < xp[0]:
        return fp[0]
    j = bisect_right(xp, x) - 1
    if j == n - 1 or xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    r = slope * (x - xp[j]) + fp[j]
    if math.isnan(r):        # numpy: if NaN one way, try from the right end
        r = slope * (x - xp[j + 1]) + fp[j + 1]
        if math.isnan(r) and fp[j] == fp[j + 1]:
            r = fp[j]
    return r


class Ramps:
    """A piecewise-linear signal made of rate-limited ramps.

    The signal starts at ``initial``; each segment ``(t_start, target, rate)`` moves it from
    its current value to ``target`` starting at ``t_start`` with slope ``+-rate``. Segments
    must start in order and may not start before the previous ramp has ended.

    Parameters
    ----------
    segments : sequence of (float, float, float)
        (start time s, target value, rate value/s > 0).
    initial : float
    max_rate : float
        Upper bound on every rate.
    name : str
        Used in error messages.
    """

    def __init__(self, segments, initial=0.0, max_rate=np.inf, name='signal'):
        times, values = [0.0], [float(initial)]
        for t0, target, rate in segments:
            _check(f'{name} ramp start', t0, t0 >= times[-1], f'>= {times[-1]:.6g} s (the end '
                   f'of the previous ramp)')
            _check(f'{name} rate', rate, 0 < rate <= max_rate, f'in (0, {max_rate:.6g}]')
            _check(f'{name} target', target, True, 'finite')
            t1 = t0 + abs(target - values[-1]) / rate
            times += [t0, t1]
            values += [values[-1], float(target)]
        self.times, self.values = np.array(times), np.array(values)
        self._xp, self._fp = self.times.tolist(), self.values.tolist()

    def __call__(self, t):
        """The signal at ``t`` (s): ``float(np.interp(t, times, values))``.

        A scalar takes :func:`interp_scalar` (the same formula on Python floats, about 10x
        cheaper at 1 kHz); anything else goes to :func:`numpy.interp`.
        """
        if isinstance(t, (float, int)):
            return interp_scalar(float(t), self._xp, self._fp)
        return float(np.interp(t, self.times, self.values))

    @property
    def end_time(self):
        """Time (s) after which the signal is constant."""
        return float(self.times[-1])


class FishhookDriver:
    """The NHTSA fishhook (Fishhook 1a) steering input at constant throttle (ax = 0).

    Parameters
    ----------
    amplitude : float
        A (rad, steering wheel), in (0, MAX_STEER_ANGLE]; NHTSA: 6.5 delta_0.3g.
    rate : float
        Steering rate (rad/s); NHTSA 720 deg/s.
    dwell : float
        Time at +A before the counter-steer (s); NHTSA 0.25 s.
    hold : float
        Time at -A (s); NHTSA 3 s.
    t_start : float
        Start of the first steer (s); the thesis enters at 0.5 s (Section 4.7.2).
    direction : {+1, -1}
        +1 steers left first.
    """

    pure = True      # a function of t alone (his.sim.car10dof_sim)

    def __init__(self, amplitude, rate=NHTSA_RATE, dwell=NHTSA_DWELL_S, hold=NHTSA_HOLD_S,
                 t_start=0.5, direction=1):
        _check('amplitude_rad', amplitude, 0 < amplitude <= MAX_STEER_ANGLE,
               f'in (0, {MAX_STEER_ANGLE:.4g}] rad')
        _check('dwell_s', dwell, 0 <= dwell <= 10, 'in [0, 10] s')
        _check('hold_s', hold, 0 <= hold <= 30, 'in [0, 30] s')
        _check('t_start_s', t_start, t_start >= 0, '>= 0 s')
        if direction not in (1, -1):
            raise ParameterError(f'driver direction = {direction!r} must be +1 or -1')
        a = direction * amplitude
        t1 = t_start + amplitude / rate
        t2 = t1 + dwell
        t3 = t2 + 2 * amplitude / rate + hold
        self.amplitude, self.rate, self.dwell, self.hold = amplitude, rate, dwell, hold
        self.t_start = t_start
        self.steer = Ramps([(t_start, a, rate), (t2, -a, rate), (t3, 0.0, rate)],
                           max_rate=MAX_STEER_RATE, name='steer')

    def __call__(self, t):
        return self.steer(t), 0.0

    @property
    def end_time(self):
        return self.steer.end_time


class SineSteerDriver:
    """``delta_sw = A w(t) sin(2 pi f (t - t0))`` for ``cycles`` periods, then 0; ax = 0.

    ``w`` rises as a raised cosine over the first ``ramp_cycles`` periods (softens the start so
    the heading does not jump), then is 1.

    Parameters
    ----------
    amplitude : float
        A (rad), in (0, MAX_STEER_ANGLE].
    frequency : float
        f (Hz), in (0, 5]; the peak rate 2 pi f A must not exceed MAX_STEER_RATE.
    t_start : float
        t0 (s).
    cycles : float
        Number of periods (> 0).
    ramp_cycles : float
        Envelope rise (periods), in [0, cycles].
    """

    pure = True      # a function of t alone (his.sim.car10dof_sim)

    def __init__(self, amplitude, frequency, t_start=0.5, cycles=4.0, ramp_cycles=0.5):
        _check('amplitude_rad', amplitude, 0 < amplitude <= MAX_STEER_ANGLE,
               f'in (0, {MAX_STEER_ANGLE:.4g}] rad')
        _check('frequency_hz', frequency, 0 < frequency <= 5, 'in (0, 5] Hz')
        _check('cycles', cycles, 0 < cycles <= 1000, 'in (0, 1000]')
        _check('ramp_cycles', ramp_cycles, 0 <= ramp_cycles <= cycles, 'in [0, cycles]')
        _check('t_start_s', t_start, t_start >= 0, '>= 0 s')
        peak_rate = 2 * np.pi * frequency * amplitude
        _check('peak steering rate (rad/s)', peak_rate, peak_rate <= MAX_STEER_RATE,
               f'<= {MAX_STEER_RATE:.4g} rad/s: lower the amplitude or the frequency')
        self.amplitude, self.frequency, self.t_start = amplitude, frequency, t_start
        self.cycles, self.ramp_cycles = cycles, ramp_cycles

    def __call__(self, t):
        phase = (t - self.t_start) * self.frequency          # periods since the start
        if phase <= 0 or phase >= self.cycles:
            return 0.0, 0.0
        w = 1.0
        if phase < self.ramp_cycles:
            w = 0.5 * (1 - np.cos(np.pi * phase / self.ramp_cycles))
        return float(self.amplitude * w * np.sin(2 * np.pi * phase)), 0.0

    @property
    def end_time(self):
        return self.t_start + self.cycles / self.frequency


def slalom_amplitude(lateral_offset, cone_spacing, wheelbase, steering_ratio):
    """Steering-wheel amplitude (rad) of a sine path ``y = Y sin(pi x / d)`` through cones d apart.

    Kinematic (Ackermann, small angle, no understeer): road-wheel angle = wheelbase x
    curvature, peak curvature ``Y (pi / d)^2``; the steering-wheel angle is the steering
    ratio times the road-wheel angle. At 30 km/h with Y = 1 m and d = 10 m the path's peak
    lateral acceleration ``v^2 Y (pi / d)^2`` is 0.70 g, the level of the thesis's field test
    (Section 7.3.5).
    """
    for key, val in (('lateral_offset_m', lateral_offset), ('cone_spacing_m', cone_spacing),
                     ('wheelbase_m', wheelbase), ('steering_ratio', steering_ratio)):
        _check(key, val, val > 0, '> 0')
    return float(steering_ratio * wheelbase * lateral_offset * (np.pi / cone_spacing) ** 2)


def slalom(speed, amplitude, cone_spacing=10.0, cones=6, t_start=0.5):
    """Open-loop slalom: a sine steer at the cone-passing frequency ``v / (2 d)``.

    Parameters
    ----------
    speed : float
        Vehicle speed (m/s), > 0.
    amplitude : float
        Steering-wheel amplitude (rad), e.g. :func:`slalom_amplitude`.
    cone_spacing : float
        d (m), > 0 (thesis Section 7.3.5: 10 m).
    cones : int
        Cones passed (half periods), >= 1.
    """
    _check('speed_mps', speed, 0 < speed <= 70, 'in (0, 70] m/s')
    _check('cone_spacing_m', cone_spacing, 0 < cone_spacing <= 100, 'in (0, 100] m')
    _check('cones', cones, int(cones) == cones and cones >= 1, 'an integer >= 1')
    return SineSteerDriver(amplitude, speed / (2 * cone_spacing), t_start=t_start,
                           cycles=cones / 2, ramp_cycles=min(0.5, cones / 2))


class BrakeSteerDriver:
    """Highway exit (Section 3.6.4): brake ``decel`` for ``brake_s``, step steer in its end.

    The brake demand ramps to ``-decel`` at ``jerk`` from ``t_brake`` and back to 0 at
    ``t_brake + brake_s``; the steer ramps to ``steer`` at ``steer_rate`` from
    ``t_brake + brake_s - steer_lead_s`` and is held (the thesis: "a step steering wheel
    input during the last 2 seconds of the braking operation"; Section 4.7.3: 30 deg).

    Parameters
    ----------
    decel : float
        Deceleration (m/s^2), in (0, MAX_DECEL]; the thesis: 0.4 g.
    brake_s : float
        Brake duration (s), > 0 (4 s).
    steer : float
        Steering-wheel step (rad), |steer| <= MAX_STEER_ANGLE, + = left.
    steer_lead_s : float
        Steer start before the end of braking (s), in [0, brake_s] (2 s).
    t_brake : float
        Brake start (s), >= 0.
    jerk : float
        Brake build-up and release rate (m/s^3), in (0, MAX_JERK].
    steer_rate : float
        Steering rate of the step (rad/s), in (0, MAX_STEER_RATE].
    """

    pure = True      # a function of t alone (his.sim.car10dof_sim)

    def __init__(self, decel=0.4 * GRAVITY, brake_s=4.0, steer=EXIT_STEER,
                 steer_lead_s=2.0, t_brake=0.0, jerk=40.0, steer_rate=EXIT_STEER_RATE):
        _check('decel_mps2', decel, 0 < decel <= MAX_DECEL, f'in (0, {MAX_DECEL:.4g}] m/s^2')
        _check('brake_s', brake_s, 0 < brake_s <= 60, 'in (0, 60] s')
        _check('steer_rad', steer, abs(steer) <= MAX_STEER_ANGLE,
               f'within +-{MAX_STEER_ANGLE:.4g} rad')
        _check('steer_lead_s', steer_lead_s, 0 <= steer_lead_s <= brake_s, 'in [0, brake_s] s')
        _check('t_brake_s', t_brake, t_brake >= 0, '>= 0 s')
        _check('jerk_mps3', jerk, 0 < jerk <= MAX_JERK, f'in (0, {MAX_JERK}] m/s^3')
        self.decel, self.brake_s, self.steer_step, self.t_brake = decel, brake_s, steer, t_brake
        self.t_steer = t_brake + brake_s - steer_lead_s
        self.ax = Ramps([(t_brake, -decel, jerk), (t_brake + brake_s, 0.0, jerk)],
                        max_rate=MAX_JERK, name='ax_demand')
        self.steer = Ramps([(self.t_steer, steer, steer_rate)] if steer else [],
                           max_rate=MAX_STEER_RATE, name='steer')

    def __call__(self, t):
        return self.steer(t), self.ax(t)

    @property
    def end_time(self):
        return max(self.ax.end_time, self.steer.end_time)


def driver_from_config(cfg, *, speed=None, wheelbase=None, steering_ratio=None):
    """Build a driver from a scenario's ``driver`` mapping (None or type 'none' = no driver).

    Keys (angles in degrees as the names say, converted to rad):

    - ``fishhook``: ``amplitude_deg``, ``rate_deg_s`` (720), ``dwell_s`` (0.25),
      ``hold_s`` (3), ``t_start_s`` (0.5), ``direction`` (+1).
    - ``sine_steer``: ``amplitude_deg``, ``frequency_hz``, ``t_start_s``, ``cycles``,
      ``ramp_cycles``.
    - ``slalom``: ``cone_spacing_m`` (10), ``cones`` (6), ``t_start_s``, and either
      ``amplitude_deg`` or ``lateral_offset_m`` (amplitude by :func:`slalom_amplitude` from
      the vehicle's wheelbase and steering ratio).
    - ``brake_steer``: ``decel_g`` (0.4), ``brake_s`` (4), ``steer_deg`` (30),
      ``steer_lead_s`` (2), ``t_brake_s`` (0), ``jerk_mps3`` (40), ``steer_rate_deg_s`` (400).
    """
    if cfg is None:
        return None
    cfg = dict(cfg)
    kind = cfg.pop('type', 'none')
    allowed = {
        'none': set(),
        'fishhook': {'amplitude_deg', 'rate_deg_s', 'dwell_s', 'hold_s', 't_start_s',
                     'direction'},
        'sine_steer': {'amplitude_deg', 'frequency_hz', 't_start_s', 'cycles', 'ramp_cycles'},
        'slalom': {'cone_spacing_m', 'cones', 't_start_s', 'amplitude_deg', 'lateral_offset_m'},
        'brake_steer': {'decel_g', 'brake_s', 'steer_deg', 'steer_lead_s', 't_brake_s',
                        'jerk_mps3', 'steer_rate_deg_s'},
    }
    if kind not in allowed:
        raise ParameterError(f'driver type {kind!r} unknown; expected one of {sorted(allowed)}')
    extra = sorted(set(cfg) - allowed[kind])
    if extra:
        raise ParameterError(f'driver {kind}: unknown keys {extra}; expected '
                             f'{sorted(allowed[kind])}')

    def deg(key, default=None):
        if key not in cfg and default is None:
            raise ParameterError(f'driver {kind} needs {key}')
        try:
            return float(np.deg2rad(float(cfg.get(key, default))))
        except (TypeError, ValueError):
            raise ParameterError(
                f'driver {kind}: {key} = {cfg.get(key)!r} is not a number of degrees '
                f"('nhtsa' is resolved by his.scenarios, which knows the car)") from None

    if kind == 'none':
        return None
    if kind == 'fishhook':
        return FishhookDriver(deg('amplitude_deg'), rate=deg('rate_deg_s', 720.0),
                              dwell=float(cfg.get('dwell_s', NHTSA_DWELL_S)),
                              hold=float(cfg.get('hold_s', NHTSA_HOLD_S)),
                              t_start=float(cfg.get('t_start_s', 0.5)),
                              direction=int(cfg.get('direction', 1)))
    if kind == 'sine_steer':
        return SineSteerDriver(deg('amplitude_deg'), float(cfg['frequency_hz']),
                               t_start=float(cfg.get('t_start_s', 0.5)),
                               cycles=float(cfg.get('cycles', 4.0)),
                               ramp_cycles=float(cfg.get('ramp_cycles', 0.5)))
    if kind == 'slalom':
        if speed is None:
            raise ParameterError('driver slalom needs the scenario speed')
        spacing = float(cfg.get('cone_spacing_m', 10.0))
        if 'amplitude_deg' in cfg:
            amp = deg('amplitude_deg')
        elif 'lateral_offset_m' in cfg:
            if wheelbase is None or steering_ratio is None:
                raise ParameterError('driver slalom with lateral_offset_m needs the vehicle '
                                     'wheelbase and steering ratio')
            amp = slalom_amplitude(float(cfg['lateral_offset_m']), spacing, wheelbase,
                                   steering_ratio)
        else:
            raise ParameterError('driver slalom needs amplitude_deg or lateral_offset_m')
        return slalom(speed, amp, cone_spacing=spacing, cones=cfg.get('cones', 6),
                      t_start=float(cfg.get('t_start_s', 0.5)))
    return BrakeSteerDriver(decel=float(cfg.get('decel_g', 0.4)) * GRAVITY,
                            brake_s=float(cfg.get('brake_s', 4.0)),
                            steer=deg('steer_deg', 30.0),
                            steer_lead_s=float(cfg.get('steer_lead_s', 2.0)),
                            t_brake=float(cfg.get('t_brake_s', 0.0)),
                            jerk=float(cfg.get('jerk_mps3', 40.0)),
                            steer_rate=deg('steer_rate_deg_s', 400.0))
