"""The plant's actuator: the latest command and circuit configuration in, corner forces out.

:class:`ActuatorModel` turns the latest command into the suspension forces ``f_act``
(4,) [N] (FL, FR, RL, RR; positive pushes the body up and the wheel down, the CarInputs
contract) at plant time ``t``:

- ``full_active``: ideal force actuators, ``f_act = force``.
- ``active_his`` with the hydraulics model (``hydraulics='auto'|'model'``): the commanded
  load pressure drives the eq 7.15 pressure control unit (servo dynamics, pressure limit),
  the commanded configuration drives the directional valve set (finite switching time,
  sign ramping through zero), and
  ``f_act = s(t) * a * dp(t)`` with the effective area ``a = (A_top + A_ann) / 2`` of
  :mod:`his.hydraulics.valves`.
- ``active_his`` ideal (``hydraulics='ideal'``): the documented ideal actuator
  ``f_act = a * dp_cmd * s(config)`` (instant pressure and valves), with ``a`` the
  same default cylinder area (D = 50 mm, d = 25 mm).

The servo model is a causal zero-order hold: ``forces(t, s_dot)`` first integrates eq 7.15
over ``[t_prev, t]`` with the command (and the strut rates ``s_dot``) held since ``t_prev``,
then holds the command current at t (computed from the state at t) from t on. With strut
rates the servo is flow-limited (``PressureControlUnit.derivatives_with_flow``, load flow
``a pattern . s_dot``: the valve's rated flow and the relief valve), the model of the
offline studies (``his.control.studies``, ``ActiveHIS(flow_limited=True)``). The valve set
is commanded at the CircuitConfig's stamp.

Passive/locked configurations give no servo force here: the passive circuit forces and the
stiffness of locked struts belong to the plant's suspension model. A command that is
missing, disabled, non-finite or older than ``timeout_s`` (plant time against its stamp)
gives zero force and is counted (``stale``/``disabled``/``rejected``).

:class:`PressureUnitModel` is the controller's open-loop copy of the same pressure unit,
which gives it the ``dp``/``dp_dot`` states of the gains that use them.

The plant node feeds :class:`ActuatorModel` from its topics through
:class:`his_ros.actuation.ActuationInput`; the offline closed loop
(:func:`his.sim.closed_loop.closed_loop`) and ``his demo``'s servo replay call it directly.
"""

import math

import numpy as np

from his.errors import ParameterError
from his.hydraulics.cylinders import CylinderSet
from his.hydraulics.pressure_unit import LOAD_CAPACITANCE, PressureControlUnit
from his.hydraulics.servo_kernel import load_servo
from his.hydraulics.valves import DirectionalValveSet
from his.ranges import FORCE_N, PRESSURE_PA

#: Defaults of the plant's ``actuation.*`` parameters (plant_node specs, offline loop).
ACTUATION_DEFAULTS = {'enabled': False, 'architecture': 'active_his', 'hydraulics': 'auto',
                      'timeout_s': 0.05, 'flow_limited': True}

#: Sign pattern of each CircuitConfig constant (FL, FR, RL, RR); PASSIVE=0 ... LOCKED=5.
_CONFIG_NAMES = ('passive', 'bounce', 'pitch', 'roll', 'articulation', 'locked')
_PATTERNS = {'bounce': (1, 1, 1, 1), 'pitch': (1, 1, -1, -1), 'roll': (1, -1, 1, -1),
             'articulation': (1, -1, -1, 1)}
#: Default cylinder (bore 50 mm, rod 25 mm), effective area (A_top + A_ann) / 2 (m^2).
DEFAULT_AREA_M2 = (math.pi * 0.05 ** 2 / 4 + (math.pi * 0.05 ** 2 / 4
                                              - math.pi * 0.025 ** 2 / 4)) / 2


def strut_rates(L, q7_dot):
    """Strut deflection rates ``s_dot = L^T [z_s, theta, phi]_dot - z_u_dot`` (4,) [m/s].

    ``L`` (3, 4) the corner map of :class:`his.models.linear.LinearVehicleModel`, ``q7_dot``
    (7,) the 7-DOF velocity (VehicleState.q_dot). The plant (``Car10Plant.strut_rates``) and
    a replay of a recorded run use this one expression, so they agree bit for bit.
    """
    qd = np.asarray(q7_dot, dtype=float)
    return qd[:3] @ L - qd[3:]


class ActuatorModel:
    """Latest actuator command -> corner forces (module docstring).

    Parameters
    ----------
    architecture : {'active_his', 'full_active'}
    hydraulics : {'auto', 'model', 'ideal'}
        'model' and 'auto': the :mod:`his.hydraulics` servo and valve model; 'ideal': instant
        pressure and valves.
    timeout_s : float
        Command age (plant time) beyond which the force is zero (s).
    area_m2 : float, optional
        Effective cylinder area (m^2); default from the hydraulics model or
        :data:`DEFAULT_AREA_M2`.
    switch_time_s : float
        Directional valve switching time of the model (s).
    flow_limited : bool
        With the hydraulics model and strut rates given to :meth:`forces`, limit the servo
        to its rated flow (``derivatives_with_flow``); False = eq 7.15 alone.
    """

    def __init__(self, architecture=ACTUATION_DEFAULTS['architecture'],
                 hydraulics=ACTUATION_DEFAULTS['hydraulics'],
                 timeout_s=ACTUATION_DEFAULTS['timeout_s'], area_m2=None, switch_time_s=0.04,
                 flow_limited=ACTUATION_DEFAULTS['flow_limited']):
        if architecture not in ('active_his', 'full_active'):
            raise ParameterError(f'actuation architecture {architecture!r} unknown; expected '
                                 "'active_his' or 'full_active'")
        if hydraulics not in ('auto', 'model', 'ideal'):
            raise ParameterError(f"actuation hydraulics {hydraulics!r}; expected 'auto', "
                                 "'model' or 'ideal'")
        if not (math.isfinite(timeout_s) and timeout_s > 0):
            raise ParameterError(f'actuation timeout_s = {timeout_s!r} must be > 0')
        self.architecture = architecture
        self.flow_limited = bool(flow_limited)
        self.modelled = hydraulics != 'ideal' and architecture == 'active_his'
        self.timeout_s = float(timeout_s)
        if self.modelled:
            cyl = CylinderSet()
            default_area = (cyl.area_top + cyl.area_annulus) / 2
            self.pcu = PressureControlUnit()
            self.x_pcu = self.pcu.initial_state()
            self.valves = DirectionalValveSet('passive', switch_time=switch_time_s)
        else:
            default_area = np.full(4, DEFAULT_AREA_M2)
        self.area = np.broadcast_to(np.asarray(default_area if area_m2 is None else area_m2,
                                               dtype=float), (4,)).copy()
        self.command = None        # (t_stamp, sample_index, enabled, pressure, force (4,))
        self.config = 'passive'
        self.t = None
        self.counts = {'stale': 0, 'disabled': 0, 'rejected': 0}
        self.dp = 0.0              # load pressure of the last forces() call (Pa)
        self.p_held = 0.0          # pressure command held since the last forces() call (Pa)
        self.s_dot_held = None     # strut rates (4,) [m/s] held since then (None = no flow)
        self._unit_of = None       # the pcu whose coefficients _unit holds (_unit_floats)
        self._servo = load_servo() if self.modelled else None
        self.use_c = True          # False: the Python-float servo step (the reference)
        self._servo_out = np.zeros(2)
        self._servo_out_addr = self._servo_out.ctypes.data

    # -- inputs ---------------------------------------------------------------------------
    def set_command(self, t_stamp, sample_index, enabled, pressure, force):
        """Hold a ServoCommand (stamp in s). Non-finite values, and values outside the ranges
        of :mod:`his.ranges`, are rejected (returns False)."""
        force = np.asarray(force, dtype=float).reshape(-1)
        # NaN, Inf and absurd finite values (his.ranges) are rejected before the dynamics;
        # the bounds compared on floats (NaN compares False): a numpy call per bound cost
        # more than the check at 1 kHz
        (f_lo, f_hi), (p_lo, p_hi) = FORCE_N, PRESSURE_PA
        fl = force.tolist()
        if len(fl) != 4 or not (f_lo <= fl[0] <= f_hi and f_lo <= fl[1] <= f_hi
                                and f_lo <= fl[2] <= f_hi and f_lo <= fl[3] <= f_hi) \
                or not p_lo <= float(pressure) <= p_hi or not math.isfinite(t_stamp):
            self.counts['rejected'] += 1
            return False
        self.command = (float(t_stamp), int(sample_index), bool(enabled), float(pressure), force)
        return True

    def set_config(self, config_index, t=None):
        """Hold the commanded circuit configuration (CircuitConfig constant)."""
        if not 0 <= int(config_index) < len(_CONFIG_NAMES):
            self.counts['rejected'] += 1
            return False
        self.config = _CONFIG_NAMES[int(config_index)]
        if self.modelled:
            self.valves.command(self.config, (self.t or 0.0) if t is None else float(t))
        return True

    # -- output ---------------------------------------------------------------------------
    def _held(self, t):
        """(enabled pressure [Pa], force (4,) [N]) of the held command at t, zero if unusable."""
        # a command stamped ahead of plant time by more than the timeout (a clock jump, a
        # wrong stamp) is as unusable as a stale one: it would otherwise never time out
        if self.command is None or abs(t - self.command[0]) > self.timeout_s:
            self.counts['stale'] += 1
            return 0.0, np.zeros(4)
        _, _, enabled, pressure, force = self.command
        if not enabled:
            self.counts['disabled'] += 1
            return 0.0, np.zeros(4)
        return pressure, force

    def _unit_floats(self):
        """The pressure unit's A (row-major), B, C, dp_max and flow_max as Python floats,
        read again whenever ``self.pcu`` is another object."""
        pcu = self.pcu
        if self._unit_of is not pcu:
            (a00, a01), (a10, a11) = pcu.A.tolist()
            b0, b1 = pcu.B[:, 0].tolist()
            c0, c1 = pcu.C[0].tolist()
            self._unit = (a00, a01, a10, a11, b0, b1, c0, c1, float(pcu.limits.dp_max),
                          float(pcu.limits.flow_max))
            # the C step's coefficients (his.hydraulics.servo_kernel): + C_h, c0^2 + c1^2
            self._unit_c = np.array(self._unit + (LOAD_CAPACITANCE, c0 * c0 + c1 * c1))
            self._unit_c_addr = self._unit_c.ctypes.data
            self._unit_of = pcu
        return self._unit

    def _rk4(self, x, held, sd, t0, dt):
        """One RK4 step of the servo state (2,) over [t0, t0 + dt] with the command ``held``
        (Pa) and the strut rates ``sd`` (4,) [m/s] (None = eq 7.15 alone) held.

        The flow-limited right-hand side is
        :meth:`~his.hydraulics.pressure_unit.PressureControlUnit.derivatives_with_flow`
        with ``q_load = (a s_dot) . pattern(tau)``, written out on Python floats for the
        two-state unit (the plant calls it at 1 kHz; a numpy call per stage cost more than
        the arithmetic). tests/unit/hydraulics/test_actuator.py checks it against the
        numpy form to 1e-12. With the compiled kernel the four stages run in C
        (:mod:`his.hydraulics.servo_kernel`, the same operations: bit for bit equal).
        """
        unit = self._unit_floats()
        lim = unit[8]
        u = min(max(float(held), -lim), lim)
        if sd is None:
            q0 = qh = q1 = None
        else:
            (a0, a1, a2, a3), (v0, v1, v2, v3) = self.area.tolist(), np.asarray(sd, float).tolist()
            a0, a1, a2, a3 = a0 * v0, a1 * v1, a2 * v2, a3 * v3      # area * s_dot
            valves = self.valves
            s0, s1, s2, s3 = valves.pattern_list(t0)
            q0 = qh = q1 = s0 * a0 + s1 * a1 + s2 * a2 + s3 * a3
            if valves.progress(t0) < 1.0:      # switching (settled: the same pattern later)
                s0, s1, s2, s3 = valves.pattern_list(t0 + dt / 2)
                qh = s0 * a0 + s1 * a1 + s2 * a2 + s3 * a3
                s0, s1, s2, s3 = valves.pattern_list(t0 + dt)
                q1 = s0 * a0 + s1 * a1 + s2 * a2 + s3 * a3
        x0, x1 = x.tolist() if isinstance(x, np.ndarray) else (float(x[0]), float(x[1]))
        if self._servo is not None and self.use_c:
            self._servo(self._unit_c_addr, x0, x1, u, sd is not None,
                        0.0 if sd is None else q0, 0.0 if sd is None else qh,
                        0.0 if sd is None else q1, dt, self._servo_out_addr)
            return self._servo_out.copy()
        return np.array(_rk4_floats(unit, u, x0, x1, q0, qh, q1, dt))

    def forces(self, t, s_dot=None):
        """Corner forces f_act (4,) [N] at plant time t (s), advancing the servo/valve model.

        ``s_dot`` (4,) [m/s]: the strut deflection rates at t (FL, FR, RL, RR, the plant's
        ``s = L^T q_body - z_u``). With the hydraulics model they are held over the next
        interval (as the command) and the servo integrates
        :meth:`~his.hydraulics.pressure_unit.PressureControlUnit.derivatives_with_flow`
        with the load flow ``q_load = a pattern(tau) . s_dot`` (rated valve flow, relief
        valve), as the offline studies' ``ActiveHIS(flow_limited=True)`` do. None (or
        non-finite rates, counted ``rejected``) = eq 7.15 alone over the next interval.
        """
        t = float(t)
        if s_dot is not None:
            s_dot = np.asarray(s_dot, dtype=float).reshape(-1)
            if s_dot.shape != (4,) or not all(map(math.isfinite, s_dot.tolist())):
                self.counts['rejected'] += 1
                s_dot = None
        if not self.flow_limited:
            s_dot = None
        dt = 0.0 if self.t is None else max(0.0, t - self.t)
        self.t = t
        pressure, force = self._held(t)
        if self.architecture == 'full_active':
            return force.copy()
        if not self.modelled:
            self.dp = pressure if self.config in _PATTERNS else 0.0
            pattern = np.asarray(_PATTERNS.get(self.config, (0, 0, 0, 0)), dtype=float)
            return self.area * self.dp * pattern
        if dt > 0:   # RK4 of eq 7.15 with the previous command held over [t_prev, t]
            self.x_pcu = self._rk4(self.x_pcu, self.p_held, self.s_dot_held, t - dt, dt)
        self.p_held = pressure       # zero-order hold from t on (causal: acts after t)
        self.s_dot_held = s_dot      # the strut rates at t, held over the next interval
        self.dp = dp = self.pcu.output(self.x_pcu)
        # area * dp * pattern(t), per corner on floats (same products in the same order)
        return np.array([a * dp * s for a, s in zip(self.area.tolist(),
                                                    self.valves.pattern_list(t), strict=True)])


def _rk4_floats(unit, u, x0, x1, q0, qh, q1, dt):
    """The servo's RK4 step on Python floats (:meth:`ActuatorModel._rk4`): ``unit`` the
    coefficients of :meth:`ActuatorModel._unit_floats`, ``u`` the saturated command (Pa),
    ``q0, qh, q1`` the load flows (m^3/s) at t0, t0 + dt/2, t0 + dt (None: eq 7.15 alone).
    Returns the state after ``dt`` (s) as two floats."""
    a00, a01, a10, a11, b0, b1, c0, c1, lim, qmax = unit
    cap, cc = LOAD_CAPACITANCE, c0 * c0 + c1 * c1

    def f(x0, x1, q_load):
        d0 = a00 * x0 + a01 * x1 + b0 * u
        d1 = a10 * x0 + a11 * x1 + b1 * u
        if q_load is None:
            return d0, d1
        rate = c0 * d0 + c1 * d1                # pressure rate eq 7.15 asks for (Pa/s)
        q_v = min(max(cap * rate + q_load, -qmax), qmax)
        actual = (q_v - q_load) / cap
        p = c0 * x0 + c1 * x1
        if abs(p) >= lim and actual * p > 0:
            actual = 0.0                        # relief valve: the excess flow bypasses
        if actual != rate:
            d0 += (actual - rate) * c0 / cc
            d1 += (actual - rate) * c1 / cc
        return d0, d1
    k1 = f(x0, x1, q0)
    k2 = f(x0 + dt / 2 * k1[0], x1 + dt / 2 * k1[1], qh)
    k3 = f(x0 + dt / 2 * k2[0], x1 + dt / 2 * k2[1], qh)
    k4 = f(x0 + dt * k3[0], x1 + dt * k3[1], q1)
    return (x0 + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
            x1 + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]))


class PressureUnitModel:
    """Open-loop copy of the pressure control unit (eq 7.15) giving the dp, dp_dot states.

    The controller drives it with its own commands (zero-order hold between its samples);
    the discretisation ``expm([[A, B], [0, 0]] dt)`` is cached for the last ``dt``.
    """

    def __init__(self):
        from scipy.linalg import expm  # scipy.linalg: deferred, only gains with dp need it
        self.unit = PressureControlUnit()
        self._expm = expm
        self.x = self.unit.initial_state()
        self._cache = {}

    def advance(self, dt, dp_cmd):
        """Zero-order-hold step of ``dt`` (s) with the command ``dp_cmd`` (Pa) held."""
        if dt <= 0:
            return
        key = round(dt * 1e9)
        if key not in self._cache:
            n = self.x.size
            M = np.zeros((n + 1, n + 1))
            M[:n, :n], M[:n, n] = self.unit.A, self.unit.B[:, 0]
            E = self._expm(M * dt)
            self._cache = {key: (E[:n, :n], E[:n, n])}
        Ad, Bd = self._cache[key]
        self.x = Ad @ self.x + Bd * self.unit.saturate(dp_cmd)

    def states(self, dp_cmd):
        """(dp [Pa], dp_dot [Pa/s]) now, with ``dp_cmd`` applied."""
        u = self.unit.saturate(dp_cmd)
        return self.unit.output(self.x), float(self.unit.C[0] @ (self.unit.A @ self.x
                                                                   + self.unit.B[:, 0] * u))
