"""Directional-valve set of the reconfigurable active HIS (thesis Figure 6.15, §6.4).

One servo pressure difference ``dp = p_A - p_B`` (Pa) is shared by all four cylinders.
Three two-position directional valves decide which circuit each cylinder's top chamber
sees: the FL cylinder is always plumbed top-to-A; valve V1 crosses the FR cylinder
(top-to-B), V2 the RL and V3 the RR cylinder. The four useful positions are the four
orthogonal corner patterns (wheel order FL FR RL RR)::

    configuration   (V1, V2, V3)   sign pattern s
    bounce          (0, 0, 0)      [+1, +1, +1, +1]
    pitch           (0, 1, 1)      [+1, +1, -1, -1]   (front up = nose up = -theta)
    roll            (1, 0, 1)      [+1, -1, +1, -1]   (left up = +phi)
    articulation    (1, 1, 0)      [+1, -1, -1, +1]

so the corner forces are ``f_i = s_i a dp`` with ``a = (A_top + A_ann) / 2`` (both
circuits offset symmetrically about the working pressure, cf. the equal-area assumption
of eq 7.19). Two more states have no servo force: ``passive`` (servo isolated, circuits on
their accumulators: the passive roll HIS) and ``locked`` (all cylinder ports blocked: the
trapped oil is a stiff spring, see :class:`his.hydraulics.suspensions.LockedStruts`).

Figure 6.15 itself is not legible in our copy of the thesis; this plumbing is ours and
reproduces the four modes the text names (docs/hydraulics.md).

A switch takes ``switch_time`` (s): the valves that change cross their closed centre, so
the sign of their cylinder ramps linearly through zero; when the crossing completes the
cylinder's chambers meet the other circuit and the load pressure drops by the mixing
transient of :func:`switch_pressure_transient`.
"""

import math

import numpy as np

from his.errors import ParameterError

CONFIGURATIONS = ('bounce', 'pitch', 'roll', 'articulation')
STATES = CONFIGURATIONS + ('passive', 'locked')

#: Valve positions (V1 FR, V2 RL, V3 RR; 1 = crossed) of each configuration.
VALVE_POSITIONS = {'bounce': (0, 0, 0), 'pitch': (0, 1, 1), 'roll': (1, 0, 1),
                   'articulation': (1, 1, 0)}


def sign_pattern(config):
    """Corner sign pattern (4,) of a configuration; zeros for passive/locked."""
    if config not in STATES:
        raise ParameterError(f'valve configuration {config!r} unknown; expected one of {STATES}')
    if config not in VALVE_POSITIONS:
        return np.zeros(4)
    v = VALVE_POSITIONS[config]
    return np.array([1.0] + [-1.0 if b else 1.0 for b in v])


def configuration_of_positions(positions):
    """Configuration name of a valve-position triple, or None if it is none of the four."""
    positions = tuple(int(b) for b in positions)
    for name, pos in VALVE_POSITIONS.items():
        if pos == positions:
            return name
    return None


def switch_pressure_transient(dp, n_crossed, volume_fraction=0.25):
    """Load pressure (Pa) right after ``n_crossed`` cylinders change circuit at load ``dp``.

    Each crossed cylinder brings oil at the other circuit's pressure into a circuit; with a
    fraction ``volume_fraction`` of the circuit's oil per cylinder the pressures mix to
    ``dp (1 - 2 n volume_fraction)`` (lossless mixing of equal-compliance volumes). The servo
    then restores the command with its eq 7.15 dynamics.
    """
    if not 0 <= n_crossed <= 3:
        raise ParameterError(f'n_crossed = {n_crossed!r} must be 0..3')
    return dp * (1.0 - 2.0 * n_crossed * volume_fraction)


class DirectionalValveSet:
    """Three directional valves with a finite switching time.

    Parameters
    ----------
    initial : str
        Starting state (one of :data:`STATES`).
    switch_time : float
        Time for a valve to cross over (s), > 0 (default 40 ms, a typical solenoid
        directional valve; the thesis does not give it).
    """

    def __init__(self, initial='passive', switch_time=0.04):
        if not (np.isfinite(switch_time) and 0 < switch_time <= 2.0):
            raise ParameterError(f'valve switch_time = {switch_time!r} s must be in (0, 2] s')
        sign_pattern(initial)
        self.switch_time = float(switch_time)
        self.state = initial
        self._set_ends(sign_pattern(initial), sign_pattern(initial))
        self._t0 = -np.inf
        self.target = initial

    def _set_ends(self, start, end):
        """The switch's start and end patterns (4,), as arrays and as float lists."""
        self._from, self._to = start, end
        self._from_l, self._to_l = start.tolist(), end.tolist()

    def command(self, config, t):
        """Request ``config`` at time t (s); returns the number of cylinders whose sign flips."""
        new = sign_pattern(config)
        if config == self.target:
            return 0
        self._set_ends(self.pattern(t), new)
        self._t0 = float(t)
        self.target = config
        self.state = 'switching'
        return int(np.sum((np.sign(self._from) * np.sign(new)) < 0))

    def progress(self, t):
        """Fraction of the current switch done, 0..1."""
        if not math.isfinite(self._t0):
            return 1.0
        lam = float((t - self._t0) / self.switch_time)
        return 0.0 if lam < 0.0 else (1.0 if lam > 1.0 else lam)    # np.clip; NaN stays

    def pattern(self, t):
        """Effective corner sign pattern (4,) at time t: linear ramp through zero."""
        return np.array(self.pattern_list(t))

    def pattern_list(self, t):
        """:meth:`pattern` as a list of 4 floats, ``(1 - lam) s_from + lam s_to`` per
        corner on Python floats (the 1 kHz actuator's path)."""
        lam = self.progress(t)
        if lam >= 1.0:             # (1 - 1) s_from + 1 s_to is s_to exactly (signs, zeros)
            self.state = self.target
            return self._to_l.copy()
        a = 1 - lam
        return [a * f + lam * g for f, g in zip(self._from_l, self._to_l, strict=True)]

    def is_switching(self, t):
        return self.progress(t) < 1.0
