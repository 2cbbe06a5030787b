"""Fixed-step RK4 simulation of the 10-DOF car (:mod:`his.models.car10dof`).

Inputs, per RK4 stage (t_k, t_k + h/2, t_k+1; the times are ``t_k = k h``, so the last
stage's time is the new sample's and the next step's first):

- road: a *position road* (has ``height(s)``: s (4,) = distance travelled by each wheel's
  contact point since t = 0 (m), returning ``(z (4,), dz_ds (4,))``; the elevation rate is
  ``dz_ds * ds/dt`` with ``ds/dt = v_x - r y_i``) or a *time road* ``road(t) -> (z, z_dot)``;
  a time road with ``time_invariant = True`` (:class:`his.road.FlatRoad`) is evaluated once;
- driver: ``driver(t) -> (delta_sw [rad], ax_demand [m/s^2])``; None = straight ahead at
  zero demand; one with ``pure = True`` (its value depends on t alone) is not called twice
  in a row at the same time;
- actuator: ``actuator(t, x) -> f_act (4,)`` [N], held over each step; or the ``f_act``
  argument of :meth:`Car10DOFSim.step`.

With the compiled kernel a time road is stepped by one C call per step (``step`` of
:mod:`his.models.car10dof_kernel`: the four stages and the new sample's derivative),
with the inputs evaluated once per distinct time; a position road needs the stage
states, so it fills and evaluates each stage from Python. Both give the same numbers
(tests/unit/sim/test_car10dof_sim.py).

Inputs that make no physical sense raise :class:`his.errors.ParameterError` naming the
input, the time and the value: a negative or non-finite speed, a non-finite road or driver
value, a steering-wheel angle beyond the lock (``car.delta_sw_max``).
"""

import ctypes
import math
from dataclasses import dataclass

import numpy as np

from his.errors import DimensionError, ParameterError
from his.models import car10dof_kernel as kernel
from his.models.car10dof import Q7, Q7_DOT, CarInputs, S

_ZERO4 = np.zeros(4)
_VOID_FNS = {}


def _void_fns(lib):
    """The kernel's ``deriv`` and ``step_plan`` with void* arguments: integer addresses
    pass fastest through ctypes."""
    if id(lib) not in _VOID_FNS:
        dll, vp = ctypes.CDLL(lib._name), ctypes.c_void_p
        deriv, step = dll.deriv, dll.step_plan
        deriv.argtypes, deriv.restype = [vp] * 5, None
        step.argtypes, step.restype = [vp, ctypes.c_int], ctypes.c_int
        _VOID_FNS[id(lib)] = deriv, step
    return _VOID_FNS[id(lib)]


@dataclass(frozen=True)
class Car10DOFSample:
    """One sample of the 10-DOF simulation (SI units, wheels FL FR RL RR).

    Attributes
    ----------
    index : int
    t : float
        Time (s).
    x, x_dot : ndarray, shape (24,)
        State and its derivative (``Car10DOF.state_names``).
    q7, q7_dot : ndarray, shape (7,)
        Body-wheel state for the MEM (``[z_s, theta, phi, z_u1..4]``).
    z_g, z_g_dot : ndarray, shape (4,)
        Road elevation (m) and rate (m/s) under each wheel.
    delta_sw, ax_demand : float
        Driver inputs (rad, m/s^2).
    fz : ndarray, shape (4,)
        Tyre normal loads (N), clipped at 0.
    lift_off : ndarray of bool, shape (4,)
        Wheel off the ground (unclipped load <= 0).
    ax, ay : float
        Vehicle accelerations in the yaw frame (m/s^2).
    rcf : float
        Rollover critical factor (-), see :meth:`Car10DOF.rcf`.
    f_act : ndarray, shape (4,)
        Actuator forces applied over the step that produced this sample (N).
    """

    index: int
    t: float
    x: np.ndarray
    x_dot: np.ndarray
    q7: np.ndarray
    q7_dot: np.ndarray
    z_g: np.ndarray
    z_g_dot: np.ndarray
    delta_sw: float
    ax_demand: float
    fz: np.ndarray
    lift_off: np.ndarray
    ax: float
    ay: float
    rcf: float
    f_act: np.ndarray

    @classmethod
    def _of(cls, **fields):
        """A sample from all its fields, without the frozen ``__init__``'s per-field
        ``object.__setattr__`` (10 us at 1 kHz); the simulation's stepping path only."""
        s = object.__new__(cls)
        s.__dict__.update(fields)
        return s


class Car10DOFSim:
    """The 10-DOF car on a road with a driver, stepped with RK4 at a fixed rate.

    Parameters
    ----------
    car : Car10DOF
    road : object
        Position road (``height(s)``) or time road (``road(t)``), see the module docstring.
    driver : callable, optional
        ``driver(t) -> (delta_sw, ax_demand)``.
    speed : float
        Initial forward speed (m/s), finite and >= 0.
    dt : float
        Step (s), in (0, 0.01].
    actuator : callable, optional
        ``actuator(t, x) -> f_act (4,)`` (N), evaluated once per step.
    x0 : array_like, shape (24,), optional
        Initial state (default ``car.initial_state(speed)``).
    """

    def __init__(self, car, road, driver=None, speed=20.0, dt=1e-3, actuator=None, x0=None):
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and 0 < dt <= 0.01):
            raise ParameterError(f'10-DOF step dt = {dt!r} s must be in (0, 0.01] s')
        if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed >= 0):
            raise ParameterError(f'speed = {speed!r} m/s must be finite and >= 0')
        self.car, self.road, self.driver, self.actuator = car, road, driver, actuator
        self.dt = float(dt)
        self.position_road = callable(getattr(road, 'height', None))
        if not self.position_road and not callable(road):
            raise ParameterError('road must have height(s) or be callable as road(t)')
        self.x = (car.initial_state(speed) if x0 is None
                  else np.array(x0, dtype=float).reshape(-1))
        if self.x.shape != (car.n_states,) or not np.all(np.isfinite(self.x)):
            raise DimensionError(f'initial state must be {car.n_states} finite values, '
                                 f'got shape {np.shape(x0)}')
        self.index = 0
        self._f_act = _ZERO4
        # a driver with ``pure = True`` (a function of t alone: his.manoeuvre's) is not
        # called again at the time of its last call (the new sample's time is the next
        # step's first stage time)
        self._driver_pure = bool(getattr(driver, 'pure', False))
        self._driver_last = (math.nan, None)
        self._road_const = None
        if not self.position_road and getattr(road, 'time_invariant', False):
            self._road_const = self._road(0.0, self.x)     # validated once, held
        # fused: one C call per step (time road); else a C call per stage (position road)
        self.fused = car.kernel is not None and not self.position_road
        if car.kernel is not None:   # fixed buffers: their addresses go straight to C
            self._c_deriv, self._c_step_plan = _void_fns(car.kernel)
            self._p_addr = car._p.ctypes.data
            self._xb, self._xs = np.zeros(car.n_states), np.zeros(car.n_states)
            self._k = np.zeros((4, car.n_states))
            # rows: the inputs of RK4 stages 1-4 (the fused step fills row 1 for stages 2
            # and 3, row 2 stays unused; row 3 is also the new sample's)
            self._u = np.zeros((4, kernel.N_U))
            if self._road_const is not None:
                self._u[:, 2:6], self._u[:, 6:10] = self._road_const
            self._xb_addr, self._xs_addr = self._xb.ctypes.data, self._xs.ctypes.data
            # the fused step's output: [x_new (24), x_dot (24), aux (30), inputs (14)] of
            # the new sample
            n = car.n_states
            self._out = np.zeros(2 * n + kernel.N_AUX + kernel.N_U)
            self._out_addr = [self._out.ctypes.data + 8 * k
                              for k in (0, n, 2 * n, 2 * n + kernel.N_AUX)]
            self._fa = np.zeros(4)       # f_act of the fused step (C writes it into rows)
            self._k_addr = [self._k[i].ctypes.data for i in range(4)]
            self._u_addr = [self._u[i].ctypes.data for i in range(4)]
            self._h = np.array([self.dt])
            ad, ob = self._u_addr, self._out_addr
            self._plan = np.array([self._p_addr, self._xb_addr, self._h.ctypes.data, ad[0],
                                   ad[1], ad[3], ob[0], ob[1], ob[2], self._fa.ctypes.data,
                                   ob[3]], dtype=np.uintp)
            self._plan_addr = self._plan.ctypes.data
        self._inputs(0.0, self.x)    # validates road and driver at t = 0

    @property
    def t(self):
        return self.index * self.dt

    # ------------------------------------------------------------------ inputs
    def _driver(self, t):
        if self.driver is None:
            return 0.0, 0.0
        if t == self._driver_last[0]:    # a pure driver at the time of its last call
            return self._driver_last[1]
        d, a = self.driver(t)
        d, a = float(d), float(a)
        if not (math.isfinite(d) and math.isfinite(a)):
            raise ParameterError(f'driver at t = {t:.4f} s gave delta_sw = {d!r} rad, '
                                 f'ax_demand = {a!r} m/s^2; expected finite values')
        if abs(d) > self.car.delta_sw_max:
            raise _lock_error(self.car, t, d)
        if self._driver_pure:
            self._driver_last = (t, (d, a))
        return d, a

    def _road(self, t, x):
        if self._road_const is not None:
            return self._road_const[0].copy(), self._road_const[1].copy()
        if self.position_road:
            z, dz = self.road.height(x[S])
            z = np.asarray(z, dtype=float)
            zd = np.asarray(dz, dtype=float) * self.car.contact_speeds(x)
        else:
            z, zd = self.road(t)
            z, zd = np.asarray(z, dtype=float), np.asarray(zd, dtype=float)
        if z.shape != (4,) or zd.shape != (4,):
            raise DimensionError(f'road gave shapes {z.shape}, {zd.shape}; expected (4,) each')
        if not (math.isfinite(z.sum()) and math.isfinite(zd.sum())):
            raise ParameterError(f'road at t = {t:.4f} s gave non-finite elevation {z} m or '
                                 f'rate {zd} m/s')
        return z, zd

    def _fill(self, t, x, u):
        """Write the inputs at (t, x) into the kernel row u (14,)."""
        u[0], u[1] = self._driver(t)
        u[2:6], u[6:10] = self._road(t, x)
        u[10:14] = self._f_act

    def _fill_time(self, t, u):
        """Write the driver and time-road inputs at t into the row u (14,) (f_act apart);
        a time-invariant road's columns were written once."""
        u[0], u[1] = self._driver(t)
        if self._road_const is None:
            u[2:6], u[6:10] = self._road(t, None)

    def _inputs(self, t, x):
        d, a = self._driver(t)
        z, zd = self._road(t, x)
        return CarInputs(d, a, z, zd, self._f_act)

    def _deriv(self, i, x_addr):
        """k_i = f(x at x_addr, u_i) through the kernel (fixed buffer addresses)."""
        self._c_deriv(self._p_addr, x_addr, self._u_addr[i], self._k_addr[i], None)

    # ------------------------------------------------------------------ stepping
    def _sample(self, x, inp, index, t):
        if self.car.kernel is not None:
            u = np.array([inp.delta_sw, inp.ax_demand, *inp.z_g, *inp.z_g_dot, *self._f_act])
            dx, aux = np.empty(24), np.empty(kernel.N_AUX)
            xc = np.ascontiguousarray(x, dtype=float)
            self._c_deriv(self._p_addr, xc.ctypes.data, u.ctypes.data, dx.ctypes.data,
                          aux.ctypes.data)
            fz_raw, fz, ax, ay = aux[0:4], aux[4:8], aux[28], aux[29]
        else:
            dx, a = self.car.evaluate(x, inp)
            fz_raw, fz, ax, ay = a['fz_raw'], a['fz'], a['ax'], a['ay']
        return Car10DOFSample(
            index=index, t=t, x=x.copy(), x_dot=dx, q7=x[Q7].copy(), q7_dot=x[Q7_DOT].copy(),
            z_g=inp.z_g, z_g_dot=inp.z_g_dot, delta_sw=inp.delta_sw,
            ax_demand=inp.ax_demand, fz=fz, lift_off=fz_raw <= 0.0,
            ax=float(ax), ay=float(ay), rcf=float(self.car.rcf(fz_raw)), f_act=self._f_act)

    def sample(self):
        """The current sample (does not advance)."""
        t = self.t
        return self._sample(self.x, self._inputs(t, self.x), self.index, t)

    def _set_f_act(self, f_act):
        if f_act is None and self.actuator is not None:
            f_act = self.actuator(self.t, self.x)
        if f_act is None:
            self._f_act = _ZERO4
            return
        fa = np.asarray(f_act, dtype=float)
        if fa.shape != (4,) or not all(map(math.isfinite, fa.tolist())):
            raise ParameterError(f'f_act must be 4 finite forces (N), got {f_act!r}')
        self._f_act = fa

    def _step_fused(self, with_sample):
        """One RK4 step in one C call (time road); the new sample too when asked for.

        Returns the new sample (``with_sample``) or None.
        """
        h, t = self.dt, self.t
        t_new = (self.index + 1) * h     # self.t after the step: the last stage's time
        u = self._u
        self._fa[:] = self._f_act       # the C step writes it into rows 0, 1 and 3
        self._fill_time(t, u[0])
        self._fill_time(t + 0.5 * h, u[1])   # stages 2 and 3 (the C step reads row 1 twice)
        self._fill_time(t_new, u[3])
        self._xb[:] = self.x
        bad = self._c_step_plan(self._plan_addr, with_sample)
        xn = self._out[:self.car.n_states].copy()
        if bad or xn[3] < -1e-6:
            _check_state(xn, t_new)
        self.x = xn
        self.index += 1
        if with_sample:
            return self._kernel_sample(self._out.copy(), self.index, t_new)
        return None

    def _kernel_sample(self, out, index, t):
        """The sample of the kernel's ``out = [x (24), x_dot (24), aux (30), inputs (14)]``,
        owned by the sample (its arrays are views of it)."""
        n, m = self.car.n_states, 2 * self.car.n_states
        x = out[:n]
        tail = out[m:].tolist()          # aux (30), then the inputs row (14)
        fr, u = tail[0:4], m + kernel.N_AUX
        return Car10DOFSample._of(
            index=index, t=t, x=x, x_dot=out[n:m], q7=x[Q7], q7_dot=x[Q7_DOT],
            z_g=out[u + 2:u + 6], z_g_dot=out[u + 6:u + 10], delta_sw=tail[30],
            ax_demand=tail[31], fz=out[m + 4:m + 8], lift_off=np.array([v <= 0.0 for v in fr]),
            ax=tail[28], ay=tail[29], rcf=self.car.rcf_scalar(fr), f_act=self._f_act)

    def advance(self, f_act=None):
        """Advance one RK4 step without building a sample (fast path)."""
        self._set_f_act(f_act)
        if self.fused:
            self._step_fused(False)
            return
        h, t = self.dt, self.t
        th, t1 = t + 0.5 * h, (self.index + 1) * h      # t1: the new sample's time
        if self.car.kernel is not None:
            xb, xs, k, u = self._xb, self._xs, self._k, self._u
            xb[:] = self.x
            self._fill(t, xb, u[0])
            self._deriv(0, self._xb_addr)
            for i, c in ((1, 0.5 * h), (2, 0.5 * h), (3, h)):
                np.multiply(k[i - 1], c, out=xs)
                xs += xb
                self._fill(th if i < 3 else t1, xs, u[i])
                self._deriv(i, self._xs_addr)
            xn = xb + (h / 6.0) * (k[0] + 2.0 * (k[1] + k[2]) + k[3])
        else:
            x = self.x
            f = self.car.derivatives
            k1 = f(t, x, self._inputs(t, x))
            x2 = x + (0.5 * h) * k1
            k2 = f(th, x2, self._inputs(th, x2))
            x3 = x + (0.5 * h) * k2
            k3 = f(th, x3, self._inputs(th, x3))
            x4 = x + h * k3
            k4 = f(t1, x4, self._inputs(t1, x4))
            xn = x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        _check_state(xn, t1)
        self.x = xn
        self.index += 1

    def step(self, f_act=None):
        """Advance one step and return the new :class:`Car10DOFSample`.

        Parameters
        ----------
        f_act : array_like, shape (4,), optional
            Actuator forces (N) held over this step; default: the actuator callable, or 0.
        """
        if self.fused:
            self._set_f_act(f_act)
            return self._step_fused(True)
        self.advance(f_act)
        return self.sample()


def _lock_error(car, t, d):
    return ParameterError(
        f'driver at t = {t:.4f} s: steering-wheel angle {d:.3f} rad beyond the lock '
        f'+-{car.delta_sw_max:.3f} rad ({math.degrees(car.delta_sw_max):.0f} deg = '
        f'{math.degrees(car.delta_max):.0f} deg road-wheel x steering ratio '
        f'{car.steering_ratio:g})')


def _check_state(xn, t):
    if not math.isfinite(xn.sum()):
        raise ParameterError(f'10-DOF state became non-finite at t = {t:.4f} s '
                             f'(unstable input or step)')
    if xn[3] < -1e-6:
        raise ParameterError(f'forward speed became negative ({xn[3]:.3g} m/s) at '
                             f't = {t:.4f} s; the model does not drive backwards')


@dataclass(frozen=True)
class Car10DOFTrajectory:
    """A stacked 10-DOF run (N samples, the initial one included).

    Attributes
    ----------
    t : ndarray (N,)
    x : ndarray (N, 24)
    q7, q7_dot : ndarray (N, 7)
    z_g, z_g_dot : ndarray (N, 4)
    vx, vy, yaw_rate, yaw, X, Y, ax, ay : ndarray (N,)
        Yaw-frame velocities (m/s), yaw rate (rad/s), heading (rad), earth position (m),
        yaw-frame accelerations (m/s^2).
    fz : ndarray (N, 4)
        Tyre normal loads (N).
    lift_off : ndarray of bool (N, 4)
    rcf : ndarray (N,)
        Rollover critical factor (-).
    delta_sw, ax_demand : ndarray (N,)
        Driver inputs.
    state_names : tuple of str
    mem : object or None
        Slot for a MEM result of this run (``dataclasses.replace(traj, mem=...)``).
    """

    t: np.ndarray
    x: np.ndarray
    q7: np.ndarray
    q7_dot: np.ndarray
    z_g: np.ndarray
    z_g_dot: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    yaw_rate: np.ndarray
    yaw: np.ndarray
    X: np.ndarray
    Y: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    fz: np.ndarray
    lift_off: np.ndarray
    rcf: np.ndarray
    delta_sw: np.ndarray
    ax_demand: np.ndarray
    state_names: tuple = ()
    mem: object = None

    @property
    def roll(self):
        return self.x[:, 8]

    @property
    def pitch(self):
        return self.x[:, 7]

    @property
    def sideslip(self):
        """Vehicle side-slip angle ``atan(v_y / v_x)`` (rad)."""
        return np.arctan2(self.vy, np.maximum(self.vx, 1e-6))


def stack_samples(samples, state_names=()):
    """Stack :class:`Car10DOFSample` objects into a :class:`Car10DOFTrajectory`."""
    x = np.array([s.x for s in samples])
    return Car10DOFTrajectory(
        t=np.array([s.t for s in samples]), x=x, q7=x[:, Q7].copy(), q7_dot=x[:, Q7_DOT].copy(),
        z_g=np.array([s.z_g for s in samples]), z_g_dot=np.array([s.z_g_dot for s in samples]),
        vx=x[:, 3].copy(), vy=x[:, 4].copy(), yaw_rate=x[:, 5].copy(), yaw=x[:, 2].copy(),
        X=x[:, 0].copy(), Y=x[:, 1].copy(), ax=np.array([s.ax for s in samples]),
        ay=np.array([s.ay for s in samples]), fz=np.array([s.fz for s in samples]),
        lift_off=np.array([s.lift_off for s in samples]), rcf=np.array([s.rcf for s in samples]),
        delta_sw=np.array([s.delta_sw for s in samples]),
        ax_demand=np.array([s.ax_demand for s in samples]), state_names=tuple(state_names))


def _tabulate(fn, times):
    """Evaluate ``fn(t)`` on a time grid, in increasing time order.

    A callable that declares ``vectorized = True`` is called once with the whole array
    (it must return two arrays with leading dimension len(times); spot-checked against
    scalar calls); any other is called once per time, so stateful inputs (seeded noise
    drawn per step) see the same sequence of calls as the stepped simulation.
    """
    n = len(times)
    if getattr(fn, 'vectorized', False):
        a, b = fn(times)
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if a.shape[:1] != (n,) or b.shape != a.shape:
            raise DimensionError(f'vectorized input gave shapes {a.shape}, {b.shape} for '
                                 f'{n} times')
        for j in (0, n // 2, n - 1):
            aj, bj = fn(float(times[j]))
            if not (np.allclose(aj, a[j], rtol=1e-12, atol=1e-15)
                    and np.allclose(bj, b[j], rtol=1e-12, atol=1e-15)):
                raise ParameterError(f'vectorized input disagrees with its scalar call at '
                                     f't = {times[j]:.4f} s')
        return a, b
    rows = [fn(float(t)) for t in times]
    return (np.array([np.asarray(r[0], dtype=float) for r in rows]),
            np.array([np.asarray(r[1], dtype=float) for r in rows]))


def _tabulated_inputs(car, road, driver, times):
    """Kernel input rows (len(times), 14) for a time road and driver, checked."""
    z, zd = _tabulate(road, times)
    if z.shape != (len(times), 4) or zd.shape != (len(times), 4):
        raise DimensionError(f'road gave shapes {z.shape[1:]}, {zd.shape[1:]}; expected (4,)')
    bad = ~(np.isfinite(z).all(axis=1) & np.isfinite(zd).all(axis=1))
    if bad.any():
        j = int(np.argmax(bad))
        raise ParameterError(f'road at t = {times[j]:.4f} s gave non-finite elevation {z[j]} '
                             f'm or rate {zd[j]} m/s')
    if driver is None:
        d = a = np.zeros(len(times))
    else:
        d, a = _tabulate(driver, times)
        d, a = d.reshape(-1), a.reshape(-1)
        if d.shape != (len(times),):
            raise DimensionError('driver must return two scalars (delta_sw, ax_demand)')
        bad = ~(np.isfinite(d) & np.isfinite(a))
        if bad.any():
            j = int(np.argmax(bad))
            raise ParameterError(f'driver at t = {times[j]:.4f} s gave delta_sw = {d[j]!r} '
                                 f'rad, ax_demand = {a[j]!r} m/s^2; expected finite values')
        over = np.abs(d) > car.delta_sw_max
        if over.any():
            j = int(np.argmax(over))
            raise _lock_error(car, times[j], d[j])
    return car.pack_inputs(d, a, z, zd)


def _trajectory(car, x, u, aux, dt):
    """Car10DOFTrajectory from states (N, 24), input rows (N, 14) and aux rows (N, 30)."""
    fz_raw = aux[:, 0:4]
    return Car10DOFTrajectory(
        t=np.arange(len(x)) * dt, x=x, q7=x[:, Q7].copy(), q7_dot=x[:, Q7_DOT].copy(),
        z_g=u[:, 2:6].copy(), z_g_dot=u[:, 6:10].copy(), vx=x[:, 3].copy(),
        vy=x[:, 4].copy(), yaw_rate=x[:, 5].copy(), yaw=x[:, 2].copy(), X=x[:, 0].copy(),
        Y=x[:, 1].copy(), ax=aux[:, 28].copy(), ay=aux[:, 29].copy(),
        fz=aux[:, 4:8].copy(), lift_off=fz_raw <= 0.0, rcf=car.rcf(fz_raw),
        delta_sw=u[:, 0].copy(), ax_demand=u[:, 1].copy(), state_names=car.state_names)


def simulate(car, road, driver=None, speed=20.0, duration=1.0, dt=1e-3, actuator=None,
             x0=None):
    """Run the 10-DOF car for ``duration`` seconds.

    With the compiled kernel, a time road and no actuator, the road and driver are
    tabulated at t_k and t_k + h/2 first (in time order; one call with the whole time
    array when the callable has ``vectorized = True``) and the whole RK4 loop runs in C.
    Otherwise the :class:`Car10DOFSim` steps. Both give the same samples (to round-off).

    Returns
    -------
    Car10DOFTrajectory
        N = round(duration / dt) + 1 samples.
    """
    if not (isinstance(duration, (int, float)) and math.isfinite(duration)):
        raise ParameterError(f'duration = {duration!r} s must be finite')
    sim = Car10DOFSim(car, road, driver, speed, dt, actuator, x0)
    steps = int(round(duration / dt))
    if steps < 1:
        raise ParameterError(f'duration {duration!r} s must be at least one step of {dt} s')
    lib = car.kernel
    if lib is None:
        samples = [sim.sample()]
        for _ in range(steps):
            samples.append(sim.step())
        return stack_samples(samples, car.state_names)
    if not sim.position_road and actuator is None:
        times = np.arange(2 * steps + 1) * (0.5 * sim.dt)
        U = np.ascontiguousarray(_tabulated_inputs(car, road, driver, times))
        X = np.empty((steps + 1, car.n_states))
        aux = np.empty((steps + 1, kernel.N_AUX))
        fail = lib.run(kernel.ptr(car._p), kernel.ptr(np.ascontiguousarray(sim.x)), steps,
                       sim.dt, kernel.ptr(U), kernel.ptr(X), kernel.ptr(aux))
        if fail:
            _check_state(X[fail], fail * sim.dt)
        neg = X[:, 3] < -1e-6
        if neg.any():
            _check_state(X[int(np.argmax(neg))], int(np.argmax(neg)) * sim.dt)
        return _trajectory(car, X, U[0::2].copy(), aux, sim.dt)
    X = np.empty((steps + 1, car.n_states))
    U = np.empty((steps + 1, kernel.N_U))
    for k in range(steps):
        X[k] = sim.x
        sim.advance()
        U[k] = sim._u[0]
    X[steps] = sim.x
    sim._fill(sim.t, sim.x, U[steps])
    aux = np.empty((steps + 1, kernel.N_AUX))
    dxs = np.empty((steps + 1, car.n_states))
    lib.eval_many(kernel.ptr(car._p), steps + 1, kernel.ptr(X), kernel.ptr(U), kernel.ptr(dxs),
                  kernel.ptr(aux))
    return _trajectory(car, X, U, aux, sim.dt)
