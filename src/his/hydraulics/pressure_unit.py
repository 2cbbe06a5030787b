"""Pressure control unit of the active HIS (thesis §7.4.2, §7.4.4, eqs 7.15-7.16).

The servo valve and its manifold were identified on the rig as a unit-gain second-order
system from the pressure command to the load pressure (eq 7.15)::

    P(s) / I(s) = 1 / (1 + (2 zeta / w_n) s + s^2 / w_n^2),   w_n = 2 pi 68 rad/s, zeta = 0.57

and printed in state space (eq 7.16) as ``A_p = [[-487.1, -356.5], [512, 0]]``,
``B_p = [16, 0]^T``, ``C_p = [0, 22.28]``, ``D_p = 0``. The two agree: ``2 zeta w_n =
487.1`` and ``356.5 * 512 = 182 528 ~ w_n^2 = 182 550`` (0.01 %), and the DC gain
``C_p A_p^-1 B_p`` ... ``= 22.28 * 512 * 16 / 182 528 = 0.99994``. The only reading needed is
that "68 Hz" is a frequency in Hz (w_n = 427.3 rad/s), see docs/hydraulics.md.

Units: the command ``p_cmd`` and the output ``p`` are the load pressure difference
between circuit A and circuit B (Pa); the unit is transparent because the DC gain is 1.

The supply (§7.4.2): a motor-pump rated 1 kW charges a 2 L gas accumulator pre-charged to
90-100 bar; :class:`SupplyBudget` checks a load-flow history against it.

Flow limit (ours; the thesis model has none, §7.4.8): eq 7.15 was identified with the
cylinder locked, so it holds while the valve can supply the flow it needs. With the
cylinders moving, :meth:`PressureControlUnit.derivatives_with_flow` adds the continuity
equation of the load volume: the valve flow ``Q_v = C_h p_dot + Q_load`` (``C_h`` the
hydraulic capacitance of the two circuits, ``Q_load`` the flow the moving cylinders draw)
is clipped to the rated flow, and the pressure rate follows what the valve can supply. A
relief valve holds ``|p| <= dp_max``.
"""

from dataclasses import dataclass

import numpy as np

from his.errors import ParameterError

#: eq 7.16 as printed.
A_P_THESIS = np.array([[-487.1, -356.5], [512.0, 0.0]])
B_P_THESIS = np.array([[16.0], [0.0]])
C_P_THESIS = np.array([[0.0, 22.28]])
D_P_THESIS = np.array([[0.0]])
#: eq 7.15 identified values.
OMEGA_N_HZ = 68.0
ZETA = 0.57
BAR = 1e5  # Pa
#: Hydraulic capacitance of the load volume ``C_h = V_m / (2 beta_e)`` (m^3/Pa) for the load
#: pressure ``p_A - p_B``: 0.4 L of oil per circuit (HISParams.manifold_volume) and beta_e =
#: 1 / (1 / 1.5 GPa + 1 / 0.2 GPa) = 0.176 GPa (oil with the hose walls in series, HISParams).
LOAD_CAPACITANCE = 0.4e-3 / (2 / (1 / 1.5e9 + 1 / 2e8))


def second_order_tf(omega_n_hz=OMEGA_N_HZ, zeta=ZETA):
    """Numerator and denominator (descending powers of s) of eq 7.15.

    Returns
    -------
    num, den : ndarray
        ``[w_n^2]`` and ``[1, 2 zeta w_n, w_n^2]`` with w_n in rad/s.
    """
    wn = 2 * np.pi * omega_n_hz
    return np.array([wn ** 2]), np.array([1.0, 2 * zeta * wn, wn ** 2])


def thesis_state_space():
    """(A_p, B_p, C_p, D_p) of eq 7.16 as printed (copies)."""
    return A_P_THESIS.copy(), B_P_THESIS.copy(), C_P_THESIS.copy(), D_P_THESIS.copy()


def state_space_from_tf(omega_n_hz=OMEGA_N_HZ, zeta=ZETA):
    """State space of eq 7.15 with the state ``x = [p_dot / w_n, p]`` (Pa), unit DC gain.

    Returns
    -------
    A (2, 2), B (2, 1), C (1, 2), D (1, 1)
    """
    wn = 2 * np.pi * omega_n_hz
    A = np.array([[-2 * zeta * wn, -wn], [wn, 0.0]])
    B = np.array([[wn], [0.0]])
    C = np.array([[0.0, 1.0]])
    return A, B, C, np.zeros((1, 1))


def frequency_response(A, B, C, D, w):
    """SISO ``C (j w I - A)^-1 B + D`` at the frequencies w (rad/s), complex (N,)."""
    n = A.shape[0]
    return np.array([(C @ np.linalg.solve(1j * wi * np.eye(n) - A, B) + D)[0, 0] for wi in w])


def consistency_report():
    """Compare eq 7.16 as printed with eq 7.15 (w_n = 68 Hz, zeta = 0.57).

    Returns
    -------
    dict
        ``omega_n_hz``, ``zeta`` and ``dc_gain`` implied by eq 7.16, and the relative
        differences from eq 7.15.
    """
    a, b, c = A_P_THESIS, B_P_THESIS, C_P_THESIS
    # characteristic polynomial s^2 - tr(A) s + det(A)
    wn2 = float(np.linalg.det(a))
    two_zeta_wn = float(-np.trace(a))
    wn = np.sqrt(wn2)
    dc = float((-c @ np.linalg.solve(a, b))[0, 0])
    return {'omega_n_hz': wn / (2 * np.pi), 'zeta': two_zeta_wn / (2 * wn), 'dc_gain': dc,
            'rel_err_omega_n': wn / (2 * np.pi) / OMEGA_N_HZ - 1,
            'rel_err_zeta': two_zeta_wn / (2 * wn) / ZETA - 1, 'rel_err_dc': dc - 1.0}


@dataclass(frozen=True)
class PressureLimits:
    """Operating limits of the pressure control unit (defaults: docs/hydraulics.md).

    Attributes
    ----------
    dp_max : float
        Largest load pressure difference |p_A - p_B| (Pa).
    flow_max : float
        Rated servo-valve load flow (m^3/s). The thesis gives none; 40 L/min is our
        assumption for a pressure-control servo valve of this size (docs/hydraulics.md).
    """

    dp_max: float = 60 * BAR
    flow_max: float = 40e-3 / 60   # 40 L/min

    def __post_init__(self):
        for key in ('dp_max', 'flow_max'):
            v = getattr(self, key)
            if not (np.isfinite(v) and v > 0):
                raise ParameterError(f'pressure unit {key} = {v!r} must be finite and > 0')


class PressureControlUnit:
    """Eq 7.15 servo pressure loop, command-saturated at ``limits.dp_max``.

    The state is ``x = [p_dot / w_n, p]`` (Pa); :meth:`derivatives` is what a caller
    integrates. ``use_thesis_matrices=True`` uses eq 7.16 as printed instead (its state is
    scaled differently; the output is ``C_p x``).

    Parameters
    ----------
    omega_n_hz, zeta : float
        Eq 7.15 identified values (68 Hz, 0.57).
    limits : PressureLimits, optional
    use_thesis_matrices : bool
    """

    n_states = 2

    def __init__(self, omega_n_hz=OMEGA_N_HZ, zeta=ZETA, limits=None,
                 use_thesis_matrices=False):
        if not (np.isfinite(omega_n_hz) and omega_n_hz > 0 and np.isfinite(zeta) and zeta > 0):
            raise ParameterError(f'pressure unit omega_n_hz = {omega_n_hz!r} and zeta = '
                                 f'{zeta!r} must be finite and > 0')
        self.limits = limits or PressureLimits()
        if use_thesis_matrices:
            self.A, self.B, self.C, self.D = thesis_state_space()
        else:
            self.A, self.B, self.C, self.D = state_space_from_tf(omega_n_hz, zeta)

    def initial_state(self, dp=0.0):
        """State at rest with output ``dp`` (Pa), shape (2,)."""
        return np.array([0.0, dp / self.C[0, 1]])

    def saturate(self, dp_cmd):
        """Command clipped to ``+/- dp_max`` (Pa)."""
        lim = self.limits.dp_max
        return _clip(float(dp_cmd), lim)

    def derivatives(self, x, dp_cmd):
        """``x' = A x + B sat(dp_cmd)``, shape (2,)."""
        return self.A @ x + self.B[:, 0] * self.saturate(dp_cmd)

    def derivatives_with_flow(self, x, dp_cmd, q_load, capacitance=LOAD_CAPACITANCE,
                              flow_max=None):
        """Eq 7.15 with the valve's rated flow and the relief valve (module docstring).

        Parameters
        ----------
        x : ndarray, shape (2,)
        dp_cmd : float
            Pressure command (Pa), saturated at ``dp_max``.
        q_load : float
            Flow drawn by the moving cylinders at the load pressure (m^3/s),
            ``a sum_i s_i s_dot_i`` (:meth:`ActiveHIS.load_flow`).
        capacitance : float
            ``C_h`` (m^3/Pa), default :data:`LOAD_CAPACITANCE`.
        flow_max : float, optional
            Rated valve flow (m^3/s); default ``limits.flow_max``.

        Returns
        -------
        dx : ndarray, shape (2,)
            Equal to :meth:`derivatives` while ``|Q_v|`` is within the rating and the
            pressure within the limit.
        q_valve : float
            Flow the servo valve delivers to the load (m^3/s), ``|q_valve| <= flow_max``.
        """
        qmax = self.limits.flow_max if flow_max is None else float(flow_max)
        dx = self.derivatives(x, dp_cmd)
        c = self.C[0]
        rate = float(c @ dx)                        # pressure rate eq 7.15 asks for (Pa/s)
        q_v = float(np.clip(capacitance * rate + q_load, -qmax, qmax))
        actual = (q_v - q_load) / capacitance
        p = float(c @ x)
        if abs(p) >= self.limits.dp_max and actual * p > 0:
            actual = 0.0                            # relief valve: the excess flow bypasses
        if actual != rate:
            dx = dx + (actual - rate) * c / float(c @ c)
        return dx, q_v

    def output(self, x):
        """Load pressure difference (Pa), clipped to the pressure limit."""
        return _clip(float(self.C[0] @ x), self.limits.dp_max)

    def bandwidth_hz(self):
        """-3 dB bandwidth (Hz) of the loop."""
        w = np.logspace(0, 5, 4000)
        mag = np.abs(frequency_response(self.A, self.B, self.C, self.D, w))
        return float(w[np.argmax(mag < mag[0] / np.sqrt(2))] / (2 * np.pi))


def _clip(v, lim):
    """``float(np.clip(v, -lim, lim))`` for a float: NaN stays NaN (a numpy call per value
    cost more than the comparison at 1 kHz)."""
    return -lim if v < -lim else (lim if v > lim else v)


@dataclass(frozen=True)
class SupplyBudget:
    """Motor-pump and supply accumulator of §7.4.2 (1 kW motor, 2 L, 90-100 bar).

    Attributes
    ----------
    motor_power : float
        Rated motor power (W).
    acc_volume : float
        Accumulator gas volume at pre-charge (m^3).
    precharge : float
        Gas pre-charge pressure (Pa).
    p_max : float
        Pump cut-out (full) pressure (Pa).
    polytropic : float
        Gas exponent (1.4 adiabatic).
    """

    motor_power: float = 1000.0
    acc_volume: float = 2e-3
    precharge: float = 95 * BAR
    p_max: float = 160 * BAR
    polytropic: float = 1.4

    def oil_volume(self, p):
        """Oil stored (m^3) when the gas is at pressure p (Pa) >= precharge."""
        return self.acc_volume * (1 - (self.precharge / p) ** (1 / self.polytropic))

    def pressure(self, oil):
        """Gas pressure (Pa) with ``oil`` (m^3) stored."""
        gas = max(self.acc_volume - oil, 1e-9)
        return self.precharge * (self.acc_volume / gas) ** self.polytropic

    def check(self, t, load_flow, dp_load):
        """Run the supply along a load-flow history; the servo draws ``|Q|`` at supply pressure.

        Parameters
        ----------
        t : ndarray, shape (N,)
        load_flow : ndarray, shape (N,)
            Servo-valve load flow (m^3/s).
        dp_load : ndarray, shape (N,)
            Load pressure difference (Pa).

        Returns
        -------
        dict
            ``min_supply_pressure`` (Pa), ``depleted`` (the supply fell below the load
            pressure), ``peak_supply_power`` (W, drawn at supply pressure), ``mean_motor_power``
            (W) and ``peak_load_power`` (W, ``|dp * Q|``).
        """
        t = np.asarray(t, float)
        q = np.abs(np.asarray(load_flow, float))
        dp = np.abs(np.asarray(dp_load, float))
        oil = self.oil_volume(self.p_max)
        p_min, depleted, motor_e, draw_peak = self.p_max, False, 0.0, 0.0
        for k in range(1, len(t)):
            h = t[k] - t[k - 1]
            p = self.pressure(oil)
            draw_peak = max(draw_peak, p * q[k])
            pump = self.motor_power / p if p < self.p_max else 0.0
            oil = oil + h * (pump - q[k])
            motor_e += h * (self.motor_power if pump > 0 else 0.0)
            p = self.pressure(max(oil, 0.0))
            p_min = min(p_min, p)
            if oil <= 0 or p < dp[k]:
                depleted = True
        duration = max(t[-1] - t[0], 1e-12)
        return {'min_supply_pressure': p_min, 'depleted': depleted,
                'peak_supply_power': draw_peak, 'mean_motor_power': motor_e / duration,
                'peak_load_power': float(np.max(dp * q)) if len(q) else 0.0}
