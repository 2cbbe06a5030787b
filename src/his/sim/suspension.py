"""A suspension-force system of :mod:`his.hydraulics` coupled to the 10-DOF car.

``suspension`` names: ``spring_damper`` (the car's own corner springs and dampers only),
``passive_his`` (the two-circuit passive HIS, :class:`ReducedPassiveHIS`: accumulators and
damper valves) or ``anti_roll_bar``.
"""

import numpy as np

from his.errors import ParameterError
from his.hydraulics.passive_his import HISParams, ReducedPassiveHIS
from his.hydraulics.suspensions import AntiRollBar

SUSPENSIONS = ('spring_damper', 'passive_his', 'anti_roll_bar')


def suspension_system(name, working_pressure_pa=20e5):
    """The :mod:`his.hydraulics` system of a ``suspension`` parameter value (None = none)."""
    if name == 'spring_damper':
        return None
    if name == 'anti_roll_bar':
        return AntiRollBar()
    if name == 'passive_his':
        return ReducedPassiveHIS(HISParams(working_pressure=float(working_pressure_pa)))
    raise ParameterError(f'suspension {name!r} unknown; expected one of {SUSPENSIONS}')


class SuspensionCoupling:
    """A suspension-force system driven by the 10-DOF car: ``hook(t, x) -> f (4,)`` [N].

    The strut deflections ``s = L^T q_body - z_u`` and rates come from the car state; the
    system's own state is integrated over the step with RK4, the deflections moving at the
    step-start rate (the car holds the force over the step). The one coupling of the plant
    (:class:`his.sim.plants.Car10Plant`) and of the offline studies
    (:func:`his.control.studies.manoeuvre_study`, as ``actuator`` of
    :func:`his.sim.car10dof_sim.simulate`).

    Parameters
    ----------
    car : Car10DOF
    linear : LinearVehicleModel
        For the corner map L (3, 4).
    system : suspension system (``evaluate(x, s, s_dot, u, t) -> (f, dx)``)
    dt : float
        Step (s).
    """

    def __init__(self, car, linear, system, dt):
        self.car, self.system, self.dt = car, system, float(dt)
        self.L = linear.L
        self.xh = np.asarray(system.initial_state(), float)
        self.f = np.zeros(4)

    def strut(self, x):
        """Strut deflections s (4,) [m] and rates (4,) [m/s] of the car state x."""
        q, qd = self.car.body_wheel_state(x)
        return q[:3] @ self.L - q[3:], qd[:3] @ self.L - qd[3:]

    def __call__(self, t, x):
        s, sd = self.strut(x)
        h, sys_, xh = self.dt, self.system, self.xh
        f, k1 = sys_.evaluate(xh, s, sd, None, t)
        if sys_.n_states:
            _, k2 = sys_.evaluate(xh + h / 2 * k1, s + h / 2 * sd, sd, None, t + h / 2)
            _, k3 = sys_.evaluate(xh + h / 2 * k2, s + h / 2 * sd, sd, None, t + h / 2)
            _, k4 = sys_.evaluate(xh + h * k3, s + h * sd, sd, None, t + h)
            self.xh = xh + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.f = np.asarray(f, float)
        return self.f

    def circuit_pressures(self):
        """Gauge pressures (2,) [Pa] of the passive HIS circuits A, B (None if it has none)."""
        if getattr(self.system, 'name', '') != 'passive_his':
            return None
        return np.asarray(self.xh[-2:], float).copy()
