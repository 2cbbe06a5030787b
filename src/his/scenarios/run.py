"""Offline runs of a scenario with the MEM on the body-wheel state.

The 10-DOF car (:mod:`his.sim.car10dof_sim`) gives the 7-DOF body-wheel state through
``car.body_wheel_state``; the MEM is :class:`his.mem.MotionModeEnergy` of the linear
7-DOF model of the same vehicle, fed ``X = [q7, q7_dot]`` and the road elevation z_g.
"""

from dataclasses import dataclass

import numpy as np

from his.errors import ParameterError
from his.mem import MotionModeEnergy
from his.models import build_model
from his.params import VehicleParams, load_vehicle
from his.scenarios.library import load_scenario
from his.sim import simulate as simulate_linear
from his.sim.car10dof_sim import simulate


@dataclass
class LinearTrajectory:
    """A 7-DOF linear run in the array names of the 10-DOF trajectory (no planar motion).

    Attributes
    ----------
    t : ndarray (N,)
    q7, q7_dot : ndarray (N, 7)
    z_g, z_g_dot : ndarray (N, 4)
    X_dot : ndarray (N, 14)
    """

    t: np.ndarray
    q7: np.ndarray
    q7_dot: np.ndarray
    z_g: np.ndarray
    z_g_dot: np.ndarray
    X_dot: np.ndarray
    has_planar = False


class ScenarioRun:
    """A scenario's trajectory and its MEM result.

    Every attribute of the trajectory (``t``, ``q7``, ``vx``, ``fz``, ...) is readable on
    the run itself, so a run can be used where the contract expects the trajectory.

    Attributes
    ----------
    scenario : Scenario
    model : str
        '10dof' or '7dof'.
    trajectory : Car10DOFTrajectory or LinearTrajectory
    mem : MemResult
    mem_model : LinearVehicleModel
        The 7-DOF model the MEM used.
    car : Car10DOF or LinearVehicleModel
    steering_ratio : float or None
        Of the 10-DOF car (None for the 7-DOF model).
    """

    def __init__(self, scenario, model, trajectory, mem, mem_model, dt, car=None):
        self.scenario, self.model, self.trajectory = scenario, model, trajectory
        self.mem, self.mem_model, self.dt, self.car = mem, mem_model, dt, car
        self.steering_ratio = getattr(car, 'steering_ratio', None)

    def __getattr__(self, name):
        if name == 'trajectory':
            raise AttributeError(name)
        return getattr(self.trajectory, name)

    @property
    def has_planar(self):
        return self.model == '10dof'

    @property
    def mem_state(self):
        """Body-wheel state ``[q7, q7_dot]`` the MEM reads, shape (N, 14).

        (``run.X`` is the trajectory's earth-fixed x position of the 10-DOF car.)
        """
        return np.concatenate([self.trajectory.q7, self.trajectory.q7_dot], axis=1)


def _simulate_linear(model, road, duration, dt):
    out = simulate_linear(model, road, duration, dt)
    X = out['X']
    return LinearTrajectory(t=out['t'], q7=X[:, :7], q7_dot=X[:, 7:], z_g=out['z_g'],
                            z_g_dot=out['z_g_dot'], X_dot=out['X_dot'])


def run_scenario(name, dt=None, *, model='10dof', duration=None, vehicle=None):
    """Simulate a scenario offline and run the MEM on it.

    Parameters
    ----------
    name : str or Scenario
        Scenario name (``his.scenarios.list_scenarios``) or YAML path.
    dt : float, optional
        Step (s); default the scenario's (1 ms).
    model : {'10dof', '7dof'}
    duration : float, optional
        Override of the scenario duration (s).
    vehicle : VehicleParams or str, optional
        Override of the scenario vehicle.

    Returns
    -------
    ScenarioRun
        Trajectory arrays as attributes plus ``.mem`` (MemResult).
    """
    sc = load_scenario(name)
    vp = vehicle if isinstance(vehicle, VehicleParams) else load_vehicle(vehicle or sc.vehicle)
    car, road, driver, speed, duration = sc.build(vp, dt, model, duration)
    dt = sc.dt if dt is None else float(dt)
    if model == '10dof':
        traj = simulate(car, road, driver, speed, duration, dt=dt)
    else:
        traj = _simulate_linear(car, road, duration, dt)
    linear = build_model(vp)
    mem = MotionModeEnergy(linear, alpha=sc.mem['alpha_J'], beta=sc.mem['beta_J'])
    X = np.concatenate([traj.q7, traj.q7_dot], axis=1)
    if not np.all(np.isfinite(X)):
        raise ParameterError(f'scenario {sc.name}: the simulation diverged (non-finite state)')
    result = mem.compute(X, traj.z_g)
    return ScenarioRun(sc, model, traj, result, linear, dt,
                       car=car if model == '10dof' else None)
