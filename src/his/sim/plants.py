"""The plants a plant node (or the offline closed loop) steps: one interface, two models.

``Linear7Plant`` (the linear 7-DOF plant, :class:`his.sim.LinearPlant`) and ``Car10Plant``
(the nonlinear 10-DOF car, :class:`his.sim.car10dof_sim.Car10DOFSim`) both have ``index``,
``t``, ``dt``, ``model_id``, ``sample()``, ``step(f_act)`` and ``measurement(sample)``.
:func:`build_plant` builds either from a scenario of :mod:`his.scenarios` (the definition
``his simulate`` runs), from a ``road.*`` parameter group, or from a rig excitation
(``road.type: rig_excitation``: :mod:`his.rig.excitation` under the posts;
``rig_command``: the set-points a rig bridge publishes, :class:`LiveCommandRoad`).

The 10-DOF car can carry a suspension-force system of :mod:`his.hydraulics` underneath
(``suspension``, :mod:`his.sim.suspension`). Its force is added to the servo force of the
active HIS (``Car10Plant.step(f_act)``, from :class:`his.hydraulics.actuator.ActuatorModel`):
the servo pressure acts on top of the passive circuits, the active HIS of thesis §6.4.
No ROS here: the plant node converts the samples to messages.
"""

import math

import numpy as np

from his.errors import ParameterError
from his.hydraulics.actuator import strut_rates
from his.mem import MotionModeEnergy
from his.models import build_model
from his.models.car10dof import Q7_DOT, Car10DOF
from his.models.linear import LinearVehicleModel
from his.params import load_vehicle
from his.params.spec import group
from his.rig.excitation import ExcitationRoad, LiveCommandRoad, excitation_from_config
from his.road import road_from_config
from his.scenarios import load_scenario
from his.sim.car10dof_sim import Car10DOFSim
from his.sim.plant import LinearPlant
from his.sim.suspension import SUSPENSIONS, SuspensionCoupling, suspension_system

__all__ = ['NO_SCENARIO', 'PLANT_DEFAULTS', 'SUSPENSIONS', 'Car10Plant', 'Linear7Plant',
           'build_plant', 'circuit_gauge_pressures', 'plant_from_params', 'rig_road']

#: ``scenario`` values that mean "no scenario: use the road.* parameters".
NO_SCENARIO = ('', 'unnamed')
#: Run length (s) without a scenario when ``duration_s`` < 0.
DEFAULT_ROAD_DURATION_S = 5.0

#: Defaults of the plant, read by plant_node's parameter specs and the offline closed loop:
#: step (s), duration (s; < 0 = the scenario's), suspension, passive HIS working pressure (Pa).
PLANT_DEFAULTS = {'dt_s': 0.001, 'duration_s': -1.0, 'suspension': 'spring_damper',
                  'his_working_pressure_pa': 20e5}


class Linear7Plant(LinearPlant):
    """The linear 7-DOF plant (his.sim.LinearPlant) behind the plant interface."""

    model_id = '7dof'

    def step(self, f_act=None):
        """Advance one step (the linear plant takes no actuator forces: f_act must be None)."""
        if f_act is not None:
            raise ParameterError('the 7-DOF plant takes no actuator forces (use model 10dof)')
        return super().step()


class Car10Plant:
    """The 10-DOF car (his.sim.car10dof_sim.Car10DOFSim) behind the plant interface.

    Parameters
    ----------
    car : Car10DOF
    road, driver : see :class:`his.sim.car10dof_sim.Car10DOFSim`
    speed : float
        Initial speed (m/s).
    dt : float
        Step (s).
    linear : LinearVehicleModel
        The 7-DOF model of the same vehicle, for the corner deflections.
    suspension : str
        ``spring_damper``, ``passive_his`` or ``anti_roll_bar`` (:mod:`his.sim.suspension`).
    working_pressure_pa : float
        Working pressure of the passive HIS (Pa).
    """

    model_id = '10dof'

    def __init__(self, car, road, driver, speed, dt, linear, suspension='spring_damper',
                 working_pressure_pa=20e5):
        self.sim = Car10DOFSim(car, road, driver, speed=speed, dt=dt)
        self.car, self.linear, self.dt = car, linear, float(dt)
        system = suspension_system(suspension, working_pressure_pa)
        self.suspension = suspension
        self.hook = None if system is None else SuspensionCoupling(car, linear, system, dt)
        self._last = self.sim.sample()

    @property
    def index(self):
        return self.sim.index

    @property
    def t(self):
        return self.sim.t

    def sample(self):
        return self._last

    def step(self, f_act=None):
        """Advance one step with the servo forces ``f_act`` (4,) [N] (None = none) on top of
        the suspension system's force, held over the step; return the new sample."""
        if self.hook is not None:
            f = self.hook(self.sim.t, self.sim.x)
            f_act = f if f_act is None else f + np.asarray(f_act, dtype=float)
        self._last = self.sim.step(f_act=f_act)
        return self._last

    def strut_rates(self):
        """Strut deflection rates ``s_dot = L^T q_body_dot - z_u_dot`` (4,) [m/s] of the
        current state (FL, FR, RL, RR), what the servo's load flow is made of."""
        return strut_rates(self.linear.L, self.sim.x[Q7_DOT])   # body_wheel_state's q7_dot

    def circuit_pressures(self):
        """Passive HIS circuit gauge pressures (2,) [Pa], or None without a passive HIS."""
        return None if self.hook is None else self.hook.circuit_pressures()

    def measurement(self, s):
        """Sensor set of SuspensionMeasurement (see LinearPlant.measurement) plus ax, ay."""
        qdd = s.x_dot[13:20]
        _, pitch_rate, roll_rate = s.q7_dot[:3].tolist()
        return {
            'deflection': self.linear.corner_deflection(s.q7),
            'hub_accel': qdd[3:].copy(),
            'accel_vertical': qdd[0].item(),
            'roll_rate': roll_rate,
            'pitch_rate': pitch_rate,
            'accel_lateral': float(s.ay),
            'accel_longitudinal': float(s.ax),
        }


def rig_road(road_cfg, linear, dt):
    """The road of ``road.type`` 'rig_excitation' or 'rig_command' (else None).

    'rig_excitation': :func:`his.rig.excitation.excitation_from_config` of the
    ``road.rig.*`` group under the posts (an :class:`ExcitationRoad`); 'rig_command': a
    :class:`LiveCommandRoad` the node feeds from a RigCommand topic.
    """
    kind = road_cfg.get('type')
    if kind == 'rig_command':
        return LiveCommandRoad()
    if kind != 'rig_excitation':
        return None
    exc, warning = excitation_from_config(group(road_cfg, 'rig'), dt, model=linear)
    if exc is None:
        raise ParameterError("road.type 'rig_excitation' needs road.rig.type other than "
                             "'none'")
    road = ExcitationRoad(exc)
    road.warning = warning
    return road


def build_plant(vehicle, model, scenario, road_cfg, dt, x0_mode=None, duration=None,
                suspension='spring_damper', working_pressure_pa=20e5):
    """Build the plant of a plant node or of the offline closed loop.

    Parameters
    ----------
    vehicle : VehicleParams
    model : {'7dof', '10dof'}
    scenario : Scenario or None
        When given, its road, driver and speed; else ``road_cfg``.
    road_cfg : dict
        The ``road.*`` parameter group (prefix stripped).
    dt : float
        Step (s).
    x0_mode : callable, optional
        ``x0_mode(linear) -> X0`` initial 7-DOF state (7-DOF model only).
    duration : float, optional
        Run length (s) the road must cover (an ISO 8608 road's length); default the
        scenario's.
    suspension, working_pressure_pa : see :class:`Car10Plant` (10-DOF model only).

    Returns
    -------
    plant, description (str)
    """
    linear = build_model(vehicle)
    if not isinstance(linear, LinearVehicleModel) or linear.n_wheels != 4:
        raise ParameterError(f'vehicle {vehicle.name!r}: the plant needs a full_car set')
    if scenario is not None:
        car, road, driver, speed, _ = scenario.build(vehicle, dt, model, duration)
        what = f'scenario {scenario.name}'
    else:
        road = rig_road(road_cfg, linear, dt)
        driver, speed = None, float(road_cfg['speed_mps'])
        if road is None:
            road = road_from_config(road_cfg, linear, dt)
        else:
            speed = 0.0           # on the rig the car stands on the posts
        car = Car10DOF(vehicle) if model == '10dof' else linear
        what = f'road {road_cfg["type"]}'
    if model == '7dof':
        if suspension != 'spring_damper':
            raise ParameterError(f'suspension {suspension!r} needs model 10dof')
        x0 = x0_mode(linear) if x0_mode is not None else None
        return Linear7Plant(linear, road, dt, x0), what
    if x0_mode is not None:
        raise ParameterError('initial.mode is only supported with model 7dof')
    if not math.isfinite(speed):
        raise ParameterError(f'speed {speed!r} m/s must be finite')
    return Car10Plant(car, road, driver, speed, dt, linear, suspension,
                      working_pressure_pa), what


def plant_from_params(p):
    """The plant of plant_node's parameter values (:mod:`his_plant_node.parameters`).

    Parameters
    ----------
    p : dict
        Flat parameter dict: ``vehicle``, ``model``, ``scenario``, ``dt_s``, ``duration_s``,
        ``road.*``, ``suspension``, ``his_working_pressure_pa``, ``initial.mode``,
        ``initial.amplitude``.

    Returns
    -------
    plant, description (str), vehicle (VehicleParams), scenario (or None),
    n_samples (int, or None for an unbounded run)
    """
    vehicle = load_vehicle(p['vehicle'])
    if vehicle.layout != 'full_car':
        raise ParameterError(f'vehicle {vehicle.name!r} has layout {vehicle.layout}; the '
                             f'7dof model needs a full_car parameter set')
    road_cfg = group(p, 'road')
    if len(road_cfg['amplitude_m']) != 4 or len(road_cfg['phase_rad']) != 4:
        raise ParameterError('road.amplitude_m and road.phase_rad need 4 values (FL FR RL RR)')
    scenario = None if p['scenario'] in NO_SCENARIO else load_scenario(p['scenario'])
    x0_mode = None
    if p['initial.mode']:
        def x0_mode(linear):
            return MotionModeEnergy(linear).mode_state(p['initial.mode'], p['initial.amplitude'])
    duration = p['duration_s']
    if duration < 0:
        duration = scenario.duration if scenario is not None else DEFAULT_ROAD_DURATION_S
    plant, what = build_plant(vehicle, p['model'], scenario, road_cfg, p['dt_s'], x0_mode,
                              duration if duration > 0 else None, p['suspension'],
                              p['his_working_pressure_pa'])
    n_samples = int(round(duration / p['dt_s'])) + 1 if duration > 0 else None
    return plant, what, vehicle, scenario, n_samples


def circuit_gauge_pressures(plant, actuator=None):
    """The circuit gauge pressures (2,) [Pa] a plant publishes: ``p_A = p0_A + dp/2``,
    ``p_B = p0_B - dp/2`` (p0 the passive HIS accumulators, 0 without a passive HIS; dp the
    servo load pressure of ``actuator``, an ActuatorModel), or None with neither."""
    base = getattr(plant, 'circuit_pressures', lambda: None)()
    if base is None and actuator is None:
        return None
    if actuator is None:
        return np.asarray(base, float)
    half = actuator.dp / 2
    if base is None:                        # 0 + dp/2: the servo's part alone
        return np.array([half, -half])
    return np.asarray(base, float) + np.array([half, -half])
