"""Nonlinear 10-DOF full car with Magic Formula tyres (thesis section 3.4, Figure 3.1).

Degrees of freedom: longitudinal, lateral and yaw motion of the whole vehicle; vertical
(``z_s``), pitch (``theta``) and roll (``phi``) of the sprung mass; vertical motion of the
four unsprung masses (FL, FR, RL, RR). The equations are written out, with their
assumptions, in ``docs/vehicle-10dof.md``; the comments below cite its equation numbers
(D1-D14).

Conventions: ISO 8855 (x forward, y left, z up), pitch positive nose down, roll positive
left side up, yaw positive counter-clockwise seen from above. Body and wheel coordinates
are measured from the static equilibrium, as in the linear 7-DOF model
(:func:`his.models.linear.full_car_7dof`), so :meth:`Car10DOF.body_wheel_state` is a slice.

State vector (``Car10DOF.state_names``, n = 24)::

    0 X, 1 Y, 2 psi                 earth-fixed position (m) and heading (rad)
    3 v_x, 4 v_y, 5 r               velocity in the yaw frame (m/s) and yaw rate (rad/s)
    6..12  q7 = [z_s, theta, phi, z_u1..z_u4]   (m, rad, rad, m)
    13..19 q7_dot                                 (m/s, rad/s, ...)
    20..23 s_1..s_4                 distance travelled by each contact point (m)
"""

import math
from dataclasses import dataclass, field

import numpy as np

from his.errors import ParameterError
from his.models import car10dof_kernel as kernel
from his.params.vehicle import VehicleParams
from his.tyre import MagicFormulaTyre, load_tyre

GRAVITY = 9.80665  # m/s^2

#: Parameters the thesis does not give, used when the vehicle file lacks them; each is
#: documented with its source in docs/vehicle-10dof.md (section "Parameters").
DEFAULTS_10DOF = {
    'h_cg': 0.50,              # m, CG height above ground (SSF 1.15 on Table 3.2's track)
    'steering_ratio': 16.0,    # -, steering-wheel to road-wheel angle
    'delta_max': math.radians(35.0),   # rad, road-wheel lock
    'brake_front_share': 0.65,  # -, brake balance (front share of the brake force)
    'drive_front_share': 0.5,   # -, drive split (front share), AWD assumed
}

STATE_NAMES = ('X', 'Y', 'psi', 'v_x', 'v_y', 'r',
               'z_s', 'theta', 'phi', 'z_u1', 'z_u2', 'z_u3', 'z_u4',
               'z_s_dot', 'theta_dot', 'phi_dot', 'z_u1_dot', 'z_u2_dot', 'z_u3_dot',
               'z_u4_dot', 's_1', 's_2', 's_3', 's_4')
N_STATES = len(STATE_NAMES)
Q7 = slice(6, 13)
Q7_DOT = slice(13, 20)
S = slice(20, 24)

V_MIN_SLIP = 1.0   # m/s: floor of |V_cx| in the slip-angle denominator (model not for parking)
V_STOP = 1.0       # m/s: braking force fades linearly below this speed (no reversing)
_ZERO4 = np.zeros(4)


@dataclass
class CarInputs:
    """Inputs of :meth:`Car10DOF.derivatives` at one instant.

    Attributes
    ----------
    delta_sw : float
        Steering-wheel angle (rad), positive = left turn.
    ax_demand : float
        Longitudinal acceleration demand (m/s^2), < 0 braking.
    z_g, z_g_dot : ndarray, shape (4,)
        Road elevation (m) and its rate (m/s) under each wheel, FL FR RL RR.
    f_act : ndarray, shape (4,)
        Extra suspension forces (N) between body and wheel, positive pushing the body up
        and the wheel down.
    """

    delta_sw: float = 0.0
    ax_demand: float = 0.0
    z_g: np.ndarray = field(default_factory=lambda: np.zeros(4))
    z_g_dot: np.ndarray = field(default_factory=lambda: np.zeros(4))
    f_act: np.ndarray = field(default_factory=lambda: np.zeros(4))


class Car10DOF:
    """The 10-DOF nonlinear full car.

    Parameters
    ----------
    vehicle : VehicleParams
        A ``full_car`` parameter set (Table 3.2: ``suv_table3_2``). Optional keys used when
        present: ``I_zz``, ``I_xz``, ``I_zz_u``, ``h_s``, ``h_cg``, ``steering_ratio``,
        ``delta_max``, ``brake_front_share``, ``drive_front_share``; missing ones take
        :data:`DEFAULTS_10DOF` (``I_zz`` etc. must be given).
    tyre : MagicFormulaTyre or str, optional
        Tyre model or shipped coefficient-set name (default: the Pacejka 2006 set).
    steering_ratio : float, optional
        Overrides the vehicle's / default steering ratio (-).
    roll_gravity : bool
        Include the overturning moment of the weight, ``m_s g h_s sin(phi)`` (D9).
    roll_steer_rear : float
        Rear roll-steer coefficient (rad/rad): ``delta_r = roll_steer_rear * phi``, the
        "roll induced steer angle at rear" of eqs 3.2-3.3 (D1); > 0 is roll understeer.
        The thesis gives no value: default 0.
    backend : {'auto', 'c', 'numpy'}
        ``derivatives`` through the compiled kernel (:mod:`his.models.car10dof_kernel`,
        same equations, ~100x faster) when it can be built (``'auto'``), always (``'c'``,
        error if unavailable) or never (``'numpy'``). :meth:`evaluate` is always numpy.
        The car's attributes must not be changed after construction.
    """

    state_names = STATE_NAMES
    n_states = N_STATES

    def __init__(self, vehicle, tyre=None, steering_ratio=None, roll_gravity=True,
                 backend='auto', roll_steer_rear=0.0):
        if not isinstance(vehicle, VehicleParams) or vehicle.layout != 'full_car':
            raise ParameterError('Car10DOF needs a full_car VehicleParams (e.g. '
                                 "load_vehicle('suv_table3_2'))")
        self.vehicle = vehicle
        if tyre is None or isinstance(tyre, str):
            tyre = load_tyre(tyre or 'pacejka2006_205_60r15')
        if not isinstance(tyre, MagicFormulaTyre):
            raise ParameterError(f'tyre must be a MagicFormulaTyre, got {type(tyre).__name__}')
        self.tyre = tyre
        v = vehicle

        def opt(key):
            val = v.get(key)
            return DEFAULTS_10DOF[key] if val is None else float(val)

        self.steering_ratio = float(opt('steering_ratio') if steering_ratio is None
                                    else steering_ratio)
        if not (np.isfinite(self.steering_ratio) and 1.0 <= self.steering_ratio <= 50.0):
            raise ParameterError(f'steering_ratio = {self.steering_ratio!r} must be in [1, 50]')
        self.delta_max = opt('delta_max')
        self.delta_sw_max = self.delta_max * self.steering_ratio
        self.brake_front_share = opt('brake_front_share')
        self.drive_front_share = opt('drive_front_share')
        for key in ('brake_front_share', 'drive_front_share'):
            if not 0.0 <= getattr(self, key) <= 1.0:
                raise ParameterError(f'{key} = {getattr(self, key)!r} must be in [0, 1]')
        self.h_s = float(v.get('h_s', 0.0) or 0.0)
        self.h_cg = opt('h_cg')
        if self.h_s > self.h_cg:
            raise ParameterError(f'h_s = {self.h_s} m (CG above roll axis) exceeds the CG '
                                 f'height h_cg = {self.h_cg} m')
        self.h_rc = self.h_cg - self.h_s       # roll-axis height above ground (m)
        self.roll_gravity = bool(roll_gravity)
        self.roll_steer_rear = float(roll_steer_rear)
        if not (np.isfinite(self.roll_steer_rear) and abs(self.roll_steer_rear) <= 1.0):
            raise ParameterError(f'roll_steer_rear = {roll_steer_rear!r} rad/rad must be in '
                                 f'[-1, 1]')

        lf, lr, tf, tr = v['l_f'], v['l_r'], v['t_f'], v['t_r']
        self.wheel_x = np.array([lf, lf, -lr, -lr])
        self.wheel_y = np.array([tf, -tf, tr, -tr])
        self.m_s = v['m_s']
        self.m_u = np.array(v['m_u'], dtype=float)
        self.m_t = self.m_s + self.m_u.sum()
        self.k_s = np.array(v['k_s'], dtype=float)
        self.c_s = np.array(v['c_s'], dtype=float)
        self.k_t = np.array(v['k_t'], dtype=float)
        self.I_xx, self.I_yy = v['I_xx'], v['I_yy']
        self.I_xz = float(v.get('I_xz', 0.0) or 0.0)
        i_zz_u = float(v.get('I_zz_u', 0.0) or 0.0)
        # whole-vehicle yaw inertia: body + wheel yaw inertias + wheels' point masses (D11)
        self.I_z = (float(v.get('I_zz', 0.0) or 0.0) + 4 * i_zz_u
                    + float(np.sum(self.m_u * (self.wheel_x ** 2 + self.wheel_y ** 2))))
        if self.I_z <= 0:
            raise ParameterError('Car10DOF needs the yaw inertia I_zz (kg*m^2)')
        if self.I_xz ** 2 >= self.I_xx * self.I_z:
            raise ParameterError('I_xz makes the roll-yaw inertia matrix indefinite')
        self._roll_yaw_inv = np.linalg.inv(np.array([[self.I_xx, -self.I_xz],
                                                     [-self.I_xz, self.I_z]]))
        # static loads (D3): symmetric split of the body weight over the corners
        wb = lf + lr
        self.f_s0 = self.m_s * GRAVITY * np.array([lr, lr, lf, lf]) / (2 * wb)
        self.f_z0 = self.f_s0 + self.m_u * GRAVITY
        self._fz0_total = float(self.f_z0.sum())
        share_b = np.array([self.brake_front_share] * 2 + [1 - self.brake_front_share] * 2)
        share_d = np.array([self.drive_front_share] * 2 + [1 - self.drive_front_share] * 2)
        self._share_brake, self._share_drive = 0.5 * share_b, 0.5 * share_d
        self._front = np.array([1.0, 1.0, 0.0, 0.0])
        self._rear = 1.0 - self._front
        if backend not in ('auto', 'c', 'numpy'):
            raise ParameterError(f"backend = {backend!r}; expected 'auto', 'c' or 'numpy'")
        self.kernel = None if backend == 'numpy' else kernel.load_kernel()
        if backend == 'c' and self.kernel is None:
            raise ParameterError('the compiled 10-DOF kernel is unavailable (no C compiler '
                                 "or HIS_NO_C_KERNEL set); use backend='numpy'")
        self.backend = 'numpy' if self.kernel is None else 'c'
        if self.kernel is not None:
            self._p = kernel.pack_params(self, GRAVITY, V_MIN_SLIP, V_STOP)
            self._p_ptr = kernel.ptr(self._p)
            self._u = np.zeros(kernel.N_U)
            self._u_ptr = kernel.ptr(self._u)

    # ------------------------------------------------------------------ states
    def initial_state(self, speed):
        """Static equilibrium, straight ahead at ``speed`` (m/s, >= 0), shape (24,)."""
        if not (np.isfinite(speed) and speed >= 0):
            raise ParameterError(f'speed = {speed!r} m/s must be finite and >= 0')
        x = np.zeros(N_STATES)
        x[3] = speed
        return x

    def body_wheel_state(self, x):
        """The MEM's 7-DOF state ``(q7, q7_dot)``, each shape (7,) or (N, 7).

        ``q7 = [z_s, theta, phi, z_u1..z_u4]`` from the static equilibrium, ISO signs,
        exactly the coordinates of :func:`his.models.linear.full_car_7dof`.
        """
        x = np.asarray(x, dtype=float)
        return x[..., Q7].copy(), x[..., Q7_DOT].copy()

    def contact_speeds(self, x):
        """Speed of each contact point along the path, ``v_x - r y_i`` (m/s), shape (4,)."""
        return x[3] - x[5] * self.wheel_y

    # ------------------------------------------------------------------ dynamics
    def evaluate(self, x, inputs):
        """Derivative and the forces behind it.

        Returns
        -------
        dx : ndarray, shape (24,)
        aux : dict
            ``fz`` (4,) N normal loads (clipped at 0), ``fz_raw`` (4,) N (unclipped tyre
            spring force; <= 0 means lift-off), ``fx``, ``fy``, ``mz`` (4,) tyre forces in
            ISO tyre axes, ``alpha``, ``kappa`` (4,), ``delta`` (4,) road-wheel angles
            (rad), ``ax``, ``ay`` (m/s^2) vehicle accelerations in the yaw frame,
            ``f_susp`` (4,) N suspension force change on the body (+ up).
        """
        wx, wy = self.wheel_x, self.wheel_y
        vx, vy, r = x[3], x[4], x[5]
        zs, th, ph = x[6], x[7], x[8]
        zu = x[9:13]
        w, thd, phd = x[13], x[14], x[15]
        zud = x[16:20]
        sth, cth, sph, cph = math.sin(th), math.cos(th), math.sin(ph), math.cos(ph)
        # suspension (D2): corner displacement of the body, deflection (+ extension)
        defl = zs - wx * sth + wy * sph - zu
        defl_rate = w - wx * (cth * thd) + wy * (cph * phd) - zud
        f_susp = inputs.f_act - self.k_s * defl - self.c_s * defl_rate
        # tyre normal load (D4), never pulling
        fz_raw = self.f_z0 + self.k_t * (inputs.z_g - zu)
        fz = np.maximum(fz_raw, 0.0)
        # slip (D5-D6)
        delta_f = inputs.delta_sw / self.steering_ratio
        delta = self._front * delta_f + self._rear * (self.roll_steer_rear * ph)   # D1
        cd, sd = np.cos(delta), np.sin(delta)
        vxi = vx - r * wy
        vyi = vy + r * wx
        v_long = vxi * cd + vyi * sd
        v_lat = vyi * cd - vxi * sd
        alpha = np.arctan(v_lat / np.maximum(np.abs(v_long), V_MIN_SLIP))
        # longitudinal demand (D7): brake balance / drive split, quasi-static wheel slip
        axd = inputs.ax_demand
        if axd < 0:
            fade = min(1.0, max(vx, 0.0) / V_STOP)
            kappa = self.tyre.kappa_for_fx(fz, (self.m_t * axd * fade) * self._share_brake)
        elif axd > 0:
            kappa = self.tyre.kappa_for_fx(fz, (self.m_t * axd) * self._share_drive)
        else:
            kappa = _ZERO4
        fx, fy, mz = self.tyre.forces(fz, kappa, alpha, np.sign(v_long))
        # vehicle-frame forces, eqs 3.1-3.3 (D8)
        fxv = fx * cd - fy * sd
        fyv = fx * sd + fy * cd
        ax = fxv.sum() / self.m_t
        ay = fyv.sum() / self.m_t
        mz_tot = float(np.dot(wx, fyv) - np.dot(wy, fxv) + mz.sum())
        # link forces through the roll axis (D9): lateral part transmitted to the body
        fy_link = fyv - self.m_u * ay
        v_jack = -fy_link * self.h_rc / wy
        # body moments about the CG (D9-D10)
        m_roll = float(np.dot(wy, f_susp)) * cph + self.h_s * fy_link.sum()
        if self.roll_gravity:
            m_roll += self.m_s * GRAVITY * self.h_s * sph
        m_pitch = (-float(np.dot(wx, f_susp)) * cth - float(np.dot(wx, v_jack))
                   - self.h_cg * self.m_s * ax)
        ri = self._roll_yaw_inv
        phdd = ri[0, 0] * m_roll + ri[0, 1] * mz_tot
        rdot = ri[1, 0] * m_roll + ri[1, 1] * mz_tot
        dx = np.empty(N_STATES)
        cps, sps = math.cos(x[2]), math.sin(x[2])
        dx[0] = vx * cps - vy * sps
        dx[1] = vx * sps + vy * cps
        dx[2] = r
        dx[3] = ax + r * vy
        dx[4] = ay - r * vx
        dx[5] = rdot
        dx[6:13] = x[13:20]
        dx[13] = (f_susp.sum() + v_jack.sum()) / self.m_s
        dx[14] = m_pitch / self.I_yy
        dx[15] = phdd
        dx[16:20] = (fz - self.f_z0 - f_susp - v_jack) / self.m_u
        dx[20:24] = vx - r * wy
        aux = {'fz': fz, 'fz_raw': fz_raw, 'fx': fx, 'fy': fy, 'mz': mz, 'alpha': alpha,
               'kappa': kappa, 'delta': delta, 'ax': ax, 'ay': ay, 'f_susp': f_susp}
        return dx, aux

    def derivatives(self, t, x, inputs):
        """State derivative ``dx/dt`` (24,) at time t (s) for state x (24,) and inputs.

        Uses a per-car input buffer with the compiled kernel: not thread-safe for one car.
        """
        if self.kernel is None:
            return self.evaluate(x, inputs)[0]
        u = self._u
        u[0] = inputs.delta_sw
        u[1] = inputs.ax_demand
        u[2:6] = inputs.z_g
        u[6:10] = inputs.z_g_dot
        u[10:14] = inputs.f_act
        x = np.ascontiguousarray(x, dtype=float)
        dx = np.empty(N_STATES)
        self.kernel.deriv(self._p_ptr, kernel.ptr(x), self._u_ptr, kernel.ptr(dx), None)
        return dx

    def pack_inputs(self, delta_sw, ax_demand, z_g, z_g_dot, f_act=None):
        """Input rows for the kernel: shape (N, 14) from per-time arrays (N,), (N, 4)."""
        n = np.shape(delta_sw)[0]
        u = np.zeros((n, kernel.N_U))
        u[:, 0], u[:, 1], u[:, 2:6], u[:, 6:10] = delta_sw, ax_demand, z_g, z_g_dot
        if f_act is not None:
            u[:, 10:14] = f_act
        return u

    # ------------------------------------------------------------------ diagnostics
    def rcf(self, fz_raw):
        """Rollover critical factor ``1 - |LTR|`` from the unclipped normal loads (D13).

        ``LTR = (sum_left F_z,raw - sum_right F_z,raw) / sum F_z0``, normalised by the static
        total load (well conditioned when wheels are off the ground): 1 at rest, 0 when the
        load transfer equals the whole weight, negative when the inner wheels would have to
        pull (lifted). Vectorised over the leading axes of fz_raw (..., 4).
        """
        f = np.asarray(fz_raw, dtype=float)
        left = f[..., 0] + f[..., 2]
        right = f[..., 1] + f[..., 3]
        return 1.0 - np.abs(left - right) / self._fz0_total

    def rcf_scalar(self, fz_raw):
        """:meth:`rcf` of one sample's loads ``fz_raw`` (4 floats, a list), the same
        arithmetic on Python floats (the 1 kHz plant's path)."""
        return 1.0 - abs((fz_raw[0] + fz_raw[2]) - (fz_raw[1] + fz_raw[3])) / self._fz0_total

    def energy(self, x, z_g=None):
        """Mechanical energy relative to the static equilibrium (J), vectorised over x.

        Kinetic energy of all masses plus suspension- and tyre-spring potential and, with
        ``roll_gravity``, the gravity potential ``m_s g h_s (cos phi - 1)`` (D14).
        """
        x = np.asarray(x, dtype=float)
        zg = np.zeros(x.shape[:-1] + (4,)) if z_g is None else np.asarray(z_g, dtype=float)
        vx, vy, r = x[..., 3], x[..., 4], x[..., 5]
        zs, th, ph = x[..., 6], x[..., 7], x[..., 8]
        zu = x[..., 9:13]
        w, thd, phd = x[..., 13], x[..., 14], x[..., 15]
        zud = x[..., 16:20]
        kin = (0.5 * self.m_t * (vx ** 2 + vy ** 2) + 0.5 * self.I_z * r ** 2
               + 0.5 * self.I_xx * phd ** 2 - self.I_xz * phd * r
               + 0.5 * self.m_s * w ** 2 + 0.5 * self.I_yy * thd ** 2
               + 0.5 * np.sum(self.m_u * zud ** 2, axis=-1))
        defl = (zs[..., None] - self.wheel_x * np.sin(th)[..., None]
                + self.wheel_y * np.sin(ph)[..., None] - zu)
        pot = (0.5 * np.sum(self.k_s * defl ** 2, axis=-1)
               + 0.5 * np.sum(self.k_t * (zu - zg) ** 2, axis=-1))
        if self.roll_gravity:
            pot = pot + self.m_s * GRAVITY * self.h_s * (np.cos(ph) - 1.0)
        return kin + pot

    def damper_power(self, x):
        """Power dissipated in the suspension dampers, ``sum c_s defl_rate^2`` (W)."""
        x = np.asarray(x, dtype=float)
        th, ph = x[..., 7], x[..., 8]
        rate = (x[..., 13][..., None] - self.wheel_x * (np.cos(th) * x[..., 14])[..., None]
                + self.wheel_y * (np.cos(ph) * x[..., 15])[..., None] - x[..., 16:20])
        return np.sum(self.c_s * rate ** 2, axis=-1)
