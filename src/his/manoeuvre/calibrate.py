"""Steering calibrations that need the car: the NHTSA fishhook amplitude A = 6.5 delta_0.3g.

``delta_0.3g`` is the steering-wheel angle that gives 0.3 g of steady-state lateral
acceleration at 50 mph (NHTSA, DOT HS 809 513; NHTSA measures it with a slowly increasing
steer). We find it with steady steps on the 10-DOF car: hold delta for ``settle_s`` and read
a_y, then correct delta by the secant ratio 0.3 g / a_y until a_y is within 0.5% of 0.3 g.
"""

import numpy as np

from his.errors import ParameterError
from his.manoeuvre.profiles import GRAVITY, NHTSA_SCALE
from his.road import FlatRoad
from his.sim.car10dof_sim import simulate

NHTSA_SPEED = 50 * 0.44704        # m/s (50 mph)
_cache = {}                       # (vehicle digest, steering ratio, tyre) -> delta_0.3g (rad)


def steady_lateral_accel(car, delta_sw, speed, settle_s=4.0, dt=2e-3):
    """Steady-state lateral acceleration (m/s^2) for a held steering-wheel angle (rad)."""
    ramp = 0.5

    def driver(t):
        return min(t / ramp, 1.0) * delta_sw, 0.0
    traj = simulate(car, FlatRoad(4), driver, speed, settle_s, dt=dt)
    return float(np.mean(traj.ay[-int(0.5 / dt):]))


def delta_for_lateral_accel(car, a_y, speed=NHTSA_SPEED, start=0.1745, tol=0.005, max_iter=6):
    """Steering-wheel angle (rad) giving a steady lateral acceleration a_y (m/s^2).

    ``start`` is the first guess (rad; 0.1745 = 10 deg).
    """
    delta = float(start)
    for _ in range(max_iter):
        got = steady_lateral_accel(car, delta, speed)
        if not got > 0:
            raise ParameterError(f'steering calibration: {np.degrees(delta):.1f} deg gave a '
                                 f'lateral acceleration of {got:.3g} m/s^2')
        if abs(got / a_y - 1) < tol:
            return delta
        delta *= a_y / got
    return delta


def nhtsa_fishhook_amplitude(car):
    """NHTSA fishhook amplitude A = 6.5 delta_0.3g (rad) of a car (cached per vehicle)."""
    tyre = getattr(car.tyre, 'name', repr(car.tyre))
    key = (car.vehicle.digest(), float(car.steering_ratio), tyre)
    delta = _cache.get(key)
    if delta is None:
        delta = _cache[key] = delta_for_lateral_accel(car, 0.3 * GRAVITY)
    return NHTSA_SCALE * delta


