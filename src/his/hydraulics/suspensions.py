"""Suspension-force systems that plug into the vehicle models.

Every system has the same small interface (corners in the model's wheel order; 4 for the
full car FL FR RL RR, 2 for the roll-plane half car left right)::

    n_states                      number of internal (hydraulic) states
    initial_state()               -> (n_states,)
    evaluate(x, s, s_dot, u, t)   -> (f_act (n_w,) [N], dx (n_states,))

with ``s`` the strut deflections (m, + extension), ``s_dot`` their rates (m/s), ``u`` the
command (None for passive systems) and ``f_act`` the extra force between body and wheel
(CONTRACTS.md sign: + pushes the body up and the wheel down) on top of the model's own
corner springs and dampers. :mod:`his.hydraulics.coupling` closes the loop with the
linear models; the 10-DOF car takes ``f_act`` through ``CarInputs.f_act``.

Passive systems also give ``storage(x, s)`` (J) and ``dissipation(x, s_dot)`` (W) with
``d storage / dt = -f_act . s_dot - dissipation``, the energy balance of the tests.
"""

import numpy as np

from his.errors import DimensionError, ParameterError
from his.hydraulics.cylinders import CylinderSet
from his.hydraulics.passive_his import PassiveHIS
from his.hydraulics.pressure_unit import LOAD_CAPACITANCE, PressureControlUnit
from his.hydraulics.valves import DirectionalValveSet, switch_pressure_transient


class SpringDamperOnly:
    """No anti-roll system: the model's own springs and dampers only (f_act = 0)."""

    n_states = 0
    name = 'spring_damper'

    def __init__(self, n_corners=4):
        self.n_corners = n_corners

    def initial_state(self):
        return np.zeros(0)

    def evaluate(self, x, s, s_dot, u=None, t=0.0):
        return np.zeros(self.n_corners), np.zeros(0)

    def storage(self, x, s):
        return 0.0

    def dissipation(self, x, s_dot=None):
        return 0.0


class AntiRollBar:
    """Front and rear torsion anti-roll bars (N m/rad) between the body and each axle.

    The bar twists by the axle's roll relative to the body, ``(s_L - s_R) / 2t``, and
    pushes the two struts of its axle apart by ``-/+ k (s_L - s_R) / 4t^2``. Defaults:
    Table 7.5's anti-roll bar adds 16.5 kN m/rad in total; §7.3.7 says the front bar is
    "much stiffer", so 70 % front / 30 % rear (our split).

    Parameters
    ----------
    k_front, k_rear : float
        Bar rates (N m/rad), >= 0.
    half_track_front, half_track_rear : float
        (m).
    """

    n_states = 0
    name = 'anti_roll_bar'

    def __init__(self, k_front=0.7 * 16.5e3, k_rear=0.3 * 16.5e3, half_track_front=0.575,
                 half_track_rear=0.575):
        if min(k_front, k_rear) < 0 or min(half_track_front, half_track_rear) <= 0:
            raise ParameterError(f'anti-roll bar k_front = {k_front!r}, k_rear = {k_rear!r} '
                                 'must be >= 0 and the half tracks > 0')
        self.k = np.array([k_front, k_rear])
        self.t = np.array([half_track_front, half_track_rear])

    def initial_state(self):
        return np.zeros(0)

    def _twist(self, s):
        s = np.asarray(s, float)
        return np.array([(s[0] - s[1]), (s[2] - s[3])]) / (2 * self.t)

    def evaluate(self, x, s, s_dot, u=None, t=0.0):
        m = self.k * self._twist(s)              # moments resisting the axle twist
        f = np.array([-m[0], m[0], -m[1], m[1]]) / np.repeat(2 * self.t, 2)
        return f, np.zeros(0)

    def storage(self, x, s):
        return float(0.5 * self.k @ self._twist(s) ** 2)

    def dissipation(self, x, s_dot=None):
        return 0.0


class LockedStruts:
    """Fail-safe 'locked' valve state: blocked cylinder ports, trapped oil as a stiff spring.

    ``f = -k_lock (s - s_lock) - c_leak s_dot`` with ``k_lock = beta A_top^2 / V_trapped``
    (default: beta 1.2 GPa, 50 mm bore, 0.3 L trapped per cylinder -> 1.5e7 N/m, reduced
    to 2e6 N/m by hose compliance, our value) and the cross-port leakage damping c_leak.
    """

    n_states = 0
    name = 'locked'

    def __init__(self, s_lock=None, k_lock=2e6, c_leak=2e4, n_corners=4):
        self.s_lock = np.zeros(n_corners) if s_lock is None else np.asarray(s_lock, float)
        self.k_lock, self.c_leak = float(k_lock), float(c_leak)
        self._s_dot = np.zeros(n_corners)

    def initial_state(self):
        return np.zeros(0)

    def evaluate(self, x, s, s_dot, u=None, t=0.0):
        self._s_dot = np.asarray(s_dot, float)
        return (-self.k_lock * (np.asarray(s) - self.s_lock) - self.c_leak * self._s_dot,
                np.zeros(0))

    def storage(self, x, s):
        return float(0.5 * self.k_lock * np.sum((np.asarray(s) - self.s_lock) ** 2))

    def dissipation(self, x, s_dot=None):
        sd = self._s_dot if s_dot is None else np.asarray(s_dot, float)
        return float(self.c_leak * np.sum(sd ** 2))


class ActiveHIS:
    """One servo pressure over the reconfigurable circuit (thesis §6.4, eq 7.19).

    ``f_i = pattern_i(t) a dp`` with ``dp`` the output of the eq 7.15 pressure control unit
    driven by the command ``u = dp_cmd`` (Pa) and ``pattern`` the valve set's sign pattern
    (:mod:`his.hydraulics.valves`); ``a = (A_top + A_ann) / 2``. In the ``passive`` and
    ``locked`` valve states the servo is isolated (f = 0 here; use :class:`PassiveHIS` /
    :class:`LockedStruts` for those circuits).

    Parameters
    ----------
    unit : PressureControlUnit, optional
    valves : DirectionalValveSet, optional
        Default: fixed in ``config``.
    config : str
        Initial configuration.
    cylinders : CylinderSet, optional
    n_corners : {4, 2}
        2 for the roll-plane half car (left, right: the FL and FR entries of the pattern).
    flow_limited : bool
        Use the servo valve's rated flow and the relief valve
        (:meth:`PressureControlUnit.derivatives_with_flow`) instead of eq 7.15 alone.
    flow_scale : float
        Cylinder sets the one servo feeds per modelled set (2 on the roll-plane half car
        standing in for the full car's two axles): the load flow is ``flow_scale a s.s_dot``.
    """

    name = 'active_his'

    def __init__(self, unit=None, valves=None, config='roll', cylinders=None, n_corners=4,
                 flow_limited=False, flow_scale=1.0):
        self.unit = unit or PressureControlUnit()
        self.valves = valves or DirectionalValveSet(initial=config)
        self.cyl = cylinders or CylinderSet()
        self.area = float(np.mean(self.cyl.area_top + self.cyl.area_annulus) / 2)
        if n_corners not in (2, 4):
            raise ParameterError(f'ActiveHIS n_corners = {n_corners!r} must be 2 or 4')
        self.n_corners = n_corners
        self.n_states = self.unit.n_states
        if not (np.isfinite(flow_scale) and flow_scale > 0):
            raise ParameterError(f'ActiveHIS flow_scale = {flow_scale!r} must be > 0')
        self.flow_limited, self.flow_scale = bool(flow_limited), float(flow_scale)

    def initial_state(self):
        return self.unit.initial_state()

    def command(self, config, t):
        """Switch the valves to ``config`` at t (s); the mixing transient of
        :func:`~his.hydraulics.valves.switch_pressure_transient` hits the load pressure when
        the crossing completes (applied by :meth:`on_step`). Returns the cylinders crossed."""
        n = self.valves.command(config, t)
        if n:
            self._crossed = n
        return n

    def on_step(self, t, x):
        """Once per simulation step: apply a completed switch's pressure transient to x."""
        n = getattr(self, '_crossed', 0)
        if n and not self.valves.is_switching(t):
            self._crossed = 0
            x = np.array(x, dtype=float)
            p = self.unit.C[0] @ x
            x[1] += (switch_pressure_transient(p, n) - p) / self.unit.C[0, 1]
        return x

    def pattern(self, t):
        pat = self.valves.pattern(t)
        return pat[:2] if self.n_corners == 2 else pat

    def evaluate(self, x, s, s_dot, u=None, t=0.0):
        dp = self.unit.output(x)
        cmd = 0.0 if u is None else float(np.ravel(u)[0])
        pat = self.pattern(t)
        if self.flow_limited:
            q = self.flow_scale * self.area * float(pat @ np.asarray(s_dot, float))
            dx, _ = self.unit.derivatives_with_flow(x, cmd, q)
        else:
            dx = self.unit.derivatives(x, cmd)
        return pat * self.area * dp, dx

    def load_flow(self, s_dot, t=0.0):
        """Servo load flow (m^3/s) so that the delivered power is ``dp * Q``."""
        return float(self.area * self.pattern(t) @ np.asarray(s_dot, float))

    def valve_flow(self, x, s_dot, u=None, t=0.0):
        """Flow the servo valve delivers (m^3/s) at state x, of all ``flow_scale`` sets;
        ``flow_scale * load_flow`` plus the compression flow ``C_h p_dot``."""
        cmd = 0.0 if u is None else float(np.ravel(u)[0])
        q = self.flow_scale * self.load_flow(s_dot, t)
        if self.flow_limited:
            return self.unit.derivatives_with_flow(x, cmd, q)[1]
        return LOAD_CAPACITANCE * float(self.unit.C[0] @ self.unit.derivatives(x, cmd)) + q


class FullActive:
    """Four independent force actuators (Chapter 5 study), each with eq 7.15 dynamics.

    The command ``u`` is the four corner forces (N); each actuator is a pressure unit of
    area ``a`` (same cylinders as the active HIS) so the bandwidths match. With
    ``flow_limited`` each corner has its own servo valve of the same rated flow.
    """

    name = 'full_active'

    def __init__(self, unit=None, cylinders=None, n_corners=4, flow_limited=False):
        self.unit = unit or PressureControlUnit()
        self.cyl = cylinders or CylinderSet()
        self.area = float(np.mean(self.cyl.area_top + self.cyl.area_annulus) / 2)
        self.n_corners = n_corners
        self.n_states = 2 * n_corners
        self.flow_limited = bool(flow_limited)   # each corner's own valve, same rating

    def initial_state(self):
        return np.zeros(self.n_states)

    def evaluate(self, x, s, s_dot, u=None, t=0.0):
        u = np.zeros(self.n_corners) if u is None else np.asarray(u, float).reshape(-1)
        if u.shape != (self.n_corners,):
            raise DimensionError(f'full_active command must have {self.n_corners} forces, '
                                 f'got shape {u.shape}')
        xs = x.reshape(self.n_corners, 2)
        if self.flow_limited:
            qs = self.area * np.asarray(s_dot, float)
            dx = np.concatenate([self.unit.derivatives_with_flow(xi, ui / self.area, qi)[0]
                                 for xi, ui, qi in zip(xs, u, qs, strict=True)])
        else:
            dx = np.concatenate([self.unit.derivatives(xi, ui / self.area)
                                 for xi, ui in zip(xs, u, strict=True)])
        dp = np.array([self.unit.output(xi) for xi in xs])
        return self.area * dp, dx


__all__ = ['ActiveHIS', 'AntiRollBar', 'FullActive', 'LockedStruts', 'PassiveHIS',
           'SpringDamperOnly']
